"""Clustering of foreground points into objects, and the obstacle filter.

Input: foreground points in the road frame (x along the road, y across, z up from the
ground; the sensor above the origin). Output: index arrays into those points, one per object
that passes the :class:`ObstacleFilter`, plus the rejected clusters with the reason.

Clusters are found in the ground projection (x-y), not in 3-D:

- a vertical face collapses onto a line, so the sparse and uneven vertical spacing of a
  spinning sensor's rings (0.33 degrees near the horizon, over a degree below it) cannot
  split a vehicle into bands; only the azimuth spacing along the face matters;
- a tractor's frame and drive wheels run under the trailer's nose, so in top view the
  cab-trailer gap is short where it is bridged at all; in 3-D the gap between cab and
  trailer wall is as wide as the gap to a tailgating car;
- vehicles in adjacent lanes are apart across the road, whatever their heights.

Distances are anisotropic in the road frame: a neighbourhood reaches ``along_road_eps_m``
along x (the direction of travel: cab-trailer gaps of about 1.2 m seen from the side, and
the sparse sampling of side faces, lie along x) and ``eps_m`` across (adjacent lanes leave
1.4 m or more between what the sensor sees of two vehicles). All three methods work on
coordinates with x scaled by ``eps_m / along_road_eps_m``; equal values give the textbook
isotropic methods.

The points are first reduced to occupied cells of ``cell_m`` (0.15 m; the cell's mean
point) weighted by their point counts, so a near truck's 15,000 returns become about a
thousand cells; DBSCAN's core test sums those weights, so it still counts points. (On the
simulated scenarios 0.15 m cells score as 0.1 m cells do, in half the time.)

Methods (``ClusteringConfig.method``):

- ``'dbscan'``: scikit-learn's DBSCAN, radius ``eps_m`` in the scaled coordinates.
- ``'adaptive_dbscan'``: the along-road radius of each cell grows with the spacing of the
  sensor's columns on a side face there, ``a_i = clip(range_gain * r_i**2 * dtheta / |y_i|,
  along_road_eps_m, max_along_road_eps_m)``: a side parallel to the road at distance |y| is
  hit every ``r * dtheta / cos(incidence) = r**2 * dtheta / |y|`` metres along x, so far
  vehicles in near lanes, seen at grazing incidence, are sparse along the road and still
  dense across it. Two cells are neighbours when they lie within the ellipse of the larger
  of their two along-road radii and ``eps_m`` across. scikit-learn's DBSCAN takes one
  radius, so the neighbour pairs are found here (scipy's cKDTree) and DBSCAN runs on them
  (:func:`dbscan_on_pairs`).
- ``'optics'``: scikit-learn's OPTICS on coarser cells (``optics_cell_m``, unweighted:
  OPTICS takes no sample weights), reachability bounded by ``optics_max_eps_m``; the
  objects are the outermost clusters of its xi hierarchy (:func:`optics_labels`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .boxes import BoxFitConfig, as_xyz, grid_cells, outline_box
from .errors import ConfigError
from .objects import OrientedBox

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

CLUSTERING_METHODS = ('dbscan', 'adaptive_dbscan', 'optics')
OPTICS_EXTRACTIONS = ('outermost', 'leaves')


# --- the obstacle filter ----------------------------------------------------------------------

class ClusterSize(NamedTuple):
    """What the obstacle filter measures of a cluster.

    point_count: its points; length_m, width_m: of its outline box in top view (the box
    the object is fitted with, before it is grown to the least size: ``outline_box``),
    length >= width [m]; height_m: its highest point above the ground [m]; area_m2: top-view
    area of that rectangle. Length, width and area are NaN for a cluster with too few points
    or too low to be an object: it is not boxed.
    """

    point_count: int
    length_m: float
    width_m: float
    height_m: float
    area_m2: float


def measure_cluster(xyz: FloatArray, box: OrientedBox | None) -> ClusterSize:
    """:class:`ClusterSize` of (N, 3) road-frame points, N >= 1, and their outline box
    (None: not boxed)."""
    if box is None:
        return ClusterSize(len(xyz), math.nan, math.nan, float(xyz[:, 2].max()), math.nan)
    return ClusterSize(len(xyz), box.length_m, box.width_m, float(xyz[:, 2].max()),
                       box.area_m2)


@dataclass(frozen=True)
class ObstacleFilter:
    """Bounds a cluster must meet to be an object (road users, not clutter).

    Attributes:
        min_points, max_points: Point count.
        min_height_m, max_height_m: Highest point above the ground [m]. The least is
            above a truck's far-side wheels (1.05 m), which show under its body as a
            cluster of their own; the most is above any legal vehicle (4.3 m).
        min_length_m, max_length_m: Top-view long side [m] (a one-sided view still shows
            the long side; a motorcycle is 2 m; a triple is 30 m).
        min_width_m, max_width_m: Top-view short side [m]; min 0 because a vehicle seen
            from one side only is a thin line.
        min_area_m2, max_area_m2: Top-view area [m^2].
        max_height_to_length: Height over long side: a pole or a sign post stands tall on
            a small footprint; a vehicle is longer than it is high (a motorcycle: 0.7).

    """

    min_points: int = 20
    max_points: int = 1_000_000
    min_height_m: float = 1.1
    max_height_m: float = 5.0
    min_length_m: float = 0.8
    max_length_m: float = 40.0
    min_width_m: float = 0.0
    max_width_m: float = 6.0
    min_area_m2: float = 0.0
    max_area_m2: float = 150.0
    max_height_to_length: float = 4.0

    def __post_init__(self) -> None:
        """Check that every pair of bounds is ordered and non-negative."""
        pairs = (('min_points', 'max_points'), ('min_height_m', 'max_height_m'),
                 ('min_length_m', 'max_length_m'), ('min_width_m', 'max_width_m'),
                 ('min_area_m2', 'max_area_m2'))
        for low, high in pairs:
            lo, hi = getattr(self, low), getattr(self, high)
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
                msg = (f'ObstacleFilter needs finite 0 <= {low} <= {high}, got {low}={lo!r}, '
                       f'{high}={hi!r}')
                raise ConfigError(msg)
        if not self.max_height_to_length > 0:
            msg = (f'ObstacleFilter.max_height_to_length must be > 0, '
                   f'got {self.max_height_to_length!r}')
            raise ConfigError(msg)

    def rejection(self, size: ClusterSize) -> str | None:
        """Why a cluster of this size is not an object (every bound it breaks, joined by
        '; '), or None when it passes."""
        checks = (('point_count', size.point_count, self.min_points, self.max_points, ''),
                  ('height_m', size.height_m, self.min_height_m, self.max_height_m, ' m'),
                  ('length_m', size.length_m, self.min_length_m, self.max_length_m, ' m'),
                  ('width_m', size.width_m, self.min_width_m, self.max_width_m, ' m'),
                  ('area_m2', size.area_m2, self.min_area_m2, self.max_area_m2, ' m^2'))
        broken: list[str] = []
        for name, value, low, high, unit in checks:
            if math.isnan(value):  # not boxed
                continue
            if value < low:
                broken.append(f'{name} {value:.4g}{unit} < min {low:.4g}{unit}')
            elif value > high:
                broken.append(f'{name} {value:.4g}{unit} > max {high:.4g}{unit}')
        ratio = size.height_m / max(size.length_m, 1e-3)
        if not math.isnan(size.length_m) and ratio > self.max_height_to_length:
            broken.append(f'height_to_length {ratio:.3g} > max {self.max_height_to_length:.3g} '
                          f'(pole-like: {size.height_m:.2f} m tall on {size.length_m:.2f} m)')
        return '; '.join(broken) or None


# --- configuration ----------------------------------------------------------------------------

@dataclass(frozen=True)
class ClusteringConfig:
    """How foreground points are grouped into objects.

    Attributes:
        method: ``'dbscan'``, ``'adaptive_dbscan'`` or ``'optics'`` (module docstring).
        eps_m: Neighbourhood radius across the road (road y) [m].
        along_road_eps_m: Neighbourhood radius along the road (road x) [m]; adaptive
            DBSCAN's least along-road radius, near the sensor.
        min_samples: Points (summed cell weights) within a DBSCAN neighbourhood, the cell
            itself included, that make a core point.
        cell_m: Size of the ground cells the points are reduced to [m] (0: cluster every
            point; slow for near trucks).
        angular_resolution_deg: The sensor's azimuth step (VLP-32C: 0.2 degrees at 10 Hz).
        range_gain: Adaptive DBSCAN's along-road radius in side-face column spacings: the
            number of missed columns it bridges.
        min_lateral_m: |y| below which the side-face spacing stops growing (points near the
            road frame's x axis, where no lane is) [m].
        max_along_road_eps_m: Largest adaptive along-road radius [m].
        optics_min_samples: OPTICS's min_samples, in cells.
        optics_cell_m: Cell size for OPTICS [m]: coarser than DBSCAN's, as scikit-learn's
            OPTICS loops over the cells in Python.
        optics_xi: OPTICS's steepness threshold for cluster boundaries.
        optics_min_cluster_size: Cells a cluster needs in OPTICS's extraction.
        optics_max_eps_m: OPTICS's reachability bound in the scaled coordinates [m]: gaps
            wider than this always separate (``eps_m`` gives DBSCAN's neighbourhood).
        optics_extraction: ``'outermost'`` clusters of the xi hierarchy, or its
            ``'leaves'`` (scikit-learn's ``labels_``), which split vehicles here.
        lane_split_width_m: A cluster wider than this across the road (no vehicle is:
            2.6 m and mirrors) is cut at its widest gap in road y, again while a piece is
            too wide: lanes are 3.5 m apart, so two vehicles abreast leave a gap of about
            a metre, just the radius across the road [m]. 0 never cuts.
        lane_split_min_gap_m: The narrowest gap such a cut is made at [m].
        queue_split_length_m: Likewise along the road: a cluster longer than this (a triple
            is 30 m) is a standing queue the radius joined, cut at its widest gaps in road
            x; the obstacle filter would drop it whole [m]. 0 never cuts.
        queue_split_min_gap_m: The narrowest gap such a cut is made at [m].
        obstacle_filter: The bounds a cluster must meet.

    """

    method: str = 'adaptive_dbscan'
    eps_m: float = 1.0
    along_road_eps_m: float = 1.4
    min_samples: int = 5
    cell_m: float = 0.15
    angular_resolution_deg: float = 0.2
    range_gain: float = 4.0
    min_lateral_m: float = 2.0
    max_along_road_eps_m: float = 3.5
    optics_min_samples: int = 5
    optics_cell_m: float = 0.2
    optics_xi: float = 0.05
    optics_min_cluster_size: int = 5
    optics_max_eps_m: float = 1.0
    optics_extraction: str = 'outermost'
    lane_split_width_m: float = 3.2
    lane_split_min_gap_m: float = 0.3
    queue_split_length_m: float = 32.0
    queue_split_min_gap_m: float = 0.5
    obstacle_filter: ObstacleFilter = field(default_factory=ObstacleFilter)

    def __post_init__(self) -> None:
        """Check the values once."""
        if self.method not in CLUSTERING_METHODS:
            msg = (f'ClusteringConfig.method must be one of {CLUSTERING_METHODS!r}, '
                   f'got {self.method!r}')
            raise ConfigError(msg)
        for name in ('eps_m', 'along_road_eps_m', 'angular_resolution_deg', 'range_gain',
                     'min_lateral_m', 'max_along_road_eps_m', 'optics_max_eps_m'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                msg = f'ClusteringConfig.{name} must be finite and > 0, got {value!r}'
                raise ConfigError(msg)
        for name in ('lane_split_width_m', 'lane_split_min_gap_m', 'queue_split_length_m',
                     'queue_split_min_gap_m'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                msg = f'ClusteringConfig.{name} must be finite and >= 0, got {value!r}'
                raise ConfigError(msg)
        if self.max_along_road_eps_m < self.along_road_eps_m:
            msg = (f'ClusteringConfig.max_along_road_eps_m must be >= along_road_eps_m = '
                   f'{self.along_road_eps_m!r}, got {self.max_along_road_eps_m!r}')
            raise ConfigError(msg)
        least = min(self.eps_m, self.along_road_eps_m) / 2
        if not (math.isfinite(self.cell_m) and 0 <= self.cell_m <= least):
            msg = (f'ClusteringConfig.cell_m must be in [0, {least!r}] (half the smaller '
                   f'radius: coarser cells move points across it), got {self.cell_m!r}')
            raise ConfigError(msg)
        if not (math.isfinite(self.optics_cell_m) and 0 <= self.optics_cell_m
                <= self.optics_max_eps_m / 2):
            msg = (f'ClusteringConfig.optics_cell_m must be in [0, optics_max_eps_m / 2], '
                   f'got {self.optics_cell_m!r}')
            raise ConfigError(msg)
        counts = {'min_samples': (self.min_samples, 1),
                  'optics_min_samples': (self.optics_min_samples, 2),
                  'optics_min_cluster_size': (self.optics_min_cluster_size, 2)}
        for name, (value, least) in counts.items():
            if value < least:
                msg = f'ClusteringConfig.{name} must be >= {least}, got {value!r}'
                raise ConfigError(msg)
        if self.optics_extraction not in OPTICS_EXTRACTIONS:
            msg = (f'ClusteringConfig.optics_extraction must be one of {OPTICS_EXTRACTIONS!r}, '
                   f'got {self.optics_extraction!r}')
            raise ConfigError(msg)
        if not 0 < self.optics_xi < 1:
            msg = f'ClusteringConfig.optics_xi must be in (0, 1), got {self.optics_xi!r}'
            raise ConfigError(msg)

    @property
    def along_road_scale(self) -> float:
        """Factor on road x that turns the along-road radius into ``eps_m``."""
        return self.eps_m / self.along_road_eps_m


# --- results ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Rejected:
    """A cluster the obstacle filter turned down.

    Attributes:
        indices: (M,) its points, indices into the clustered points.
        reason: The bounds it broke, with the values (``'height_m 0.31 m < min 1.1 m'``).
        size: What was measured.

    """

    indices: IntArray
    reason: str
    size: ClusterSize


@dataclass(frozen=True)
class ClusterResult:
    """The objects of one frame.

    Attributes:
        clusters: (M_k,) point indices of each object that passed the filter, largest first.
        rejected: The clusters the filter turned down, with the reason.
        noise: Points in no cluster (DBSCAN noise).
        outlines: The outline box of each of ``clusters`` (``outline_box``), in their order.

    """

    clusters: tuple[IntArray, ...]
    rejected: tuple[Rejected, ...]
    noise: IntArray
    outlines: tuple[OrientedBox, ...] = ()


# --- the clustering methods -------------------------------------------------------------------

def _ground_cells(xy: FloatArray, cell_m: float
                  ) -> tuple[FloatArray, IntArray, IntArray]:
    """Cell centres (mean of their points), counts, and each point's cell."""
    if cell_m <= 0:
        return xy, np.ones(len(xy), dtype=np.int64), np.arange(len(xy), dtype=np.int64)
    inverse, counts = grid_cells(xy, cell_m)
    centres = np.stack([np.bincount(inverse, xy[:, i], len(counts)) for i in (0, 1)],
                       axis=1) / counts[:, None]
    return centres, counts, inverse


def adaptive_along_road_radius(xy: FloatArray, config: ClusteringConfig) -> FloatArray:
    """(N,) adaptive DBSCAN's along-road radius at each ground point [m] (module docstring)."""
    range_sq = xy[:, 0] ** 2 + xy[:, 1] ** 2
    lateral = np.maximum(np.abs(xy[:, 1]), config.min_lateral_m)
    spacing = range_sq * math.radians(config.angular_resolution_deg) / lateral
    return np.clip(config.range_gain * spacing, config.along_road_eps_m,
                   config.max_along_road_eps_m)


def ellipse_pairs(xy: FloatArray, along_m: FloatArray, across_m: float
                  ) -> tuple[IntArray, IntArray]:
    """Each pair (a[k], b[k]) of points within each other's neighbourhood, once.

    Point i's neighbourhood is the ellipse with semi-axes ``along_m[i]`` along x and
    ``across_m`` across (``along_m >= across_m``); i and j are neighbours when j lies in
    the ellipse of whichever of the two has the larger ``along_m`` (so the relation is
    symmetric). Pairs within ``across_m`` come from one fixed-radius pair query; only the
    points with a longer ellipse (far and sparse, so few) are searched further, and a pair
    found there is kept from the side with the longer ellipse (ties: the lower index), so
    none is listed twice.
    """
    tree = cKDTree(xy)
    near = tree.query_pairs(r=across_m, output_type='ndarray').astype(np.int64)
    a_parts, b_parts = [near[:, 0]], [near[:, 1]]
    wide = np.flatnonzero(along_m > across_m)
    if len(wide):
        # the wide points against all, within the longest ellipse, as arrays (C speed)
        found = cKDTree(xy[wide]).sparse_distance_matrix(
            tree, max_distance=float(along_m[wide].max()), output_type='ndarray')
        a, b = wide[found['i']], found['j'].astype(np.int64)
        # the cheap tests first, so the ellipse test runs on fewer pairs
        owner = (along_m[a] > along_m[b]) | ((along_m[a] == along_m[b]) & (a < b))
        candidate = owner & (found['v'] > across_m)
        a, b = a[candidate], b[candidate]
        dx, dy = xy[a, 0] - xy[b, 0], xy[a, 1] - xy[b, 1]
        inside = (dx / along_m[a]) ** 2 + (dy / across_m) ** 2 <= 1.0
        a_parts.append(a[inside])
        b_parts.append(b[inside])
    return np.concatenate(a_parts), np.concatenate(b_parts)


def _pair_graph(a: IntArray, b: IntArray, n: int) -> csr_matrix:
    """The (n, n) sparse graph of edges a[k] -> b[k], built as CSR from a stable radix sort
    of ``a``: scipy's COO conversion sorts every row's indices, which the components do not
    need, and took 40 % of their time."""
    key = a.astype(np.int16 if n <= np.iinfo(np.int16).max else np.int32)
    indptr = np.zeros(n + 1, np.int32)
    np.cumsum(np.bincount(a, minlength=n), out=indptr[1:])
    indices = b[np.argsort(key, kind='stable')].astype(np.int32)
    return csr_matrix((np.ones(len(a)), indices, indptr), shape=(n, n))


def dbscan_on_pairs(a: IntArray, b: IntArray, weights: IntArray, min_samples: int) -> IntArray:
    """DBSCAN labels (-1: noise) from the neighbour pairs of ``len(weights)`` points.

    A point is core when its own weight and its neighbours' reach ``min_samples``; clusters
    are the connected components of core points joined by pairs; a border point takes the
    cluster of one of its core neighbours. This is what scikit-learn's DBSCAN runs after its
    neighbour search; fed the same pairs as a precomputed sparse graph, its checks, sorting
    and per-sample weight sums made the adaptive path 26 ms a frame instead of 7 on the
    largest simulated frames (``benchmarks/clustering.py``); the partition is the same.
    """
    n = len(weights)
    w = weights.astype(np.float64)
    total = w + np.bincount(a, w[b], n) + np.bincount(b, w[a], n)
    core = total >= min_samples
    joined = core[a] & core[b]
    _, component = connected_components(_pair_graph(a[joined], b[joined], n), directed=False)
    labels = np.where(core, component, -1)
    for border, centre in ((a, b), (b, a)):
        take = ~core[border] & core[centre]
        labels[border[take]] = component[centre[take]]
    _, dense = np.unique(labels, return_inverse=True)
    dense = dense.reshape(-1) - (1 if np.any(labels < 0) else 0)
    return np.where(labels < 0, -1, dense).astype(np.int64)


def adaptive_dbscan(xy: FloatArray, config: ClusteringConfig,
                    weights: IntArray | None = None) -> IntArray:
    """Adaptive DBSCAN labels (-1: noise) of road x-y points (module docstring)."""
    if len(xy) == 0:
        return np.zeros(0, dtype=np.int64)
    w = np.ones(len(xy), dtype=np.int64) if weights is None else weights
    scale = config.along_road_scale
    along = adaptive_along_road_radius(xy, config) * scale
    a, b = ellipse_pairs(xy * np.array([scale, 1.0]), along, config.eps_m)
    return dbscan_on_pairs(a, b, w, config.min_samples)


def optics_labels(xy: FloatArray, config: ClusteringConfig) -> IntArray:
    """OPTICS labels (-1: noise) by ``config.optics_extraction``.

    scikit-learn's ``labels_`` are the leaves of the xi hierarchy; on a vehicle the
    reachability rises and falls by more than xi from one cell to the next (a cell's
    neighbours sit one or 1.4 cells away), so the leaves are pieces of vehicles. The
    outermost clusters are those no other contains: what the steep rises of reachability
    at the gaps set apart, within ``optics_max_eps_m``.
    """
    from sklearn.cluster import OPTICS  # a second to import: only when clustering

    if len(xy) < 2:  # OPTICS needs two samples
        return np.full(len(xy), -1, dtype=np.int64)
    model = OPTICS(min_samples=min(config.optics_min_samples, len(xy)),
                   max_eps=config.optics_max_eps_m, xi=config.optics_xi,
                   min_cluster_size=min(config.optics_min_cluster_size, len(xy))).fit(xy)
    if config.optics_extraction == 'leaves':
        return np.asarray(model.labels_, dtype=np.int64)
    labels = np.full(len(xy), -1, dtype=np.int64)
    # rows are [start, end] spans of the ordering, nested or disjoint: widest first
    spans = sorted(model.cluster_hierarchy_.tolist(), key=lambda span: (span[0], -span[1]))
    count, end = 0, -1
    for start, stop in spans:
        if start > end:
            labels[model.ordering_[start:stop + 1]] = count
            count, end = count + 1, stop
    return labels


def cluster_labels(xy: npt.ArrayLike, config: ClusteringConfig) -> IntArray:
    """(N,) cluster label of each road x-y point (-1: noise), by ``config.method``."""
    from sklearn.cluster import DBSCAN  # a second to import: only when clustering

    points = np.asarray(xy, dtype=np.float64)[:, :2]
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    cell_m = config.optics_cell_m if config.method == 'optics' else config.cell_m
    centres, counts, inverse = _ground_cells(points, cell_m)
    scaled = centres * np.array([config.along_road_scale, 1.0])
    if config.method == 'adaptive_dbscan':
        labels = adaptive_dbscan(centres, config, counts)
    elif config.method == 'dbscan':
        labels = DBSCAN(eps=config.eps_m, min_samples=config.min_samples).fit(
            scaled, sample_weight=counts).labels_
    else:
        labels = optics_labels(scaled, config)
    return np.asarray(labels, dtype=np.int64)[inverse]


def split_at_gaps(values: npt.NDArray[np.float64], indices: IntArray, max_extent_m: float,
                  min_gap_m: float) -> list[IntArray]:
    """``indices`` (one cluster) cut at the widest gaps of ``values`` (one road axis) until
    no piece spans more than ``max_extent_m`` or no gap is ``min_gap_m`` wide; 0 never
    cuts."""
    if max_extent_m == 0:
        return [indices]
    pieces, todo = [], [indices]
    while todo:
        piece = todo.pop()
        if np.ptp(values[piece]) <= max_extent_m:  # nearly every cluster: no sort
            pieces.append(piece)
            continue
        order = np.argsort(values[piece], kind='stable')
        gaps = np.diff(values[piece][order])
        if gaps.max(initial=0.0) < min_gap_m:
            pieces.append(piece)
            continue
        cut = int(np.argmax(gaps)) + 1
        todo += [piece[order[:cut]], piece[order[cut:]]]
    return pieces


def tracked_heading(xy: FloatArray, tracked: FloatArray) -> float | None:
    """The heading of the tracked box that holds the centre of ``xy`` (the nearest centre
    if several do), or None; ``tracked`` is (K, 5): centre x, y, heading, length, width."""
    if not len(tracked):
        return None
    d = xy.mean(axis=0) - tracked[:, :2]
    c, s = np.cos(tracked[:, 2]), np.sin(tracked[:, 2])
    held = np.flatnonzero((np.abs(d[:, 0] * c + d[:, 1] * s) <= tracked[:, 3] / 2)
                          & (np.abs(-d[:, 0] * s + d[:, 1] * c) <= tracked[:, 4] / 2))
    if not len(held):
        return None
    return float(tracked[held[np.argmin(np.hypot(*d[held].T))], 2])


def cluster_points(points: npt.ArrayLike | npt.NDArray[np.void],
                   config: ClusteringConfig | None = None,
                   boxes: BoxFitConfig | None = None,
                   tracked: Sequence[OrientedBox] = ()) -> ClusterResult:
    """Cluster a frame's foreground points and filter the clusters.

    Args:
        points: Road-frame foreground points: ``POINT_DTYPE`` or (N, 3) x, y, z [m].
        config: Method, parameters and obstacle filter; default :class:`ClusteringConfig()`.
        boxes: How each cluster's outline box is fitted (the filter measures it, and the
            objects keep it: one fit a cluster); default :class:`BoxFitConfig()`.
        tracked: Boxes of tracked vehicles (heading: their direction of travel). A cluster
            whose centre lies in one is boxed along that heading, not by a search: a side
            view shows one face, the track knows which way the vehicle goes.

    Raises:
        CoreError: On a wrong shape or non-finite coordinates.

    """
    config, boxes = config or ClusteringConfig(), boxes or BoxFitConfig()
    tracked_boxes = np.array([(b.center_x_m, b.center_y_m, b.heading_rad, b.length_m, b.width_m)
                              for b in tracked]).reshape(-1, 5)
    xyz = as_xyz(points)
    labels = cluster_labels(xyz[:, :2], config)
    order = np.argsort(labels, kind='stable')
    ids, starts = np.unique(labels[order], return_index=True)
    groups = np.split(order, starts[1:]) if len(order) else []
    clusters: list[tuple[IntArray, OrientedBox]] = []
    rejected: list[Rejected] = []
    noise = np.zeros(0, dtype=np.int64)
    for label, group in zip(ids, groups, strict=True):
        if label < 0:
            noise = group
            continue
        pieces = [lane for queue in split_at_gaps(xyz[:, 0], group, config.queue_split_length_m,
                                                  config.queue_split_min_gap_m)
                  for lane in split_at_gaps(xyz[:, 1], queue, config.lane_split_width_m,
                                            config.lane_split_min_gap_m)]
        for indices in pieces:
            piece, limits = xyz[indices], config.obstacle_filter
            # Too few points or too low for an object, whatever its outline: no box fit.
            boxed = len(piece) >= limits.min_points and piece[:, 2].max() >= limits.min_height_m
            outline = (outline_box(piece, boxes, heading_hint_rad=tracked_heading(
                piece[:, :2], tracked_boxes)) if boxed else None)
            size = measure_cluster(piece, outline)
            reason = limits.rejection(size)
            if reason is None:
                clusters.append((indices, outline))
            else:
                rejected.append(Rejected(indices, reason, size))
    clusters.sort(key=lambda cluster: len(cluster[0]), reverse=True)
    return ClusterResult(tuple(c for c, _ in clusters), tuple(rejected), noise,
                         tuple(b for _, b in clusters))
