"""Clustering foreground points into objects: DBSCAN, adaptive DBSCAN, OPTICS, the filter."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from lidar_fhwa.core.boxes import fit_box
from lidar_fhwa.core.clustering import (
    CLUSTERING_METHODS,
    ClusteringConfig,
    ClusterSize,
    ObstacleFilter,
    adaptive_along_road_radius,
    cluster_labels,
    cluster_points,
    dbscan_on_pairs,
    ellipse_pairs,
)
from lidar_fhwa.core.errors import ConfigError, CoreError
from lidar_fhwa.core.objects import OrientedBox
from lidar_fhwa.eval.metrics import clusters_cover
from lidar_fhwa.io.frame import POINT_DTYPE
from lidar_fhwa.sim.frames import simulate_frame
from lidar_fhwa.sim.library import draw_vehicle
from lidar_fhwa.sim.scene import RoadScene
from lidar_fhwa.sim.sensors import MountingPose, make_lidar
from lidar_fhwa.sim.vehicles import Vehicle, VehicleShape

LIDAR = make_lidar('VLP-32C', start_azimuth_deg=-90.0)
MOUNT = MountingPose(height_m=2.0)
NEAR_LANE_Y_M = 6.0
NEXT_LANE_Y_M = 9.6


def foreground(vehicles: list[Vehicle]) -> tuple[np.ndarray, np.ndarray]:
    """One VLP-32C sweep of parked vehicles: the points on them in the road frame, labels."""
    frame = simulate_frame(LIDAR, MOUNT, RoadScene([], vehicles), sweep_index=0,
                           sweep_start_s=0.0, stamp_ns=0, rng=np.random.default_rng(0))
    keep = frame.label >= 0
    points = frame.frame.points[keep].copy()
    T_road_sensor = MOUNT.T_road_sensor()
    xyz = np.stack([points['x'], points['y'], points['z']], axis=1).astype(np.float64)
    road = xyz @ T_road_sensor[:3, :3].T + T_road_sensor[:3, 3]
    points['x'], points['y'], points['z'] = road.T
    return points, frame.label[keep]


def parked(vehicle_id: int, shape: VehicleShape, x_m: float, lane_y_m: float) -> Vehicle:
    return Vehicle.constant_speed(vehicle_id, shape, lane_y_m=lane_y_m, x0_m=x_m, speed_mps=0.0)


def covers(vehicles: list[Vehicle], config: ClusteringConfig) -> np.ndarray:
    """(vehicles, clusters) clusters_cover of the clustered scene."""
    points, label = foreground(vehicles)
    result = cluster_points(points, config)
    truth = [np.flatnonzero(label == v.vehicle_id) for v in vehicles]
    return clusters_cover(truth, list(result.clusters))


def one_cluster_each(cover: np.ndarray) -> bool:
    """Every vehicle is exactly one cluster and every cluster one vehicle."""
    return cover.shape[0] == cover.shape[1] and bool(np.all(cover.sum(axis=1) == 1)
                                                      and np.all(cover.sum(axis=0) == 1))


@pytest.fixture(scope='module')
def sedans() -> tuple[VehicleShape, VehicleShape]:
    return (draw_vehicle('sedan', np.random.default_rng(1)),
            draw_vehicle('sedan', np.random.default_rng(2)))


@pytest.mark.parametrize('method', CLUSTERING_METHODS)
@pytest.mark.parametrize('x_m', [-20.0, 5.0, 35.0])
def test_two_cars_side_by_side_in_adjacent_lanes_are_two_clusters(sedans, method, x_m) -> None:
    vehicles = [parked(0, sedans[0], x_m, NEAR_LANE_Y_M),
                parked(1, sedans[1], x_m + 1.0, NEXT_LANE_Y_M)]
    assert one_cluster_each(covers(vehicles, ClusteringConfig(method=method)))


@pytest.mark.parametrize('method', CLUSTERING_METHODS)
@pytest.mark.parametrize(('truck_name', 'gap_m', 'x_m'), [
    ('box_truck', 1.5, 0.0), ('box_truck', 2.0, 15.0),
    ('tractor_53ft_van', 1.5, 0.0), ('tractor_53ft_van', 2.0, 15.0)])
def test_a_car_tailgating_a_truck_is_two_clusters(sedans, method, truck_name, gap_m,
                                                  x_m) -> None:
    truck = draw_vehicle(truck_name, np.random.default_rng(4))
    car_x = x_m - truck.length_m / 2 - gap_m - sedans[0].length_m / 2
    vehicles = [parked(0, truck, x_m, NEAR_LANE_Y_M), parked(1, sedans[0], car_x, NEAR_LANE_Y_M)]
    assert one_cluster_each(covers(vehicles, ClusteringConfig(method=method)))


@pytest.mark.parametrize('method', CLUSTERING_METHODS)
@pytest.mark.parametrize(('seed', 'x_m'), [(0, -20.0), (1, 0.0), (2, 20.0), (3, 8.0)])
def test_a_53ft_tractor_trailer_is_one_cluster_and_one_box_of_its_length(method, seed,
                                                                         x_m) -> None:
    semi = draw_vehicle('tractor_53ft_van', np.random.default_rng(seed))
    points, label = foreground([parked(0, semi, x_m, NEAR_LANE_Y_M)])
    result = cluster_points(points, ClusteringConfig(method=method))
    assert len(result.clusters) == 1  # the cab-trailer gap splits nothing off
    assert len(result.clusters[0]) > 0.95 * len(points)
    box = fit_box(points[result.clusters[0]])
    assert box.length_m == pytest.approx(semi.length_m, abs=0.4)
    assert abs(box.heading_rad) < np.radians(2.0)


@pytest.mark.parametrize('x_m', [50.0, -50.0, 55.0])
def test_a_far_sparse_truck_is_one_cluster_for_adaptive_dbscan_but_not_for_plain_dbscan(
        x_m) -> None:
    semi = draw_vehicle('tractor_53ft_van', np.random.default_rng(0))
    points, label = foreground([parked(0, semi, x_m, NEAR_LANE_Y_M)])
    assert len(points) < 500  # sparse: a near one returns 18,000
    adaptive = cluster_points(points, ClusteringConfig(method='adaptive_dbscan'))
    plain = cluster_points(points, ClusteringConfig(method='dbscan'))
    assert len(adaptive.clusters) == 1 and len(adaptive.clusters[0]) > 0.9 * len(points)
    # plain DBSCAN with the near radius breaks it into pieces (kept or rejected)
    assert len(plain.clusters) + len(plain.rejected) > 1


def test_the_adaptive_radius_grows_with_range_along_a_near_lane() -> None:
    config = ClusteringConfig()
    xy = np.array([[0.0, 6.0], [20.0, 6.0], [30.0, 6.0], [40.0, 6.0], [80.0, 6.0]])
    radius = adaptive_along_road_radius(xy, config)
    assert radius[0] == radius[1] == config.along_road_eps_m
    assert radius[1] < radius[2] < radius[3]
    assert radius[4] == config.max_along_road_eps_m


def test_ellipse_pairs_list_each_pair_once_and_only_within_the_longer_ellipse() -> None:
    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 10, (300, 2))
    along = rng.uniform(0.5, 2.0, 300)
    a, b = ellipse_pairs(xy, along, 0.5)
    keys = np.minimum(a, b) * 300 + np.maximum(a, b)
    assert len(np.unique(keys)) == len(keys) and np.all(a != b)
    i, j = np.triu_indices(300, k=1)
    reach = np.maximum(along[i], along[j])
    d = xy[i] - xy[j]
    expected = (d[:, 0] / reach) ** 2 + (d[:, 1] / 0.5) ** 2 <= 1.0
    assert set(keys.tolist()) == set((i[expected] * 300 + j[expected]).tolist())


def test_dbscan_on_pairs_matches_scikit_learn_with_one_radius() -> None:
    from sklearn.cluster import DBSCAN

    rng = np.random.default_rng(1)
    xy = np.concatenate([rng.normal(c, 0.3, (80, 2)) for c in ((0, 0), (3, 0), (0, 4))]
                        + [rng.uniform(-2, 6, (40, 2))])
    weights = rng.integers(1, 4, len(xy))
    a, b = ellipse_pairs(xy, np.full(len(xy), 0.4), 0.4)
    ours = dbscan_on_pairs(a, b, weights, 6)
    theirs = DBSCAN(eps=0.4, min_samples=6).fit(xy, sample_weight=weights).labels_
    assert np.array_equal(ours < 0, theirs < 0)
    for label in np.unique(theirs[theirs >= 0]):  # the same partition of the core points
        assert len(np.unique(ours[theirs == label])) == 1


def test_the_obstacle_filter_rejects_a_pole_and_a_too_small_cluster_with_the_reason() -> None:
    rng = np.random.default_rng(0)
    pole = np.column_stack([rng.uniform(9.85, 10.15, 400), rng.uniform(7.85, 8.15, 400),
                            rng.uniform(0.0, 4.5, 400)])
    small = np.column_stack([rng.normal(-5.0, 0.05, 12), rng.normal(7.0, 0.05, 12),
                             rng.uniform(0.5, 1.5, 12)])
    car = np.column_stack([rng.uniform(0.0, 4.5, 800), np.full(800, 5.1),
                           rng.uniform(0.2, 1.4, 800)])
    result = cluster_points(np.concatenate([pole, small, car]), ClusteringConfig())
    assert len(result.clusters) == 1 and np.all(result.clusters[0] >= 412)
    assert len(result.rejected) == 2
    pole_rejected, small_rejected = sorted(result.rejected, key=lambda r: int(r.indices.min()))
    assert np.array_equal(np.sort(pole_rejected.indices), np.arange(400))
    assert pole_rejected.reason.startswith('length_m 0.299')
    assert 'height_to_length' in pole_rejected.reason and 'pole-like' in pole_rejected.reason
    assert small_rejected.reason.startswith('point_count 12 < min 20')
    assert small_rejected.size.point_count == 12
    assert math.isnan(small_rejected.size.length_m)  # too few points: not boxed at all


def test_a_cluster_inside_a_tracked_box_takes_the_track_heading_others_are_searched() -> None:
    sedan = draw_vehicle('sedan', np.random.default_rng(3))
    points, label = foreground([parked(1, sedan, 2.0, NEAR_LANE_Y_M),
                                parked(2, sedan, -12.0, NEAR_LANE_Y_M)])
    xyz = np.stack([points['x'], points['y'], points['z']], axis=1).astype(np.float64)
    # both cars turned 3 degrees on the road, as a one-sided view can make a search believe
    yaw = math.radians(3.0)
    for vehicle_id in (1, 2):
        mine = label == vehicle_id
        centre = xyz[mine, :2].mean(axis=0)
        d = xyz[mine, :2] - centre
        xyz[mine, :2] = centre + d @ np.array([[math.cos(yaw), math.sin(yaw)],
                                               [-math.sin(yaw), math.cos(yaw)]])
    tracked = OrientedBox(float(xyz[label == 1, 0].mean()), float(xyz[label == 1, 1].mean()),
                          sedan.length_m + 1.0, sedan.width_m + 1.0, 0.0)
    result = cluster_points(xyz, ClusteringConfig(), tracked=[tracked])
    assert len(result.clusters) == 2
    outline = {int(np.bincount(label[c]).argmax()): box
               for c, box in zip(result.clusters, result.outlines, strict=True)}
    assert outline[1].heading_rad == 0.0  # along the track: it spans the points along x
    assert outline[1].length_m == pytest.approx(np.ptp(xyz[label == 1, 0]))
    assert math.degrees(outline[2].heading_rad) == pytest.approx(3.0, abs=1.0)  # searched


@pytest.mark.parametrize(('size', 'reason'), [
    (ClusterSize(500, 4.5, 1.8, 0.4, 8.1), 'height_m 0.4 m < min 1.1 m'),
    (ClusterSize(9, 0.3, 0.3, 3.0, 0.09), 'point_count 9 < min 20; length_m 0.3 m < min 0.8 m; '
     'height_to_length 10 > max 4 (pole-like: 3.00 m tall on 0.30 m)'),
    (ClusterSize(500, 45.0, 2.5, 4.0, 112.5), 'length_m 45 m > max 40 m'),
    (ClusterSize(500, 12.0, 7.0, 3.0, 84.0), 'width_m 7 m > max 6 m'),
    (ClusterSize(500, 4.5, 1.8, 1.5, 8.1), None),
])
def test_the_obstacle_filter_names_the_bound_a_cluster_breaks(size, reason) -> None:
    assert ObstacleFilter().rejection(size) == reason


@pytest.mark.parametrize('method', CLUSTERING_METHODS)
def test_empty_and_tiny_inputs_give_empty_results(method) -> None:
    config = ClusteringConfig(method=method)
    empty = cluster_points(np.zeros(0, dtype=POINT_DTYPE), config)
    assert empty.clusters == () and empty.rejected == () and len(empty.noise) == 0
    assert cluster_labels(np.zeros((0, 2)), config).shape == (0,)
    for count in (1, 2, 3):
        points = np.column_stack([np.arange(count) * 0.05 + 10.0, np.full(count, 6.0),
                                  np.full(count, 1.0)])
        result = cluster_points(points, config)
        assert result.clusters == ()
        kept = sum(len(r.indices) for r in result.rejected) + len(result.noise)
        assert kept == count


def test_non_finite_points_raise_with_the_count() -> None:
    points = np.array([[1.0, 2.0, 0.5], [np.nan, 2.0, 0.5]])
    with pytest.raises(CoreError, match='1 non-finite coordinates'):
        cluster_points(points)
    with pytest.raises(CoreError, match=r'\(N, 2\) or \(N, 3\)'):
        cluster_points(np.zeros((4, 5)))


@pytest.mark.parametrize(('changes', 'match'), [
    ({'method': 'kmeans'}, "method must be one of .*'kmeans'"),
    ({'eps_m': -1.0}, 'eps_m must be finite and > 0, got -1.0'),
    ({'along_road_eps_m': float('nan')}, 'along_road_eps_m must be finite'),
    ({'max_along_road_eps_m': 1.0}, 'max_along_road_eps_m must be >= along_road_eps_m'),
    ({'cell_m': 0.8}, 'cell_m must be in'),
    ({'min_samples': 0}, 'min_samples must be >= 1, got 0'),
    ({'optics_xi': 1.5}, 'optics_xi must be in'),
    ({'optics_extraction': 'middle'}, "optics_extraction must be one of .*'middle'"),
    ({'lane_split_width_m': -1.0}, 'lane_split_width_m must be finite and >= 0'),
    ({'queue_split_length_m': float('inf')}, 'queue_split_length_m must be finite'),
])
def test_a_bad_clustering_config_raises_naming_the_field(changes, match) -> None:
    with pytest.raises(ConfigError, match=match):
        replace(ClusteringConfig(), **changes)


@pytest.mark.parametrize(('changes', 'match'), [
    ({'min_length_m': 5.0, 'max_length_m': 1.0}, 'min_length_m <= max_length_m'),
    ({'min_points': -1}, 'min_points <= max_points'),
    ({'max_height_to_length': 0.0}, 'max_height_to_length must be > 0'),
])
def test_a_bad_obstacle_filter_raises_naming_the_bounds(changes, match) -> None:
    with pytest.raises(ConfigError, match=match):
        replace(ObstacleFilter(), **changes)


@pytest.mark.parametrize('method', CLUSTERING_METHODS)
def test_vehicles_abreast_that_the_radius_joins_are_cut_apart_between_the_lanes(
        method: str) -> None:
    # Two vans 2.2 m wide in lanes 3.1 m apart leave a 0.9 m gap: under the 1 m radius
    # across the road, so the clustering joins them; the cut between lanes parts them.
    rng = np.random.default_rng(0)
    vans = []
    for lane_y in (5.5, 8.6):
        v = np.zeros(2000, dtype=POINT_DTYPE)
        v['x'] = rng.uniform(10.0, 15.5, len(v))
        v['y'] = rng.uniform(lane_y - 1.1, lane_y + 1.1, len(v))
        v['z'] = rng.uniform(0.3, 2.2, len(v))
        vans.append(v)
    points = np.concatenate(vans)
    joined = cluster_points(points, ClusteringConfig(method=method, lane_split_width_m=0.0))
    assert len(joined.clusters) == 1
    result = cluster_points(points, ClusteringConfig(method=method))
    assert sorted(len(c) for c in result.clusters) == [2000, 2000]
    assert all(len(np.unique(c // 2000)) == 1 for c in result.clusters)


@pytest.mark.parametrize('method', ('dbscan', 'adaptive_dbscan'))
def test_a_standing_queue_joined_longer_than_any_vehicle_is_cut_not_dropped(method) -> None:
    # A 20 m truck and three cars nose to tail, 1.2 m apart: under the along-road radius,
    # one 37 m cluster, longer than the 32 m the obstacle filter passes here.
    rng = np.random.default_rng(1)
    bodies = [(0.0, 20.0), (21.2, 25.7), (26.9, 31.4), (32.6, 37.1)]
    parts = []
    for lo, hi in bodies:
        p = np.zeros(1500, dtype=POINT_DTYPE)
        p['x'], p['y'] = rng.uniform(lo, hi, len(p)), rng.uniform(4.6, 6.4, len(p))
        p['z'] = rng.uniform(0.3, 2.0, len(p))
        parts.append(p)
    queue = np.concatenate(parts)
    strict = ObstacleFilter(max_length_m=32.0)
    whole = cluster_points(queue, ClusteringConfig(method=method, queue_split_length_m=0.0,
                                                   obstacle_filter=strict))
    assert whole.clusters == () and len(whole.rejected) == 1
    cut = cluster_points(queue, ClusteringConfig(method=method, obstacle_filter=strict))
    assert sum(len(c) for c in cut.clusters) == len(queue)
    assert all(np.ptp(queue['x'][c]) <= 32.0 for c in cut.clusters)
