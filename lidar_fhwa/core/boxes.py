"""Oriented boxes of clusters on the ground: the minimum-area rectangle and the L-shape fit.

Everything works on the ground projection (road x-y); z only sets the box's ``z_min_m`` and
``z_max_m``. A roadside sensor sees one or two sides of a vehicle, so the points hug the
sides that face it and leave the far sides empty:

- :func:`min_area_box` (rotating calipers on the convex hull) is exact for a full outline but
  ambiguous for an L: a right triangle's hull has a leg-aligned and a hypotenuse-aligned
  rectangle of the same area, so noise picks either, and the diagonal one is wrong in heading
  and length.
- :func:`l_shape_box` is the search of Zhang et al. (2017), "Efficient L-shape fitting for
  vehicle detection using laser scanners": headings 0-90 degrees, each scored by the area,
  closeness or variance criterion of the points against the rectangle's two sides they hug.
- :func:`box_along_heading` takes the heading as given: a track's velocity once it is known.

:func:`fit_box` picks one by :class:`BoxFitConfig` and can grow the box away from the sensor
(:func:`extend_from_visible_sides`) to the least plausible width of a vehicle.

Heading convention: without a hint the heading is the long axis, in (-pi/2, pi/2] (a box has
no front); with a hint it is the hint, wrapped to (-pi, pi], and the length runs along it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import ConvexHull, QhullError

from .errors import ConfigError, CoreError
from .objects import OrientedBox

FloatArray = npt.NDArray[np.float64]

BOX_METHODS = ('l_shape', 'min_area')
L_SHAPE_CRITERIA = ('closeness', 'area', 'variance')


@dataclass(frozen=True)
class BoxFitConfig:
    """How boxes are fitted to clusters.

    Attributes:
        method: ``'l_shape'`` (search over headings) or ``'min_area'`` (rotating calipers).
        criterion: L-shape score: ``'closeness'`` (the default: the best headings on the
            simulated roadside views, ``benchmarks/clustering.py``), ``'area'`` (as ambiguous
            on an L as :func:`min_area_box`) or ``'variance'``.
        angle_step_deg: Step of the coarse L-shape heading search over [0, 90) degrees.
        refine_step_deg: Step of the second search, one coarse step either side of the best
            heading (0 turns it off).
        closeness_min_distance_m: Zhang's d0: a point closer than this to a side counts as
            this close, so one point on an edge cannot dominate the closeness score.
        cell_m: Points are reduced to one per cell of this size before the search (0 keeps
            all): a near side holds hundreds of points a metre and would outvote the far
            end of the same vehicle; it also bounds the cost.
        min_length_m, min_width_m: The box is grown to at least these, away from the sensor,
            keeping the sides that face it (:func:`extend_from_visible_sides`); 0 keeps the
            extent of the points.
        sensor_xy_m: Road x-y of the sensor (the road frame's origin is below it).

    """

    method: str = 'l_shape'
    criterion: str = 'closeness'
    angle_step_deg: float = 1.0
    refine_step_deg: float = 0.1
    closeness_min_distance_m: float = 0.01
    cell_m: float = 0.2
    min_length_m: float = 0.0
    min_width_m: float = 0.0
    sensor_xy_m: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        """Check the values once."""
        if self.method not in BOX_METHODS:
            msg = f'BoxFitConfig.method must be one of {BOX_METHODS!r}, got {self.method!r}'
            raise ConfigError(msg)
        if self.criterion not in L_SHAPE_CRITERIA:
            msg = (f'BoxFitConfig.criterion must be one of {L_SHAPE_CRITERIA!r}, '
                   f'got {self.criterion!r}')
            raise ConfigError(msg)
        if not 0 < self.angle_step_deg <= 45:
            msg = f'BoxFitConfig.angle_step_deg must be in (0, 45], got {self.angle_step_deg!r}'
            raise ConfigError(msg)
        if not 0 <= self.refine_step_deg < self.angle_step_deg:
            msg = (f'BoxFitConfig.refine_step_deg must be in [0, angle_step_deg = '
                   f'{self.angle_step_deg!r}), got {self.refine_step_deg!r}')
            raise ConfigError(msg)
        for name in ('closeness_min_distance_m', 'cell_m', 'min_length_m', 'min_width_m'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                msg = f'BoxFitConfig.{name} must be finite and >= 0, got {value!r}'
                raise ConfigError(msg)
        if self.closeness_min_distance_m == 0:
            msg = 'BoxFitConfig.closeness_min_distance_m must be > 0 (it divides), got 0.0'
            raise ConfigError(msg)


# --- inputs -----------------------------------------------------------------------------------

def as_xyz(points: npt.ArrayLike | npt.NDArray[np.void]) -> FloatArray:
    """(N, 3) float64 x, y, z of a ``POINT_DTYPE`` array or an (N, 2) / (N, 3) float array.

    An (N, 2) array gets z = 0. Raises :class:`CoreError` on any other shape or on
    non-finite coordinates.
    """
    array = np.asarray(points)
    if array.dtype.names is not None:
        if not {'x', 'y', 'z'} <= set(array.dtype.names) or array.ndim != 1:
            msg = (f'points must be a 1-D structured array with x, y, z, got dtype '
                   f'{array.dtype!r} with shape {array.shape!r}')
            raise CoreError(msg)
        xyz = np.stack([array['x'], array['y'], array['z']], axis=1).astype(np.float64)
    else:
        if array.ndim != 2 or array.shape[1] not in (2, 3):
            msg = f'points must be (N, 2) or (N, 3), got shape {array.shape!r}'
            raise CoreError(msg)
        xyz = np.zeros((array.shape[0], 3))
        xyz[:, :array.shape[1]] = array
    if not np.all(np.isfinite(xyz)):
        msg = f'points hold {int(np.count_nonzero(~np.isfinite(xyz)))} non-finite coordinates'
        raise CoreError(msg)
    return xyz


def grid_cells(xy: FloatArray, cell_m: float
               ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Occupied ``cell_m`` cells of ``xy``: (N,) cell index of each point, (C,) point counts."""
    keys = np.floor(xy / cell_m).astype(np.int64)
    keys -= keys.min(axis=0)
    # one int64 per cell: a 1-D unique is many times faster than unique(axis=0) on rows
    flat = keys[:, 0] * (int(keys[:, 1].max()) + 1) + keys[:, 1]
    span = int(flat.max()) + 1
    if span > 4 * len(flat):  # sparse: sort
        _, inverse, counts = np.unique(flat, return_inverse=True, return_counts=True)
        return inverse.reshape(-1).astype(np.int64), counts.astype(np.int64)
    # dense (one cluster): count into every cell of the span, the same cells in the same order
    per_cell = np.bincount(flat, minlength=span)
    occupied = per_cell > 0
    return (np.cumsum(occupied) - 1)[flat], per_cell[occupied]


def grid_reduce(xy: FloatArray, cell_m: float) -> FloatArray:
    """One point per occupied ``cell_m`` cell: the mean of its points."""
    if cell_m <= 0 or len(xy) < 2:
        return xy
    inverse, counts = grid_cells(xy, cell_m)
    return np.stack([np.bincount(inverse, xy[:, i], len(counts)) for i in (0, 1)],
                    axis=1) / counts[:, None]


def _wrap_half_turn(angle: float) -> float:
    """Angle wrapped into (-pi/2, pi/2]: the heading of an axis that has no front."""
    wrapped = (angle + math.pi / 2) % math.pi - math.pi / 2
    return math.pi / 2 if wrapped == -math.pi / 2 else wrapped


def _wrap_turn(angle: float) -> float:
    """Angle wrapped into (-pi, pi]."""
    wrapped = (angle + math.pi) % (2 * math.pi) - math.pi
    return math.pi if wrapped == -math.pi else wrapped


# --- boxes from a heading ---------------------------------------------------------------------

def _box_from_extents(heading: float, along: tuple[float, float], across: tuple[float, float],
                      z: tuple[float, float]) -> OrientedBox:
    """The box whose axes are ``heading`` and its normal, spanning the given projections."""
    c, s = math.cos(heading), math.sin(heading)
    mid_along, mid_across = (along[0] + along[1]) / 2, (across[0] + across[1]) / 2
    return OrientedBox(center_x_m=mid_along * c - mid_across * s,
                       center_y_m=mid_along * s + mid_across * c,
                       length_m=along[1] - along[0], width_m=across[1] - across[0],
                       heading_rad=heading, z_min_m=z[0], z_max_m=z[1])


def _projection_box(xy: FloatArray, heading: float, z: tuple[float, float]) -> OrientedBox:
    c, s = math.cos(heading), math.sin(heading)
    along = xy[:, 0] * c + xy[:, 1] * s
    across = -xy[:, 0] * s + xy[:, 1] * c
    return _box_from_extents(heading, (float(along.min()), float(along.max())),
                             (float(across.min()), float(across.max())), z)


def _long_axis_box(xy: FloatArray, angle: float, z: tuple[float, float]) -> OrientedBox:
    """The rectangle at ``angle`` (mod 90 degrees), its heading turned onto the long side."""
    box = _projection_box(xy, angle, z)
    if box.width_m > box.length_m:
        box = _projection_box(xy, angle + math.pi / 2, z)
    heading = _wrap_half_turn(box.heading_rad)
    if heading != box.heading_rad:  # turned by pi: the same rectangle
        box = OrientedBox(box.center_x_m, box.center_y_m, box.length_m, box.width_m, heading,
                          box.z_min_m, box.z_max_m)
    return box


def _z_range(xyz: FloatArray) -> tuple[float, float]:
    return float(xyz[:, 2].min()), float(xyz[:, 2].max())


def _checked(points: npt.ArrayLike | npt.NDArray[np.void]) -> FloatArray:
    xyz = as_xyz(points)
    if len(xyz) == 0:
        msg = 'cannot fit a box to 0 points'
        raise CoreError(msg)
    return xyz


def box_along_heading(points: npt.ArrayLike | npt.NDArray[np.void],
                      heading_rad: float) -> OrientedBox:
    """The box at a given heading (a track's velocity) spanning the points' projections."""
    if not math.isfinite(heading_rad):
        msg = f'heading_rad must be finite, got {heading_rad!r}'
        raise CoreError(msg)
    xyz = _checked(points)
    return _projection_box(xyz[:, :2], _wrap_turn(heading_rad), _z_range(xyz))


def _principal_angle(xy: FloatArray) -> float:
    """Direction of the largest spread (for point sets Qhull cannot hull)."""
    centred = xy - xy.mean(axis=0)
    if not np.any(centred):
        return 0.0
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    return math.atan2(vt[0, 1], vt[0, 0])


# --- minimum-area rectangle -------------------------------------------------------------------

def min_area_box(points: npt.ArrayLike | npt.NDArray[np.void]) -> OrientedBox:
    """The minimum-area rectangle of the ground projection (rotating calipers).

    The best rectangle has a side on an edge of the convex hull, so only the hull's edge
    directions (mod 90 degrees) are tried. Collinear or repeated points, which have no hull,
    get the box along their principal direction (width 0).
    """
    xyz = _checked(points)
    xy, z = xyz[:, :2], _z_range(xyz)
    try:
        hull = xy[ConvexHull(xy).vertices]
    except (QhullError, ValueError):  # fewer than 3 points, collinear or coincident
        return _long_axis_box(xy, _principal_angle(xy), z)
    edges = np.roll(hull, -1, axis=0) - hull
    angles = np.unique(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), math.pi / 2))
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    along = hull[None, :, 0] * c + hull[None, :, 1] * s
    across = -hull[None, :, 0] * s + hull[None, :, 1] * c
    areas = np.ptp(along, axis=1) * np.ptp(across, axis=1)
    return _long_axis_box(hull, float(angles[int(np.argmin(areas))]), z)  # hull: same extents


# --- L-shape fit (Zhang et al. 2017) ----------------------------------------------------------

def _nearer_side(projection: FloatArray) -> FloatArray:
    """(K, N) distances to whichever of the two sides the points hug, per heading.

    Zhang's D = argmin over {max - C, C - min} of the vector norm: the side is chosen for the
    whole point set, so the points of the visible side are measured against it and the empty
    far side never enters.
    """
    high, low = projection.max(axis=1), projection.min(axis=1)
    # sum (high - p)^2 < sum (p - low)^2  <=>  (high - low) (high + low - 2 mean p) < 0:
    # the points hug the side their mean lies nearer to (one sum instead of two of squares)
    use_max = (high > low) & (projection.mean(axis=1) > (high + low) / 2)
    return np.abs(projection - np.where(use_max, high, low)[:, None])


def l_shape_scores(xy: FloatArray, angles_rad: FloatArray, *, criterion: str = 'closeness',
                   min_distance_m: float = 0.01) -> FloatArray:
    """(K,) score of each heading in ``angles_rad`` (higher is better) for points ``xy``.

    Criteria (Zhang et al. 2017): ``'area'`` is minus the rectangle's area; ``'closeness'``
    sums 1 / max(d, d0) over the points, d the distance to the nearer of the two hugged
    sides; ``'variance'`` is minus the variances of those distances, split by the side each
    point is nearer to.
    """
    c, s = np.cos(angles_rad)[:, None], np.sin(angles_rad)[:, None]
    along = xy[None, :, 0] * c + xy[None, :, 1] * s
    across = -xy[None, :, 0] * s + xy[None, :, 1] * c
    if criterion == 'area':
        return -(np.ptp(along, axis=1) * np.ptp(across, axis=1))
    d1, d2 = _nearer_side(along), _nearer_side(across)
    if criterion == 'closeness':
        nearest = np.minimum(d1, d2, out=d1)  # in place: these are (K, N)
        return np.sum(np.reciprocal(np.maximum(nearest, min_distance_m, out=nearest),
                                    out=nearest), axis=1)
    if criterion == 'variance':
        on_1 = d1 < d2
        return -(_masked_variance(d1, on_1) + _masked_variance(d2, ~on_1))
    msg = f'criterion must be one of {L_SHAPE_CRITERIA!r}, got {criterion!r}'
    raise CoreError(msg)


def _masked_variance(values: FloatArray, mask: npt.NDArray[np.bool_]) -> FloatArray:
    """Row-wise variance of the masked entries (0 for a row with none)."""
    count = mask.sum(axis=1)
    safe = np.maximum(count, 1)
    mean = np.where(mask, values, 0.0).sum(axis=1) / safe
    return np.where(mask, (values - mean[:, None]) ** 2, 0.0).sum(axis=1) / safe


def l_shape_box(points: npt.ArrayLike | npt.NDArray[np.void], *, criterion: str = 'closeness',
                angle_step_deg: float = 1.0, refine_step_deg: float = 0.1,
                min_distance_m: float = 0.01, cell_m: float = 0.2) -> OrientedBox:
    """The L-shape fit of Zhang et al. (2017) with a finer second search.

    Every heading in [0, 90) degrees at ``angle_step_deg`` is scored by ``criterion``
    (:func:`l_shape_scores`) on the grid-reduced points (``cell_m``); the best is refined at
    ``refine_step_deg`` within one coarse step. The box spans the points' projections at the
    best heading, which is turned onto the long side.
    """
    xyz = _checked(points)
    xy, z = xyz[:, :2], _z_range(xyz)
    reduced = grid_reduce(xy, cell_m)
    if len(reduced) < 2:
        return _long_axis_box(xy, 0.0, z)
    step = math.radians(angle_step_deg)
    angles = np.arange(0.0, math.pi / 2, step)
    best = float(angles[int(np.argmax(l_shape_scores(
        reduced, angles, criterion=criterion, min_distance_m=min_distance_m)))])
    if refine_step_deg > 0:
        fine = best + np.arange(-step, step + 1e-12, math.radians(refine_step_deg))
        best = float(fine[int(np.argmax(l_shape_scores(
            reduced, fine, criterion=criterion, min_distance_m=min_distance_m)))])
    return _long_axis_box(xy, best, z)


# --- the roadside view ------------------------------------------------------------------------

def extend_from_visible_sides(box: OrientedBox, *, min_length_m: float = 0.0,
                              min_width_m: float = 0.0,
                              sensor_xy_m: tuple[float, float] = (0.0, 0.0)) -> OrientedBox:
    """Grow a box to at least ``min_length_m`` x ``min_width_m`` away from the sensor.

    The sides that face the sensor are the ones the points lie on; the far sides are only
    where the points stop. So a short extent is grown by moving the far side, and the centre
    moves away from the sensor by half the growth.
    """
    c, s = math.cos(box.heading_rad), math.sin(box.heading_rad)
    to_sensor = (sensor_xy_m[0] - box.center_x_m, sensor_xy_m[1] - box.center_y_m)
    sensor_along = to_sensor[0] * c + to_sensor[1] * s
    sensor_across = -to_sensor[0] * s + to_sensor[1] * c
    grow_length = max(0.0, min_length_m - box.length_m)
    grow_width = max(0.0, min_width_m - box.width_m)
    if grow_length == 0 and grow_width == 0:
        return box
    shift_along = -math.copysign(grow_length / 2, sensor_along)
    shift_across = -math.copysign(grow_width / 2, sensor_across)
    return OrientedBox(center_x_m=box.center_x_m + shift_along * c - shift_across * s,
                       center_y_m=box.center_y_m + shift_along * s + shift_across * c,
                       length_m=box.length_m + grow_length, width_m=box.width_m + grow_width,
                       heading_rad=box.heading_rad, z_min_m=box.z_min_m, z_max_m=box.z_max_m)


def outline_box(points: npt.ArrayLike | npt.NDArray[np.void],
                config: BoxFitConfig | None = None, *,
                heading_hint_rad: float | None = None) -> OrientedBox:
    """The box of one cluster's points (road frame) by ``config``, before it is grown to
    the least size: what the obstacle filter measures.

    Args:
        points: ``POINT_DTYPE`` array or (N, 2) / (N, 3) road x, y[, z] [m]; N >= 1.
        config: Method and its parameters; default :class:`BoxFitConfig()`.
        heading_hint_rad: A heading to use instead of searching (a track's velocity
            direction): the length then runs along it.

    Raises:
        CoreError: On no points, non-finite points or a non-finite hint.

    """
    config = config or BoxFitConfig()
    if heading_hint_rad is not None:
        return box_along_heading(points, heading_hint_rad)
    if config.method == 'min_area':
        return min_area_box(points)
    return l_shape_box(points, criterion=config.criterion, angle_step_deg=config.angle_step_deg,
                       refine_step_deg=config.refine_step_deg,
                       min_distance_m=config.closeness_min_distance_m, cell_m=config.cell_m)


def grown_to_least_size(box: OrientedBox, config: BoxFitConfig) -> OrientedBox:
    """``box`` grown to ``config``'s least length and width, away from the sensor."""
    return extend_from_visible_sides(box, min_length_m=config.min_length_m,
                                     min_width_m=config.min_width_m,
                                     sensor_xy_m=config.sensor_xy_m)


def fit_box(points: npt.ArrayLike | npt.NDArray[np.void], config: BoxFitConfig | None = None,
            *, heading_hint_rad: float | None = None) -> OrientedBox:
    """The box of one cluster (road frame) by ``config``: :func:`outline_box`, then
    :func:`grown_to_least_size`. Arguments and errors as for :func:`outline_box`."""
    config = config or BoxFitConfig()
    return grown_to_least_size(outline_box(points, config, heading_hint_rad=heading_hint_rad),
                               config)
