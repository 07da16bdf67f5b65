"""A truck's carriage measured from its vehicle model (step 9 of the method).

Input is a merged model in the vehicle frame (x along the vehicle, front positive, y left, z
up from the ground, origin on the ground below the model's centre), as reconstruction builds
it from the station's two Livox HAPs. The steps follow the inspection paper:

1. carriage segmentation: the cab and the carriage apart, at the gap between them;
2. dust-adaptive outlier removal on the carriage's points;
3. PCA main-axis alignment of the carriage to a box-shaped carriage model;
4. RANSAC on the top-corner key points for the model's initial pose;
5. ICP with the paper's dynamic distance threshold and surface weights;
6. moving-least-squares smoothing, then plane and edge fits for length, width, height and
   floor height, and the right-rear top corner;
7. tie bars by a two-stage Gaussian mixture (EM);
8. quality: Hausdorff distance and mean absolute error against the fitted carriage model.

Only scipy's k-d tree comes from a library, and the EM is scikit-learn's, replayed on plain
numpy for speed (`lidar_fhwa.core.mixture`): Open3D has no moving-least-squares smoothing,
no RANSAC over chosen key points and no ICP with per-surface weights, so those are written
here (each small).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy import sparse
from scipy.spatial import cKDTree

from .checks import check_ranges, is_whole
from .errors import InspectionError
from .mixture import Mixture1D, fit_mixture_1d

FloatArray = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.intp]


@dataclass(frozen=True)
class InspectionConfig:
    """How a carriage is measured (defaults: the inspection paper where it gives a value).

    Attributes:
        voxel_m: The model is thinned to one point a voxel first [m]: surfaces keep an even
            density, which the outlier test and the edge fits rely on.
        dust_neighbours: Dust-adaptive outlier removal: neighbours per point ...
        dust_mad_ratio: ... and how many robust deviations (1.4826 MAD) a point's mean
            neighbour distance may lie above the median. Median and MAD adapt to the dust:
            a mean and standard deviation (Open3D's statistical test) grow with it, so the
            heavier the dust the more of it a fixed std ratio keeps.
        side_band_m: Heights of the band where the carriage's side wall and the cab's side
            stand, and no wheel, frame rail or cab-protector does [m].
        side_depth_m: Points this far inside the vehicle's widest point are the side [m].
        cab_gap_m: A sparse run this long in the side band is the gap behind the cab [m] ...
        gap_density: ... where bins hold under this share of the median bin's points ...
        min_cab_m: ... searched from this far behind the vehicle's front (the cab's side) ...
        max_cab_m: ... back to this far (a tractor with a sleeper and its gap) [m].
        bin_m: Bins along x of the gap search [m].
        min_length_m: A carriage shorter than this is no carriage (a car, a cab alone) [m].
        min_points: Fewest model points worth measuring.
        icp_threshold_share: ICP's first distance threshold as a share of the nominal
            length (the paper's dynamic threshold: 0.1). It then shrinks to three times the
            RMS error, not below ``icp_min_threshold_m``.
        icp_min_threshold_m: The smallest ICP threshold [m].
        side_weight: ICP weight of the side walls (the paper's 1.2) ...
        top_weight: ... of the top (wall tops or roof, 1.5), the ends weigh 1.
        icp_max_iterations: ICP stops after this many iterations (100) ...
        icp_tolerance_m: ... or when the RMS error changes less than this [m].
        ransac_iterations: RANSAC hypotheses drawn from the top-corner key points.
        ransac_inlier_m: A top point this close to the model's top outline is an inlier [m].
        keypoint_candidates: Data points tried for each top corner.
        mls_radius_m: Moving least squares: neighbourhood radius (Gaussian weights) [m].
        min_floor_height_m: The floor's underside is higher than this [m]: side skirts hang
            lower on some vans.
        roof_share: An interior top covered by points over this share is a closed roof ...
        open_inside_m2: ... unless the carriage's inside shows below it over this much
            ground [m^2]: a roof hides it, a load heaped level with the walls does not.
        tie_bar_depth_m: Tie bars lie within this depth under the top of the walls [m].
        tie_bar_max_width_m: A slender cluster's 5-95 % spread along x and z [m] ...
        tie_bar_min_span: ... and its points span at least this share of the inner width.
        tie_bar_max_components: Most x components the second stage tries (chosen by BIC).
        tie_bar_merge_m: Components closer than this are one cluster [m] (a bar's two faces).
        tie_bar_max_alignment: A component whose normals' alignment (:func:`normal_alignment`)
            reaches this is a face of the cargo, not a bar.
        review_hausdorff_m: Review when the Hausdorff distance to the model exceeds this (0.5).
        review_mae_m: ... or the mean absolute error exceeds this [m] ...
        review_disagreement_m: ... or two independent estimates of one edge differ by more [m]
            ...
        review_width_m: ... or the width falls outside this range [m]: the far edge of a
            tall roof is seen only at grazing angles, along the lane, and sparsely; where too
            little of it is left the far edge found lies inside the roof (a 3.7 m tall box
            measured 0.2 m narrow). Trucks are 2.44-2.6 m wide by law; a wider one is worth
            a look anyway.
        review_motion_m: ... or the model's registered motion strays this far from a
            constant acceleration [m] (``motion_residual_m`` of ``inspect_carriage``).
        seed: Seed of the dust test's sample, RANSAC and EM, so a model always gives the
            same measurement.

    """

    voxel_m: float = 0.03
    dust_neighbours: int = 8
    dust_mad_ratio: float = 4.0
    side_band_m: tuple[float, float] = (1.5, 2.4)
    side_depth_m: float = 0.25
    cab_gap_m: float = 0.06
    min_cab_m: float = 1.0
    max_cab_m: float = 6.0
    gap_density: float = 0.3
    bin_m: float = 0.02
    min_length_m: float = 2.0
    min_points: int = 500
    icp_threshold_share: float = 0.1
    icp_min_threshold_m: float = 0.05
    side_weight: float = 1.2
    top_weight: float = 1.5
    icp_max_iterations: int = 100
    icp_tolerance_m: float = 1e-4
    ransac_iterations: int = 200
    ransac_inlier_m: float = 0.05
    keypoint_candidates: int = 20
    mls_radius_m: float = 0.06
    min_floor_height_m: float = 0.5
    roof_share: float = 0.5
    open_inside_m2: float = 0.5
    tie_bar_depth_m: float = 0.2
    tie_bar_max_width_m: float = 0.15
    tie_bar_min_span: float = 0.6
    tie_bar_max_components: int = 12
    tie_bar_merge_m: float = 0.2
    tie_bar_max_alignment: float = 0.81
    review_hausdorff_m: float = 0.5
    review_mae_m: float = 0.1
    review_disagreement_m: float = 0.05
    review_width_m: tuple[float, float] = (2.3, 2.7)
    review_motion_m: float = 0.05
    seed: int = 0

    def __post_init__(self) -> None:
        """Check the values once."""
        low, high = self.side_band_m
        check_ranges(self, {
            'voxel_m': 0 < self.voxel_m <= 0.1,
            'dust_neighbours': is_whole(self.dust_neighbours) and self.dust_neighbours >= 2,
            'dust_mad_ratio': self.dust_mad_ratio > 0,
            'side_band_m': 0 <= low < high,
            'side_depth_m': self.side_depth_m > 0,
            'cab_gap_m': self.cab_gap_m >= self.bin_m,
            'gap_density': 0 < self.gap_density < 1,
            'min_cab_m': 0 <= self.min_cab_m < self.max_cab_m,
            'bin_m': 0 < self.bin_m <= 0.2,
            'min_length_m': self.min_length_m > 0,
            'min_points': is_whole(self.min_points) and self.min_points >= 10,
            'icp_threshold_share': 0 < self.icp_threshold_share <= 1,
            'icp_min_threshold_m': self.icp_min_threshold_m > 0,
            'side_weight': self.side_weight > 0,
            'top_weight': self.top_weight > 0,
            'icp_max_iterations': is_whole(self.icp_max_iterations)
            and self.icp_max_iterations >= 1,
            'icp_tolerance_m': self.icp_tolerance_m > 0,
            'ransac_iterations': is_whole(self.ransac_iterations) and self.ransac_iterations >= 1,
            'ransac_inlier_m': self.ransac_inlier_m > 0,
            'keypoint_candidates': is_whole(self.keypoint_candidates)
            and self.keypoint_candidates >= 1,
            'mls_radius_m': self.mls_radius_m > 0,
            'min_floor_height_m': self.min_floor_height_m >= 0,
            'roof_share': 0 < self.roof_share < 1,
            'open_inside_m2': self.open_inside_m2 > 0,
            'tie_bar_depth_m': self.tie_bar_depth_m > 0,
            'tie_bar_max_width_m': self.tie_bar_max_width_m > 0,
            'tie_bar_min_span': 0 < self.tie_bar_min_span <= 1,
            'tie_bar_max_components': is_whole(self.tie_bar_max_components)
            and self.tie_bar_max_components >= 1,
            'tie_bar_merge_m': self.tie_bar_merge_m >= 0,
            'tie_bar_max_alignment': 1 / 3 < self.tie_bar_max_alignment < 1,
            'review_hausdorff_m': self.review_hausdorff_m > 0,
            'review_mae_m': self.review_mae_m > 0,
            'review_disagreement_m': self.review_disagreement_m > 0,
            'review_width_m': 0 < self.review_width_m[0] < self.review_width_m[1],
            'review_motion_m': self.review_motion_m > 0,
            'seed': is_whole(self.seed) and self.seed >= 0,
        })


@dataclass(frozen=True)
class CarriageMeasurement:
    """One carriage as inspected (vehicle frame of the model it came from).

    The carriage frame (``T_vehicle_carriage``) has x along the carriage's axis, y left, z
    up, its origin on the ground below the middle of the rear edge: the fitted carriage
    spans x 0..length, y -width/2..width/2, z floor_height..height there.

    Attributes:
        length_m: Outer length [m].
        width_m: Outer width [m].
        height_m: Top of the walls (or roof) above the ground [m].
        overall_height_m: The carriage's highest point, a load heaped over its walls
            included [m]: what a height limit applies to.
        floor_height_m: Underside of the floor above the ground [m].
        rear_x_m: Vehicle-frame x of the rear edge [m].
        rear_corner: (3,) the right-rear top corner, vehicle frame [m].
        tie_bars_x_m: Each tie bar's distance from the rear edge, sorted [m].
        hausdorff_m: Largest distance of a carriage point from the fitted model [m].
        mae_m: Mean absolute distance of the carriage points from it [m].
        needs_review: A person should check this measurement (``review_reasons``).
        review_reasons: Why: 'hausdorff', 'mae', 'width', 'top_unseen', 'far_side_unseen',
            'rear', 'floor_unseen', 'no_cab_gap', 'motion'.
        open_top: Walls without a roof.
        points_used: Model points the measurement rests on (after outlier removal).
        dust_removed: Points the outlier removal took out.
        T_vehicle_carriage: (4, 4) the carriage frame in the vehicle frame.
        icp_iterations: Iterations ICP ran.

    """

    length_m: float
    width_m: float
    height_m: float
    overall_height_m: float
    floor_height_m: float
    rear_x_m: float
    rear_corner: FloatArray = field(repr=False)
    tie_bars_x_m: tuple[float, ...]
    hausdorff_m: float
    mae_m: float
    needs_review: bool
    review_reasons: tuple[str, ...]
    open_top: bool
    points_used: int
    dust_removed: int
    T_vehicle_carriage: FloatArray = field(repr=False)
    icp_iterations: int


@dataclass(frozen=True)
class _Box:
    """A carriage model in the carriage frame: x 0..length, y -w/2..w/2, z floor..top."""

    length: float
    width: float
    floor: float
    top: float


def inspect_carriage(points: npt.ArrayLike,
                     config: InspectionConfig = InspectionConfig(),  # noqa: B008
                     *, near: int | None = None, motion_residual_m: float = 0.0,
                     ) -> CarriageMeasurement:
    """Measure the carriage of a vehicle model (see the module docstring for the steps).

    Args:
        points: (N, 3) model points, vehicle frame [m].
        config: Measurement settings.
        near: The sign of vehicle-frame y on the side facing the sensors, where known (the
            station's sensors stand on its right: ``-direction``); None guesses it.
        motion_residual_m: The model's ``VehicleModel.motion_residual_m``: over
            ``review_motion_m``, its frames were registered out of place along the carriage,
            and the length is not to be trusted.

    Raises:
        InspectionError: If the points are not (N, 3) and finite, too few, or hold no
            carriage (no side wall, or one shorter than ``min_length_m``: a car).

    """
    xyz = np.asarray(points, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        msg = f'a carriage needs (N, 3) points, got shape {xyz.shape!r}'
        raise InspectionError(msg)
    if not np.isfinite(xyz).all():
        msg = f'a carriage needs finite points; {int((~np.isfinite(xyz)).any(axis=1).sum())} '
        msg += f'of {len(xyz)} are not'
        raise InspectionError(msg)
    if len(xyz) < config.min_points:
        msg = f'a carriage needs at least {config.min_points} points, got {len(xyz)}'
        raise InspectionError(msg)
    # 1. The carriage apart from the cab; ``near`` is the sign of y of the side the sensors see.
    # On the model's own points: thinned, the side band holds too few a bin to find a gap.
    rear_x, front_x, near, gap = segment_carriage(xyz, config, near)
    reasons = ['motion'] if motion_residual_m > config.review_motion_m else []
    if not gap:
        reasons.append('no_cab_gap')
    # 2. Thinned to even density, the carriage kept, then dust out. The cab, the wheels and
    #    what hangs below the floor are a quarter of a truck's thinned points, left out of
    #    the neighbour pairs; a margin of two smoothing radii keeps the carriage's neighbours.
    thin = voxel_thin(xyz, config.voxel_m)
    margin = 2 * config.mls_radius_m
    # np.compress: a boolean index of (N, 3) rows took three times as long here.
    thin = np.compress((thin[:, 0] >= rear_x - 0.15 - margin) & (thin[:, 0] < front_x + margin)
                       & (thin[:, 2] >= config.min_floor_height_m - margin), thin, axis=0)
    # Neither balanced nor compact: 0.018 s to build on 215 k points here, not 0.045 s, and
    # the queries no slower.
    tree = cKDTree(thin, balanced_tree=False, compact_nodes=False)
    pairs = tree.query_pairs(config.mls_radius_m, output_type='ndarray')
    distance = pair_distances(thin, pairs)  # the dust test's and the smoothing's
    dust = dust_echoes(thin, tree, pairs, distance, config.dust_neighbours,
                       config.dust_mad_ratio, config.seed)
    # The carriage's points; below the floor only wheel tops and chassis, which the fits
    # and the model's surfaces leave out.
    in_body = (~dust & (thin[:, 0] >= rear_x - 0.15) & (thin[:, 0] < front_x)
               & (thin[:, 2] >= config.min_floor_height_m))
    body = np.compress(in_body, thin, axis=0)
    # 3. Main axis by PCA of the ground projection; nominal model from the extents.
    T = _pca_frame(body, rear_x)
    local = _apply(np.linalg.inv(T), body)
    nominal = _nominal_box(local, near)
    # 4.-5. Initial pose from the top corners, refined by weighted ICP. The model is placed
    #    with its rear at the top's rear and centred on it; both move it from there.
    top = local[np.abs(local[:, 2] - nominal.top) <= 0.1]
    place = _pose(0.0, float(np.percentile(top[:, 0], 0.5)), float(np.median(top[:, 1])), 0.0)
    T_fix = _ransac_top_corners(top, nominal, place, config)
    T_fix, iterations = _weighted_icp(local, nominal, T_fix @ place, near, config)
    T = T @ T_fix
    local = _apply(np.linalg.inv(T), body)
    # 6. Smoothed, then the planes and edges; the carriage frame's origin goes below the
    #    middle of the rear edge.
    body_pairs, kept = pairs_among(pairs, in_body)
    smooth, normals = mls_smooth(local, body_pairs, distance.take(kept), config.mls_radius_m)
    fit = _fit_box(smooth, normals, near, config)
    reasons += fit.reasons
    T = T @ _pose(0.0, fit.rear_x, fit.centre_y, 0.0)
    local = _apply(np.linalg.inv(T), body)
    box, open_top = fit.box, fit.open_top
    # 7. Tie bars.
    bars = find_tie_bars(local, normals, box, config) if open_top else ()
    # 8. Quality against the fitted model.
    hausdorff, mae = model_distances(local, box, open_top)
    if hausdorff > config.review_hausdorff_m:
        reasons.append('hausdorff')
    if mae > config.review_mae_m:
        reasons.append('mae')
    low, high = config.review_width_m
    if math.isfinite(box.width) and not low <= box.width <= high:
        reasons.append('width')
    footprint = ((local[:, 0] > 0) & (local[:, 0] < box.length)
                 & (np.abs(local[:, 1]) < box.width / 2))
    overall = max(box.top, float(np.percentile(local[footprint, 2], 99.9))
                  if footprint.sum() >= 100 else box.top)
    right_y = -box.width / 2
    corner = _apply(T, np.array([[0.0, right_y, box.top]]))[0]
    return CarriageMeasurement(
        length_m=box.length, width_m=box.width, height_m=box.top, overall_height_m=overall,
        floor_height_m=box.floor,
        rear_x_m=float(T[0, 3]), rear_corner=corner, tie_bars_x_m=bars,
        hausdorff_m=hausdorff, mae_m=mae, needs_review=bool(reasons),
        review_reasons=tuple(dict.fromkeys(reasons)), open_top=open_top,
        points_used=int((~dust).sum()), dust_removed=int(dust.sum()), T_vehicle_carriage=T,
        icp_iterations=iterations)


# --- 2. Thinning and dust -----------------------------------------------------------------

DENSE_VOXELS = 50_000_000
"""Most voxels :func:`voxel_thin` marks in a dense grid (200 MB of indices); a cloud spread
wider (a stray echo far off) is thinned by sorting its voxel keys instead, to the same
points."""


def voxel_thin(xyz: FloatArray, voxel_m: float) -> FloatArray:
    """One point of each occupied voxel, in the voxels' order.

    The voxels' order keeps neighbours near in memory for the gathers over neighbour pairs.
    Each voxel of a dense grid keeps its first point's index, and the occupied ones are read
    in order: on 1.27 M raw points 0.02-0.04 s here, where sorting the keys took 0.06-0.11 s.
    """
    # By column, in place, and gathers by np.take: on an (N, 3) array numpy's reductions and
    # fancy indexing ran three to ten times slower.
    columns = [((xyz[:, k] - xyz[:, k].min()) * (1 / voxel_m)).astype(np.int64)
               for k in range(3)]  # non-negative: truncation floors
    span = [int(c.max()) + 1 for c in columns]
    key = columns[0]
    for column, size in zip(columns[1:], span[1:], strict=True):
        key *= size
        key += column
    if span[0] * span[1] * span[2] > DENSE_VOXELS:
        order = np.argsort(key, kind='stable')
        sorted_key = key.take(order)
        chosen = order[np.flatnonzero(np.r_[True, sorted_key[1:] != sorted_key[:-1]])]
    else:
        # Each voxel's least point index: ufunc.at, where an assignment to repeated indices
        # leaves which one unspecified.
        grid = np.full(span[0] * span[1] * span[2], len(xyz), np.int32)
        np.minimum.at(grid, key, np.arange(len(xyz), dtype=np.int32))
        chosen = grid[grid < len(xyz)]
    return np.take(xyz, chosen, axis=0)


def pairs_among(pairs: IndexArray, chosen: npt.NDArray[np.bool_],
                ) -> tuple[IndexArray, IndexArray]:
    """The pairs whose points are both ``chosen``, renumbered as ``xyz[chosen]`` is, and
    which of ``pairs`` they are (indices)."""
    # Renumbered first, the unchosen to -1, then kept by index: 12 ms on 2.2 M pairs here,
    # where masks over both columns and a boolean index of the (P, 2) pairs took 37 ms.
    number = np.cumsum(chosen) - 1
    number[~chosen] = -1
    renumbered = number.take(pairs)
    kept = np.flatnonzero(np.minimum(renumbered[:, 0], renumbered[:, 1]) >= 0)
    return renumbered.take(kept, axis=0), kept


def pair_distances(xyz: FloatArray, pairs: IndexArray) -> FloatArray:
    """The distance between the two points of each pair [m]."""
    # By coordinate, in place: on 2.2 M pairs 0.026 s here, where (P, 3) offsets took 0.04 s.
    first, second = np.ascontiguousarray(pairs[:, 0]), np.ascontiguousarray(pairs[:, 1])
    squared = np.zeros(len(pairs))
    for column in xyz.T:
        column = np.ascontiguousarray(column)
        offset = column.take(second)
        offset -= column.take(first)
        offset *= offset
        squared += offset
    return np.sqrt(squared, out=squared)


DUST_SAMPLE = 5000
"""Points whose neighbour distances give the dust test's median and MAD. On three truck models
(137-193 k points once thinned) the threshold came within 0.5 % of the whole cloud's, and the
dust within 60 points of the same."""


def dust_echoes(xyz: FloatArray, tree: cKDTree, pairs: IndexArray, distance_m: FloatArray,
                neighbours: int, mad_ratio: float, seed: int) -> npt.NDArray[np.bool_]:
    """Points whose mean distance to their ``neighbours`` nearest is far above the median
    point's: dust.

    Dust echoes are sparse where surfaces are dense; the threshold is the median plus
    ``mad_ratio`` robust deviations, which a dust cloud does not inflate. ``pairs`` holds
    the pairs of points within some radius (:func:`mls_smooth`'s), ``distance_m`` their
    lengths: they clear most points of a surface, and only the rest are queried.
    """
    k = min(neighbours, len(xyz) - 1)
    rng = np.random.default_rng(seed)
    # Queried in the cloud's order: 5 k random ones took 1.6 times as long here.
    sample = np.sort(rng.choice(len(xyz), min(len(xyz), DUST_SAMPLE), replace=False))
    mean = tree.query(xyz[sample], k + 1)[0][:, 1:].mean(axis=1)
    median = float(np.median(mean))
    spread = 1.4826 * float(np.median(np.abs(mean - median)))
    threshold = median + mad_ratio * max(spread, 1e-6)
    # A point with k neighbours among the pairs has its k nearest there, and their mean is
    # at most the mean of all it has there.
    count = np.bincount(pairs.ravel(), minlength=len(xyz))
    total = (np.bincount(pairs[:, 0], distance_m, minlength=len(xyz))
             + np.bincount(pairs[:, 1], distance_m, minlength=len(xyz)))
    doubt = np.flatnonzero((count < k) | (total > threshold * count))
    dust = np.zeros(len(xyz), bool)
    dust[doubt] = tree.query(xyz[doubt], k + 1)[0][:, 1:].mean(axis=1) > threshold
    return dust


# --- 1. Segmentation ----------------------------------------------------------------------

def guess_near_side(xyz: FloatArray, config: InspectionConfig) -> int:
    """The sign of y of the side the sensors saw, from the points alone.

    Through an open top the far wall's inner face shows as well as the near wall's outer
    face; below the walls, between floor and side band, only the near side's face and
    tyres show (the far tyres hide behind the near ones).
    """
    low = xyz[(xyz[:, 2] >= config.min_floor_height_m) & (xyz[:, 2] < config.side_band_m[0])]
    if not len(low):
        return -1
    counts = {s: int((s * low[:, 1] >= np.percentile(s * xyz[:, 1], 99)
                      - config.side_depth_m).sum()) for s in (1, -1)}
    return max(counts, key=lambda s: counts[s])


def segment_carriage(xyz: FloatArray, config: InspectionConfig, near: int | None = None,
                     ) -> tuple[float, float, int, bool]:
    """The carriage's x range, the near side's sign of y, and whether a cab gap was found.

    In the side band only walls stand (the cab's and the carriage's); walking back from the
    cab's front, the carriage starts at the first sparse run of ``cab_gap_m``: the gap
    behind the cab. Without one the carriage runs to the front (and is flagged for review).

    Raises:
        InspectionError: If the side band is empty or the carriage is shorter than
            ``min_length_m`` (a car is lower than the band, or too short).

    """
    low, high = config.side_band_m
    band = xyz[(xyz[:, 2] >= low) & (xyz[:, 2] <= high)]
    if len(band) < config.min_points // 10:
        msg = (f'no side wall between {low} and {high} m: {len(band)} points there '
               f'(a car, or no carriage)')
        raise InspectionError(msg)
    if near is None:
        near = guess_near_side(xyz, config)
    edge = np.percentile(near * band[:, 1], 99)
    side = band[near * band[:, 1] >= edge - config.side_depth_m, 0]
    x0 = float(side.min())
    counts = np.bincount(((side - x0) / config.bin_m).astype(np.int64))
    # Sparse, not empty: noise and a slightly misregistered frame leave a few points in a
    # gap. The search walks back from the front past the cab's own length: a carriage's
    # side may be sparse in places far from the cab (a closed box's rear quarter here).
    sparse = counts < config.gap_density * float(np.median(counts[counts > 0]))
    # From the front of the dense side (most bins of 0.2 m dense): a cab's front that few
    # frames saw stays sparse, with a few stray points.
    window = max(1, round(0.2 / config.bin_m))
    dense = np.convolve((~sparse).astype(np.float64), np.ones(window) / window, 'valid') >= 0.7
    dense_front = int(np.flatnonzero(dense)[-1]) + window - 1 if dense.any() else len(counts) - 1
    last = dense_front - round(config.min_cab_m / config.bin_m)
    first = dense_front - round(config.max_cab_m / config.bin_m)
    # The emptiest sparse run ending in that stretch, the longest of equals: the cab's own
    # side may hold short ones, and a wall that the cab hides from the upper sensor thins
    # over half a metre (4 points a bin where the gap held 0 or 1, and the wall 14).
    # Emptiest by the median bin: by the mean, one stray point in a 0.9 m cab gap lost it
    # to three empty bins of a cab's sparse side, or of a carriage's, and the carriage came
    # out 1.2 m long or 2.3 m short. And sparse across the whole width as well: a stretch
    # of the near side no frame saw (0.26 m of an 8 m carriage's) still shows the far wall
    # or the load beyond it, where the gap behind the cab shows nothing.
    across = np.bincount(((band[:, 0] - x0) / config.bin_m).astype(np.int64).clip(0),
                         minlength=len(counts))[:len(counts)]
    sparse &= across < config.gap_density * float(np.median(across[across > 0]))
    edges = np.flatnonzero(np.diff(np.r_[0, sparse.astype(np.int8), 0]))
    runs = [(float(np.median(counts[start:stop])), start - stop, start)
            for start, stop in zip(edges[::2], edges[1::2], strict=True)
            if stop - start >= round(config.cab_gap_m / config.bin_m) and first <= stop <= last]
    gap = bool(runs)
    start = min(runs)[2] if gap else len(counts)
    front = x0 + float(start) * config.bin_m
    if front - x0 < config.min_length_m:
        msg = (f'the side wall found between {low} and {high} m is {front - x0:.2f} m long, '
               f'under min_length_m {config.min_length_m}: a car, no carriage, or a view '
               f'that missed the side (no upper sensor)')
        raise InspectionError(msg)
    return x0, front, near, gap


# --- 3.-5. Alignment ----------------------------------------------------------------------

def _pca_frame(body: FloatArray, rear_x: float) -> FloatArray:
    """T_vehicle_frame0: z kept, x along the ground projection's main axis (front ahead)."""
    xy = body[:, :2] - body[:, :2].mean(axis=0)
    _, vectors = np.linalg.eigh(xy.T @ xy)
    axis = vectors[:, -1] * (1 if vectors[0, -1] >= 0 else -1)
    yaw = math.atan2(axis[1], axis[0])
    return _pose(yaw, rear_x, 0.0, 0.0)


def _nominal_box(local: FloatArray, near: int) -> _Box:
    """The carriage model's first dimensions, from robust extents; its top from the near
    side wall, as a load may be heaped over the walls."""
    lo, hi = np.percentile(local, 0.5, axis=0), np.percentile(local, 99.5, axis=0)
    side = near * local[:, 1] >= np.percentile(near * local[:, 1], 99) - 0.04
    top = float(np.percentile(local[side, 2], 99.5))
    return _Box(float(hi[0] - lo[0]), float(hi[1] - lo[1]), float(np.percentile(local[:, 2], 1)),
                top)


def _box_outline(box: _Box, step: float) -> FloatArray:
    """(M, 2) points along the top outline of ``box`` (x from 0, y centred on 0)."""
    xs = np.arange(0.0, box.length + step, step)
    ys = np.arange(-box.width / 2, box.width / 2 + step, step)
    h = box.width / 2
    return np.concatenate([
        np.column_stack([xs, np.full_like(xs, -h)]), np.column_stack([xs, np.full_like(xs, h)]),
        np.column_stack([np.zeros_like(ys), ys]),
        np.column_stack([np.full_like(ys, box.length), ys])])


def _ransac_top_corners(top: FloatArray, box: _Box, place: FloatArray,
                        config: InspectionConfig) -> FloatArray:
    """A turn and shift (4, 4) that puts the placed model's top outline on the top points.

    Key points: for each of the model's four top corners, the data points furthest towards
    it; a hypothesis pairs two corners with one candidate each (a 2-D rigid transform) and
    scores the top points within ``ransac_inlier_m`` of the moved outline.
    """
    if len(top) < 10:
        return np.eye(4)
    xy = top[:, :2]
    h = box.width / 2
    corners = _apply(place, np.array([[0.0, -h, 0.0], [0.0, h, 0.0], [box.length, -h, 0.0],
                                      [box.length, h, 0.0]]))[:, :2]
    middle = corners.mean(axis=0)
    count = min(config.keypoint_candidates, len(xy))
    candidates = [xy[np.argpartition(-(xy @ np.sign(c - middle)), count - 1)[:count]]
                  for c in corners]
    outline = _box_outline(box, 0.1) + place[:2, 3]
    tree = cKDTree(xy, balanced_tree=False, compact_nodes=False)  # as the model's tree
    rng = np.random.default_rng(config.seed)
    best, best_score = np.eye(4), -1
    for _ in range(config.ransac_iterations):
        a, b = rng.choice(4, 2, replace=False)
        src = corners[[a, b]]
        dst = np.stack([candidates[a][rng.integers(count)], candidates[b][rng.integers(count)]])
        if abs(np.linalg.norm(dst[0] - dst[1]) - np.linalg.norm(src[0] - src[1])) > 0.5:
            continue  # two key points that cannot be these two corners
        R, t = _kabsch_2d(src, dst, np.ones(2))
        moved = outline @ R.T + t
        score = int(np.isfinite(tree.query(moved, distance_upper_bound=config.ransac_inlier_m)[0]
                                ).sum())
        if score > best_score:
            best_score = score
            best = np.eye(4)
            best[:2, :2], best[:2, 3] = R, t
    return best


def _model_samples(box: _Box, near: int, config: InspectionConfig,
                   step: float = 0.1) -> tuple[FloatArray, FloatArray]:
    """Points on the surfaces of ``box`` the station sees, with their ICP weights.

    The near side, the top outline (wall tops, the roof's edges) and both ends; the far
    side's outer face is never seen.
    """
    xs = np.arange(0.0, box.length + step, step)
    zs = np.arange(box.floor, box.top + step, step)
    ys = np.arange(-box.width / 2, box.width / 2 + step, step)
    gx, gz = np.meshgrid(xs, zs)
    side = np.column_stack([gx.ravel(), np.full(gx.size, near * box.width / 2), gz.ravel()])
    outline = _box_outline(box, step)
    top = np.column_stack([outline, np.full(len(outline), box.top)])
    gy, gz = np.meshgrid(ys, zs)
    ends = np.concatenate([np.column_stack([np.full(gy.size, x), gy.ravel(), gz.ravel()])
                           for x in (0.0, box.length)])
    weights = np.concatenate([np.full(len(side), config.side_weight),
                              np.full(len(top), config.top_weight), np.ones(len(ends))])
    return np.concatenate([side, top, ends]), weights


def _weighted_icp(local: FloatArray, box: _Box, T_init: FloatArray, near: int,
                  config: InspectionConfig) -> tuple[FloatArray, int]:
    """The model's pose refined from ``T_init`` (turn and shift: it stands on the ground).

    Point-to-point ICP from the model's surfaces to the data, each pair weighted by its
    model surface; the threshold starts at ``icp_threshold_share`` of the nominal length
    and follows three times the weighted RMS error down. Returns the pose and iterations.
    """
    samples, weights = _model_samples(box, near, config)
    data = local[::max(1, len(local) // 30000)]
    tree = cKDTree(data, balanced_tree=False, compact_nodes=False)  # as the model's tree
    T = T_init.copy()
    threshold = config.icp_threshold_share * box.length
    previous, iteration = math.inf, 0
    for iteration in range(1, config.icp_max_iterations + 1):  # noqa: B007 (returned)
        moved = _apply(T, samples)
        distance, index = tree.query(moved, distance_upper_bound=threshold)
        pair = np.isfinite(distance)
        if pair.sum() < 10:
            break
        R, t = _kabsch_2d(moved[pair, :2], data[index[pair], :2], weights[pair])
        step = np.eye(4)
        step[:2, :2], step[:2, 3] = R, t
        T = step @ T
        rms = float(np.sqrt(np.average(distance[pair] ** 2, weights=weights[pair])))
        threshold = max(config.icp_min_threshold_m, min(threshold, 3 * rms))
        if abs(previous - rms) < config.icp_tolerance_m:
            break
        previous = rms
    return T, iteration


def _kabsch_2d(src: FloatArray, dst: FloatArray,
               weights: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Weighted least-squares rotation and translation taking ``src`` onto ``dst`` (2-D)."""
    w = weights / weights.sum()
    cs, cd = w @ src, w @ dst
    H = ((src - cs) * w[:, None]).T @ (dst - cd)
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, float(np.sign(np.linalg.det(Vt.T @ U.T))) or 1.0])
    R = Vt.T @ D @ U.T
    return R, cd - R @ cs


# --- 6. Smoothing and fits ----------------------------------------------------------------

def mls_smooth(xyz: FloatArray, pairs: IndexArray, distance_m: FloatArray, radius_m: float,
               ) -> tuple[FloatArray, FloatArray]:
    """Moving least squares (first order): each point projected onto the Gaussian-weighted
    plane of its neighbours; returns the points and that plane's unit normal.

    ``pairs`` holds each pair of points within ``radius_m`` once (scipy's
    ``cKDTree.query_pairs``), ``distance_m`` their lengths (:func:`pair_distances`). A point
    with fewer than two neighbours stays where it is.
    """
    # The weighted sums of the neighbours' first and second moments as one sparse product
    # (scipy's COO product, each pair once and its transpose, no conversion): 0.06 s on 215 k
    # points and 2.2 M pairs here, where twenty bincounts over the pairs took 0.16 s, and the
    # 16 nearest with (N, 16, 3) arrays 0.7 s on 180 k. Moments about one of the points keep
    # the differences exact.
    n = len(xyz)
    w = np.exp(-2 * (distance_m / radius_m) ** 2)
    weights = sparse.coo_array((w, (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    centred = xyz - xyz[:1]
    upper = [(k, m) for k in range(3) for m in range(k, 3)]
    moments = np.empty((n, 10))
    moments[:, 0] = 1.0
    moments[:, 1:4] = centred
    for column, (k, m) in enumerate(upper, 4):
        np.multiply(centred[:, k], centred[:, m], out=moments[:, column])
    sums = weights @ moments + weights.T @ moments + moments  # the point itself: weight 1
    sums /= sums[:, :1]
    mean = sums[:, 1:4]
    cov = {(k, m): sums[:, column] - mean[:, k] * mean[:, m]
           for column, (k, m) in enumerate(upper, 4)}
    normal = smallest_eigenvector(cov)
    smooth = xyz + np.einsum('nd,nd->n', mean - centred, normal)[:, None] * normal
    few = np.bincount(pairs.ravel(), minlength=n) < 2
    smooth[few] = xyz[few]
    return smooth, normal


def smallest_eigenvector(a: dict[tuple[int, int], FloatArray]) -> FloatArray:
    """Unit eigenvectors of the smallest eigenvalues of symmetric 3x3 matrices.

    ``a[k, m]`` (k <= m) holds entry (k, m) of each. The eigenvalue in closed form (Smith,
    1961), the vector as the longest cross product of two rows of A - lambda I; where those
    rows are parallel (the two smallest eigenvalues equal) any vector normal to them. On
    215 k matrices 0.02 s here, where numpy's batched eigh, which loops over LAPACK calls,
    takes 0.18 s.
    """
    a00, a01, a02, a11, a12, a22 = (a[k] for k in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2),
                                                   (2, 2)))
    q = (a00 + a11 + a22) / 3
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p = np.sqrt((b00 ** 2 + b11 ** 2 + b22 ** 2 + 2 * (a01 ** 2 + a02 ** 2 + a12 ** 2)) / 6)
    half_det = (b00 * (b11 * b22 - a12 ** 2) - a01 * (a01 * b22 - a12 * a02)
                + a02 * (a01 * a12 - b11 * a02)) / (2 * np.where(p > 0, p, 1.0) ** 3)
    lowest = q + 2 * p * np.cos(np.arccos(np.clip(half_det, -1, 1)) / 3 + 2 * np.pi / 3)
    rows = ((a00 - lowest, a01, a02), (a01, a11 - lowest, a12), (a02, a12, a22 - lowest))
    # Cross products and lengths by component: np.cross and einsum over (N, 3, 3) stacks
    # took 0.05 s.
    crosses = [_cross(rows[0], rows[1]), _cross(rows[0], rows[2]), _cross(rows[1], rows[2])]
    lengths = [c[0] ** 2 + c[1] ** 2 + c[2] ** 2 for c in crosses]
    best = np.argmax(np.stack(lengths), axis=0)
    vector = np.stack([np.choose(best, [c[d] for c in crosses]) for d in range(3)], 1)
    longest = np.choose(best, lengths)
    # Parallel rows: a vector normal to the longest row (any, for a zero matrix).
    row_lengths = np.stack([r[0] ** 2 + r[1] ** 2 + r[2] ** 2 for r in rows])
    row_length = row_lengths.max(axis=0)
    flat = longest <= 1e-10 * row_length ** 2
    if flat.any():
        which = np.argmax(row_lengths[:, flat], axis=0)
        row = np.stack([np.choose(which, [r[d][flat] for r in rows]) for d in range(3)], 1)
        axis = np.eye(3)[np.argmin(np.abs(row), axis=1)]
        vector[flat] = np.cross(row, axis)
        vector[flat & (row_length == 0)] = (0.0, 0.0, 1.0)
        longest = np.einsum('nd,nd->n', vector, vector)
    return vector / np.sqrt(longest)[:, None]


def _cross(a: tuple[FloatArray, ...], b: tuple[FloatArray, ...]) -> tuple[FloatArray, ...]:
    return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


def half_density_edge(values: FloatArray, *, outward: int, bin_m: float = 0.005,
                      plateau_m: float = 0.05) -> float:
    """Where a surface ends along one axis: the point density falls to half its plateau.

    Noise spreads an edge's points both ways; half the plateau is the true edge then (for
    symmetric noise), where the extreme point lies a few noise widths out.
    """
    v = outward * values
    extreme = float(np.percentile(v, 99.9))
    edges = np.arange(extreme - plateau_m - 0.02, extreme + 0.05, bin_m)
    counts, _ = np.histogram(v, edges)
    inner = counts[(edges[:-1] >= extreme - plateau_m - 0.02) & (edges[:-1] < extreme - 0.01)]
    half = 0.5 * float(np.median(inner)) if inner.size else 0.0
    above = np.flatnonzero(counts >= max(half, 1))
    edge = edges[above[-1] + 1] if above.size else extreme
    return float(outward * edge)


@dataclass(frozen=True)
class _Fit:
    """The carriage fitted in the aligned frame: its box (x from its rear), where its rear
    and middle lie, open or not, and what looked doubtful."""

    box: _Box
    rear_x: float
    centre_y: float
    open_top: bool
    reasons: list[str]


def _slice_max_median(values: FloatArray, along: FloatArray, slice_m: float = 0.25,
                      least: int = 10) -> float:
    """The median over slices along ``along`` of each slice's greatest value."""
    keys = np.floor(along / slice_m).astype(np.int64)
    order = np.argsort(keys, kind='stable')
    keys, values = keys[order], values[order]
    starts = np.flatnonzero(np.r_[True, np.diff(keys) > 0])
    sizes = np.diff(np.r_[starts, len(keys)])
    extremes = np.maximum.reduceat(values, starts)[sizes >= least]
    return float(np.median(extremes)) if extremes.size else math.nan


def _rear_face(x: FloatArray, least: int = 30) -> float:
    """The x of the rear-most face among points whose normals run along x: the first dense
    1 cm bin from the rear (a tailgate's inner face, a bar or a load stands further in)."""
    if len(x) < least:
        return math.nan
    edges = np.arange(x.min(), x.max() + 0.02, 0.01)
    counts, _ = np.histogram(x, edges)
    first = int(np.argmax(counts >= 0.2 * counts.max()))
    near = x[np.abs(x - edges[first] - 0.005) < 0.03]
    return float(np.median(near)) if len(near) >= least else math.nan


def floor_edge(plane: FloatArray, slice_m: float = 0.25, least: int = 10) -> float:
    """The side face's lower edge: the highest of the lower ends its slices along x agree on.

    A slice's lowest point is the floor's edge, or lower where a tyre's outer face stands
    flush with the side (dual tyres 1-8 cm inside a van's side) or a skirt hangs: the
    slices over tyres spread below the floor, those between them agree on it. The highest
    4 cm window (of 2 cm bins) that holds a fifth of the slices' lower ends wins: a floor's
    edge that fell on a bin's border split its ends 7 and 7 of 41, and a tandem's tyres,
    17 at the lowest bin, won.
    """
    keys = np.floor(plane[:, 0] / slice_m).astype(np.int64)
    lows = np.array([plane[keys == k, 2].min() for k in np.unique(keys)
                     if (keys == k).sum() >= least])
    if not lows.size:
        return math.nan
    bins = np.floor(lows / 0.02).astype(np.int64)
    counts = np.bincount(bins - bins.min())
    windows = counts + np.r_[counts[1:], 0]  # the ends in bins b and b + 1
    agreed = np.flatnonzero(windows >= max(2, 0.2 * len(lows)))
    if not agreed.size:
        return float(np.median(lows))
    top = (bins.min() + agreed.max() + 1) * 0.02
    return float(np.median(lows[np.abs(lows - top) <= 0.03]))


def _fit_box(smooth: FloatArray, normals: FloatArray, near: int,
             config: InspectionConfig) -> _Fit:
    """Planes and edges of the smoothed carriage: the near side, the top, the far side's
    top edge, the floor's underside, the rear face and the front edge.

    Raises:
        InspectionError: If the near side wall holds too few points.

    """
    reasons: list[str] = []
    nx, ny, nz = (np.abs(normals[:, k]) for k in range(3))
    x, y, z = smooth[:, 0], smooth[:, 1], smooth[:, 2]
    # The near side: the wall facing the sensors, a plane y = const; its median does not
    # move for cargo or dust inside.
    guess = float(np.percentile(near * y, 99.5))
    face = (ny > 0.9) & (near * y > guess - 0.1)
    y_near = near * float(np.median(near * y[face])) if face.any() else near * guess
    on_wall = face & (np.abs(y - y_near) < 0.03)
    wall = smooth[on_wall]
    if len(wall) < 20:
        msg = f'the near side wall holds {len(wall)} points: nothing to measure'
        raise InspectionError(msg)
    # The top (wall tops or roof), facing up at the top of the side wall: a plane z = const.
    wall_top = _slice_max_median(wall[:, 2], wall[:, 0])
    up = (nz > 0.9) & (np.abs(z - wall_top) < 0.05)
    rim = up & (np.abs(y - y_near) < 0.1)
    if rim.sum() >= 20:
        top = float(np.median(z[rim]))
    else:
        reasons.append('top_unseen')
        top = wall_top
    # The far side's outer face is never seen; the top's far edge is.
    far = smooth[up & (-near * (y - y_near) > 1.0)]
    y_far = half_density_edge(far[:, 1], outward=-near) if len(far) >= 20 else math.nan
    # The floor's underside: the side wall's lower edge (slice by slice: a wheel or skirt
    # below it spoils a few), then the underside's plane around it where seen from below.
    # On the plane by position, whatever the normal: where the face meets the underside
    # the smoothed normals tilt.
    plane = smooth[(np.abs(y - y_near) < 0.02) & (z >= config.min_floor_height_m)]
    floor = floor_edge(plane)
    if math.isnan(floor):
        reasons.append('floor_unseen')
    else:
        under = (nz > 0.9) & (np.abs(z - floor) < 0.03) & (np.abs(y - y_near) > 0.1)
        if under.sum() >= 50:
            floor = float(np.median(z[under]))
        else:
            reasons.append('floor_unseen')  # the side's lower edge alone: no lower sensor?
    # The rear: its face, a plane x = const, checked against the side wall's rear edge.
    edge = half_density_edge(wall[:, 0], outward=-1)
    rear = _rear_face(smooth[(nx > 0.9) & (np.abs(x - edge) < 0.5)
                             & (z > (floor if math.isfinite(floor) else 0) + 0.05), 0])
    if math.isnan(rear) or abs(rear - edge) > config.review_disagreement_m:
        reasons.append('rear')
        rear = edge if math.isnan(rear) else rear
    # The rear face spans the whole width, and shows its far edge once the truck is past. A
    # tall roof's far edge hides: the sensors see it only far along the lane and sparsely,
    # and the edge found lies inside (a 3.7 m tall box measured 0.12-0.2 m narrow).
    back = smooth[(nx > 0.9) & (np.abs(x - rear) < 0.03)
                  & (z > (floor if math.isfinite(floor) else 0) + 0.05) & (z < top - 0.05)]
    if len(back) >= 50:
        y_back = half_density_edge(back[:, 1], outward=-near)
        if not math.isfinite(y_far) or -near * (y_back - y_far) > 0:
            y_far = y_back
    if not math.isfinite(y_far):
        reasons.append('far_side_unseen')
    front = half_density_edge(wall[:, 0], outward=1)
    width = abs(y_far - y_near)
    # Unseen far side: the frame is put half a 2.55 m carriage in from the near side.
    centre = (y_near + y_far) / 2 if math.isfinite(y_far) else y_near - near * 1.275
    # Open or closed: a roof covers the top's interior and hides all below it. A load heaped
    # level with the walls covers the top as well (open carriages of 5-10 m were judged
    # closed, and their tie bars never searched), but the inside shows around it: the
    # heap's slopes, the floor, the walls' inner faces.
    within = ((np.abs(y - centre) < width / 2 - 0.2) & (x > rear + 0.2) & (x < front - 0.2)
              if math.isfinite(width) else np.zeros(len(smooth), bool))
    area = max(front - rear - 0.4, 0.1) * max(width - 0.4, 0.1)
    covered = _area_m2(smooth[within & up]) / area
    inside = within & (z > (floor if math.isfinite(floor) else config.min_floor_height_m) + 0.15)
    seen_inside = _area_m2(smooth[inside & (z < top - 0.25)])
    open_top = covered < config.roof_share or seen_inside >= config.open_inside_m2
    return _Fit(_Box(front - rear, width, floor, top), rear, centre, open_top, reasons)


def _area_m2(xyz: FloatArray, cell_m: float = 0.1) -> float:
    """Ground area the points cover, in cells of ``cell_m`` [m^2]."""
    cells = np.unique(np.floor(xyz[:, :2] / cell_m).astype(np.int64), axis=0)
    return len(cells) * cell_m ** 2


# --- 7. Tie bars --------------------------------------------------------------------------

def find_tie_bars(local: FloatArray, normals: FloatArray, box: _Box, config: InspectionConfig,
                  ) -> tuple[float, ...]:
    """Tie bars across the top of an open carriage: x from the rear edge, sorted [m].

    Stage one: a two-component mixture over the height of the points near the top, inside
    the walls, separates the thin layer the bars make from cargo and floor below. Stage two:
    a mixture over x of that layer (components chosen by BIC) splits it into clusters; the
    slender ones (narrow along x, spanning the width) are bars, a heap of cargo is not.
    ``normals`` are the points' surface normals (:func:`mls_smooth`'s).

    A component whose normals point one way is a face of the cargo, judged with no other:
    a bar's faces turn round it. On the benchmark's 14 carriages with bars, the bars'
    components had alignments up to 0.77 and the cargo's from 0.85. Where a heap's slope
    rose beside a bar, the two were judged together, and too wide for a bar, or the bar was
    refused for the slope's points level with it. Where a slope passed a few cm under a bar,
    one component held both, as narrow as a bar but deeper: the upper of two components
    over its height is judged alone (the benchmark's one bar clear of the cargo missed).
    A component too wide, beside a heap's top level with the bar, is split along x the
    same way (:func:`_bar_within`).
    """
    half = box.width / 2
    inside = ((local[:, 0] > 0.15) & (local[:, 0] < box.length - 0.15)
              & (np.abs(local[:, 1]) < half - 0.12)
              & (local[:, 2] > box.top - 3 * config.tie_bar_depth_m)
              & (local[:, 2] < box.top + 0.05))
    candidates, candidate_normals = (np.compress(inside, a, axis=0) for a in (local, normals))
    if len(candidates) < 30:
        return ()
    rng = np.random.RandomState(config.seed)  # the samples the mixtures were tuned on
    sample = candidates[rng.choice(len(candidates), min(len(candidates), 4000), replace=False)]
    stage1 = fit_mixture_1d(sample[:, 2], 2, config.seed)
    layer = int(np.argmin(np.abs(stage1.means - (box.top - config.tie_bar_depth_m / 4))))
    labels = stage1.predict(candidates[:, 2])
    in_layer = (labels == layer) & (candidates[:, 2] > box.top - config.tie_bar_depth_m)
    bar_layer, layer_normals = candidates[in_layer], candidate_normals[in_layer]
    if len(bar_layer) < 20:
        return ()
    sample = bar_layer[rng.choice(len(bar_layer), min(len(bar_layer), 1000), replace=False)]
    best: Mixture1D | None = None
    best_bic = math.inf
    for k in range(1, min(config.tie_bar_max_components, len(sample) // 10) + 1):
        model = fit_mixture_1d(sample[:, 0], k, config.seed)
        bic = model.bic(sample[:, 0])
        if bic < best_bic:
            best, best_bic = model, bic
    if best is None:
        return ()
    labels = best.predict(bar_layer[:, 0])
    faces = {c for c in range(len(best.means)) if np.count_nonzero(labels == c) >= 10
             and normal_alignment(layer_normals[labels == c]) >= config.tie_bar_max_alignment}
    # A bar's front and back faces may come out as two components: components closer than
    # tie_bar_merge_m are judged together.
    order = [c for c in np.argsort(best.means) if c not in faces]
    groups: list[list[int]] = []
    for c in order:
        if groups and best.means[c] - best.means[groups[-1][-1]] < config.tie_bar_merge_m:
            groups[-1].append(int(c))
        else:
            groups.append([int(c)])
    bars = []
    for group in groups:
        chosen = np.isin(labels, group)
        if np.count_nonzero(chosen) >= 10:
            bar = _bar_within(bar_layer[chosen], layer_normals[chosen], half, config)
            if bar is not None:
                bars.append(bar)
    return tuple(sorted(bars))


TIE_BAR_SPLITS = 2
"""How many times a cluster too deep or too wide for a bar is split to find one in it."""


def _bar_within(members: FloatArray, normals: FloatArray, half: float,
                config: InspectionConfig, splits: int = TIE_BAR_SPLITS) -> float | None:
    """The x of the tie bar among these points of the bar layer, if they hold one.

    As slender as a bar: its median. Too deep or too wide, yet spanning the width: a bar
    may stand a few cm over a slope of the cargo, or beside the top of a heap level with
    it, and one component held both. Split by a two-component mixture over the height
    (the upper part kept) or along x, a part is a bar if slender and its faces turn.
    """
    narrow, shallow, spans = _bar_shape(members, half, config)
    if narrow and shallow and spans:
        if splits < TIE_BAR_SPLITS and normal_alignment(normals) >= config.tie_bar_max_alignment:
            return None
        return float(np.median(members[:, 0]))
    if not spans or splits == 0 or len(members) < 40:
        return None
    axis = 0 if shallow else 2
    split = fit_mixture_1d(members[:, axis], 2, config.seed)
    part_of = split.predict(members[:, axis])
    for part in ((0, 1) if axis == 0 else (int(np.argmax(split.means)),)):
        mine = part_of == part
        if np.count_nonzero(mine) >= 10:
            bar = _bar_within(members[mine], normals[mine], half, config, splits - 1)
            if bar is not None:
                return bar
    return None


def _bar_shape(members: FloatArray, half: float, config: InspectionConfig,
               ) -> tuple[bool, bool, bool]:
    """Whether points of the bar layer are as narrow along x as a bar, as shallow, and span
    the carriage's inner width as one does."""
    x5, x95 = np.percentile(members[:, 0], [5, 95])
    z5, z95 = np.percentile(members[:, 2], [5, 95])
    span = float(np.ptp(members[:, 1])) / (2 * (half - 0.12))
    return (bool(x95 - x5 <= config.tie_bar_max_width_m),
            bool(z95 - z5 <= config.tie_bar_max_width_m), span >= config.tie_bar_min_span)


def normal_alignment(normals: FloatArray) -> float:
    """How nearly unsigned unit normals point one way: the largest eigenvalue of their mean
    outer product, 1 for one plane, 1/2 for normals turning evenly round an axis."""
    return float(np.linalg.eigvalsh(normals.T @ normals / len(normals))[-1])


# --- 8. Quality ---------------------------------------------------------------------------

def model_distances(local: FloatArray, box: _Box, open_top: bool) -> tuple[float, float]:
    """Hausdorff distance and mean absolute error of the carriage's points to the model.

    The points measured are those of the carriage's shell: its walls, top and ends. Cargo
    inside (and heaped over an open top) and what hangs below the floor (wheels, chassis)
    are no part of the model and left out. Directed, points to model: the model's far
    side is never seen.
    """
    x, y, z = local[:, 0], local[:, 1], local[:, 2]
    half = box.width / 2
    inner = (x > 0.15) & (x < box.length - 0.15) & (np.abs(y) < half - 0.15)
    # A load heaped over an open top stands within the walls' outer faces.
    within = (x > 0.02) & (x < box.length - 0.02) & (np.abs(y) < half - 0.02)
    above_open = within & (z > box.top + 0.02) if open_top else np.zeros(len(local), bool)
    inside = inner & (z > box.floor + 0.2) & (z < box.top - 0.15)
    shell = np.flatnonzero((z >= box.floor - 0.05) & ~above_open & ~inside)
    if not len(shell):
        return math.inf, math.inf
    # Distance to the box's surface: outside, to the box; inside, to the nearest face. By
    # column: numpy's reductions along the rows of an (N, 3) array are the slow ones.
    outside = np.zeros(len(shell))
    inward = np.full(len(shell), math.inf)
    for column, low, high in ((x, 0.0, box.length), (y, -half, half),
                              (z, box.floor, box.top)):
        value = column.take(shell)
        beyond = np.maximum(low - value, value - high)
        np.minimum(inward, -beyond, out=inward)
        np.maximum(beyond, 0.0, out=beyond)
        outside += beyond * beyond
    np.sqrt(outside, out=outside)
    distance = np.where(outside > 0, outside, np.maximum(inward, 0.0))
    return float(distance.max()), float(distance.mean())


# --- Poses --------------------------------------------------------------------------------

def _pose(yaw: float, x: float, y: float, z: float) -> FloatArray:
    c, s = math.cos(yaw), math.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = (x, y, z)
    return T


def _apply(T: FloatArray, xyz: FloatArray) -> FloatArray:
    return xyz @ T[:3, :3].T + T[:3, 3]


def point_at_pass_time(point: npt.ArrayLike, *, frame_stamps_ns: npt.ArrayLike,
                       frame_poses: npt.ArrayLike, pass_time_ns: int) -> FloatArray:
    """A vehicle-frame point in the station (road) frame at the pass time [m].

    Each pose is T_vehicle_road at its frame's stamp (reconstruction's ``frame_poses``); the
    pose at the pass time is interpolated between the two frames around it, or carried on
    from the nearest two at the same rate outside them (the vehicle keeps its speed).
    Rotation goes along the geodesic between the two, translation linearly.

    Raises:
        InspectionError: If the stamps and poses do not match, are fewer than one, or the
            stamps do not increase.

    """
    p = np.asarray(point, dtype=np.float64)
    stamps = np.asarray(frame_stamps_ns, dtype=np.int64)
    poses = np.asarray(frame_poses, dtype=np.float64)
    if (p.shape != (3,) or stamps.ndim != 1 or len(stamps) < 1
            or poses.shape != (len(stamps), 4, 4) or np.any(np.diff(stamps) <= 0)):
        msg = (f'need a (3,) point, (F,) increasing stamps and (F, 4, 4) poses, got '
               f'{p.shape!r}, {stamps.shape!r}, {poses.shape!r}')
        raise InspectionError(msg)
    T_road_vehicle = np.linalg.inv(poses)
    if len(stamps) == 1:
        T = T_road_vehicle[0]
    else:
        i = int(np.clip(np.searchsorted(stamps, pass_time_ns) - 1, 0, len(stamps) - 2))
        share = (pass_time_ns - stamps[i]) / (stamps[i + 1] - stamps[i])
        a, b = T_road_vehicle[i], T_road_vehicle[i + 1]
        T = np.eye(4)
        T[:3, :3] = a[:3, :3] @ _rotation_power(a[:3, :3].T @ b[:3, :3], float(share))
        T[:3, 3] = a[:3, 3] + share * (b[:3, 3] - a[:3, 3])
    return T[:3, :3] @ p + T[:3, 3]


def _rotation_power(R: FloatArray, share: float) -> FloatArray:
    """R to the power ``share``: the same axis, ``share`` of the angle (Rodrigues)."""
    angle = math.acos(float(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)))
    if angle < 1e-12:
        return np.eye(3)
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    axis /= 2 * math.sin(angle)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    a = share * angle
    return np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * K @ K
