"""Carriages measured from simulated inspection-station passes, reconstructed as the graph
would (the tracker's speed 1 % off), against the simulator's truth."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from lidar_fhwa.core.errors import ConfigError, InspectionError
from lidar_fhwa.core.inspection import (
    DENSE_VOXELS,
    CarriageMeasurement,
    InspectionConfig,
    dust_echoes,
    floor_edge,
    inspect_carriage,
    mls_smooth,
    normal_alignment,
    pair_distances,
    point_at_pass_time,
    segment_carriage,
    smallest_eigenvector,
    voxel_thin,
)
from lidar_fhwa.core.reconstruction import VehicleModel, yaw_pose
from lidar_fhwa.core.size_limits import OversizeAlarm
from lidar_fhwa.eval.carriage_plot import carriage_frame_points, carriage_title, plot_carriage
from lidar_fhwa.sim.inspection_passes import (
    PAPER_VEHICLES,
    CarriageSpec,
    InspectionPass,
    PassOptions,
    carriage_truck,
    reconstruct_inspection_pass,
    simulate_inspection_pass,
)

TOLERANCE_M = 0.05
"""The paper's +-5 cm on length, width, height, and issue 7's on tie-bar positions."""
CORNER_TOLERANCE_M = 0.08

CASES = {
    'open_with_tie_bars': (PAPER_VEHICLES['paper_2'], PassOptions(speed_mps=5.0)),
    'closed_box': (CarriageSpec(7.0, open_top=False, wall_height_m=2.4, floor_height_m=1.0,
                                cab_gap_m=0.3), PassOptions(speed_mps=5.5)),
    # A cab 1.8 m taller than the walls, 15 cm ahead of them: it hides the carriage's front
    # from the upper sensor once the truck is past.
    'hidden_by_cab': (CarriageSpec(6.0, wall_height_m=1.0, floor_height_m=1.1, cab_height_m=3.9,
                                   cab_gap_m=0.15, tie_bars_x_m=(2.0, 4.0)),
                      PassOptions(speed_mps=5.0)),
    'cargo_heaped': (CarriageSpec(7.5, wall_height_m=1.2, tie_bars_x_m=(1.5, 3.75, 6.0),
                                  cargo_fill=1.5), PassOptions(speed_mps=5.0)),
    'reversed': (CarriageSpec(6.5, tie_bars_x_m=(2.0, 4.5)),
                 PassOptions(speed_mps=5.0, direction=-1)),
    'heavy_dust': (CarriageSpec(6.5, tie_bars_x_m=(3.2,)),
                   PassOptions(speed_mps=5.0, dust_rate=0.03)),
    'upper_sensor_only': (PAPER_VEHICLES['paper_2'],
                          PassOptions(speed_mps=5.0, sensors=('upper',))),
    'lower_sensor_only': (PAPER_VEHICLES['paper_2'],
                          PassOptions(speed_mps=5.0, sensors=('lower',))),
    # A roof 3.9 m up: the upper sensor sees its far edge only far along the lane.
    'tall_closed_box': (CarriageSpec(9.8, open_top=False, wall_height_m=2.65,
                                     floor_height_m=1.22, cab_gap_m=0.3),
                        PassOptions(speed_mps=3.9)),
    # A load heaped level with the walls: it covers the top as a roof would.
    'heaped_level': (CarriageSpec(5.0, wall_height_m=0.95, cargo_fill=0.97,
                                  tie_bars_x_m=(0.64, 1.3, 2.11, 2.77, 3.45, 4.31)),
                     PassOptions(speed_mps=5.0)),
    # A heap whose rear slope rises past the first bar's height a few centimetres behind it.
    'bar_beside_slope': (CarriageSpec(6.76, width_m=2.5, wall_height_m=1.24,
                                      floor_height_m=1.18, tie_bars_x_m=(1.48, 2.77, 3.8, 5.53),
                                      cargo_fill=1.06, cab_height_m=3.36, cab_gap_m=0.17),
                         PassOptions(speed_mps=5.0)),
    # A heap whose rear slope passes 7 cm under the first bar: the benchmark's one miss.
    'bar_over_slope': (CarriageSpec(11.18, width_m=2.6, wall_height_m=1.53,
                                    floor_height_m=1.26,
                                    tie_bars_x_m=(2.19, 3.44, 5.76, 7.77, 9.66),
                                    cargo_fill=1.16, cab_height_m=3.37, cab_gap_m=0.45),
                       PassOptions(speed_mps=5.0)),
    # The cab 5 cm ahead of the carriage: no gap to find between them.
    'cab_flush': (CarriageSpec(6.0, tie_bars_x_m=(3.0,), cab_gap_m=0.05),
                  PassOptions(speed_mps=5.0)),
}


@dataclass(frozen=True)
class Inspected:
    inspection: InspectionPass
    model: VehicleModel


@cache
def inspected(case: str) -> Inspected:
    spec, options = CASES[case]
    inspection = simulate_inspection_pass(carriage_truck(spec), options, seed=7)
    return Inspected(inspection, reconstruct_inspection_pass(inspection))


@cache
def measured(case: str) -> CarriageMeasurement:
    done = inspected(case)
    return inspect_carriage(done.model.points, near=done.inspection.near)


def dimension_errors(case: str) -> dict[str, float]:
    truth, m = inspected(case).inspection.carriage, measured(case)
    return {'length_m': m.length_m - truth.length_m, 'width_m': m.width_m - truth.width_m,
            'height_m': m.height_m - truth.height_m,
            'floor_height_m': m.floor_height_m - truth.floor_height_m}


def corner_error(case: str) -> float:
    done, m = inspected(case), measured(case)
    corner = point_at_pass_time(m.rear_corner, frame_stamps_ns=done.model.frame_stamps_ns,
                                frame_poses=done.model.frame_poses,
                                pass_time_ns=done.model.pass_time_ns)
    return float(np.linalg.norm(corner - done.inspection.true_rear_corner()))


@pytest.mark.parametrize('case', ['open_with_tie_bars', 'hidden_by_cab', 'cargo_heaped',
                                  'reversed', 'heavy_dust'])
def test_open_carriages_are_measured_within_5_cm(case: str) -> None:
    errors = dimension_errors(case)
    assert all(abs(e) <= TOLERANCE_M for e in errors.values()), errors
    assert measured(case).open_top
    assert corner_error(case) <= CORNER_TOLERANCE_M


@pytest.mark.parametrize('case', ['open_with_tie_bars', 'hidden_by_cab', 'reversed',
                                  'heavy_dust'])
def test_every_tie_bar_is_found_within_5_cm_of_the_truth(case: str) -> None:
    truth = inspected(case).inspection.carriage.tie_bars_x_m
    found = measured(case).tie_bars_x_m
    assert len(found) == len(truth), (found, truth)
    assert np.allclose(found, truth, atol=TOLERANCE_M), (found, truth)


def test_a_closed_box_is_measured_and_reported_closed() -> None:
    errors = dimension_errors('closed_box')
    m = measured('closed_box')
    assert not m.open_top
    assert m.tie_bars_x_m == ()
    # The box's flat sides leave its ends and wheels to fix the slide along it: registered
    # with the station's settings, those are enough.
    assert all(abs(e) <= TOLERANCE_M for e in errors.values()), errors
    assert not m.needs_review, m.review_reasons


def test_a_tall_box_whose_roof_edge_hides_takes_its_width_from_the_rear_face() -> None:
    done, m = inspected('tall_closed_box'), measured('tall_closed_box')
    truth = done.inspection.carriage
    # What the roof shows of its far edge lies well inside it ...
    points = done.model.points
    roof = points[np.abs(points[:, 2] - truth.height_m) < 0.05]
    far_edge = np.percentile(done.inspection.near * -roof[:, 1], 99.5)
    assert far_edge < truth.width_m / 2 - 0.1, far_edge
    # ... the rear face spans the width.
    assert abs(m.width_m - truth.width_m) <= TOLERANCE_M, m.width_m - truth.width_m
    assert not m.needs_review, m.review_reasons


def test_cargo_heaped_over_the_walls_raises_the_overall_height_not_the_walls() -> None:
    m, truth = measured('cargo_heaped'), inspected('cargo_heaped').inspection.carriage
    assert abs(m.height_m - truth.height_m) <= TOLERANCE_M
    assert m.overall_height_m > truth.height_m + 0.3
    # The heap hides some bars; none is reported where there is none.
    assert all(min(abs(x - t) for t in truth.tie_bars_x_m) <= TOLERANCE_M
               for x in m.tie_bars_x_m), m.tie_bars_x_m
    assert not m.needs_review, m.review_reasons


def test_a_load_level_with_the_walls_leaves_the_carriage_open_and_its_clear_bars_found() -> None:
    spec = CASES['heaped_level'][0]
    m = measured('heaped_level')
    assert m.open_top
    # The level heap reaches 3.5 cm up the four middle bars' 6 cm; the two over its slopes
    # stand clear. Those are found, and no bar where there is none (a bar 2.5 cm proud of
    # the heap may be found or not).
    assert len(spec.visible_tie_bars_x_m) == 2
    for x in spec.visible_tie_bars_x_m:
        assert np.min(np.abs(np.subtract(m.tie_bars_x_m, x))) <= TOLERANCE_M, m.tie_bars_x_m
    for x in m.tie_bars_x_m:
        assert np.min(np.abs(np.subtract(spec.tie_bars_x_m, x))) <= TOLERANCE_M, m.tie_bars_x_m


@pytest.mark.parametrize(('case', 'visible'), [
    # The heap buries the two middle bars; the slope rising beside the first reaches its
    # height, and a mixture's component there held both (its faces turn, the slope's not).
    ('bar_beside_slope', (1.48, 5.53)),
    # One component held the first bar and the slope under it: too deep for a bar.
    ('bar_over_slope', (2.19, 9.66)),
])
def test_a_bar_by_a_heaps_slope_is_told_from_the_slope(case: str,
                                                       visible: tuple[float, ...]) -> None:
    spec = CASES[case][0]
    m = measured(case)
    assert spec.visible_tie_bars_x_m == visible
    assert len(m.tie_bars_x_m) == len(visible), m.tie_bars_x_m
    assert np.allclose(m.tie_bars_x_m, visible, atol=TOLERANCE_M)


def test_normals_of_one_plane_align_and_a_bars_round_faces_do_not() -> None:
    rng = np.random.default_rng(3)
    plane = np.tile([0.6, 0.0, 0.8], (200, 1)) * rng.choice([-1, 1], (200, 1))  # unsigned
    assert normal_alignment(plane) == pytest.approx(1.0)
    angle = rng.uniform(0, np.pi, 2000)  # round a bar along y
    round_bar = np.stack([np.sin(angle), np.zeros_like(angle), np.cos(angle)], axis=1)
    assert normal_alignment(round_bar) == pytest.approx(0.5, abs=0.03)


def test_heavy_dust_is_removed_and_does_not_call_for_review() -> None:
    m = measured('heavy_dust')
    assert m.dust_removed > 0
    assert m.hausdorff_m < InspectionConfig().review_hausdorff_m


def _wall(rng: np.random.Generator, noise_m: float) -> tuple[np.ndarray, np.ndarray]:
    """A 3 x 2 m wall on a 3 cm grid, turned 30 deg about z and tilted 10 deg, with
    ``noise_m`` of noise along its normal; returns the points and the normal."""
    u, v = np.meshgrid(np.arange(0, 3, 0.03), np.arange(0, 2, 0.03))
    turn, tilt = np.radians(30), np.radians(10)
    along = np.array([np.cos(turn), np.sin(turn), 0.0])
    normal = np.array([-np.sin(turn) * np.cos(tilt), np.cos(turn) * np.cos(tilt), np.sin(tilt)])
    up = np.cross(normal, along)
    offset = rng.normal(0, noise_m, u.size) if noise_m else np.zeros(u.size)
    wall = (np.array([5.0, -3.0, 1.0]) + u.ravel()[:, None] * along + v.ravel()[:, None] * up
            + offset[:, None] * normal)
    return wall, normal


def test_moving_least_squares_puts_a_noisy_wall_back_on_its_plane() -> None:
    rng = np.random.default_rng(4)
    wall, normal = _wall(rng, 0.005)
    lone = np.array([[20.0, 20.0, 20.0]])
    xyz = np.vstack([wall, lone])
    pairs = cKDTree(xyz).query_pairs(0.06, output_type='ndarray')
    smooth, normals = mls_smooth(xyz, pairs, pair_distances(xyz, pairs), 0.06)
    inner = np.ones(len(wall), bool)  # the wall's own edges tilt: the inside is judged
    inner &= np.linalg.norm(wall - wall.mean(axis=0), axis=1) < 0.8
    height = (smooth[:-1][inner] - wall.mean(axis=0)) @ normal
    assert np.std((wall[inner] - wall.mean(axis=0)) @ normal) > 0.0045
    assert np.std(height) < 0.002
    turned = np.degrees(np.arccos(np.minimum(np.abs(normals[:-1][inner] @ normal), 1.0)))
    assert np.median(turned) < 5.0  # 5 mm of noise across 6 cm turns a plane that much
    assert np.array_equal(smooth[-1], lone[0])  # no neighbours: it stays
    # Each point as the method says, one at a time: the plane of its neighbours within the
    # radius, Gaussian-weighted, by numpy's eigh.
    for k in rng.choice(len(wall), 50, replace=False):
        near = xyz[np.linalg.norm(xyz - xyz[k], axis=1) <= 0.06]
        w = np.exp(-2 * np.sum((near - xyz[k]) ** 2, axis=1) / 0.06 ** 2)
        centre = w @ near / w.sum()
        plane = np.linalg.eigh(((near - centre).T * w) @ (near - centre) / w.sum())[1][:, 0]
        assert abs(abs(plane @ normals[k]) - 1.0) < 1e-9
        assert np.allclose(smooth[k], xyz[k] - ((xyz[k] - centre) @ plane) * plane, atol=1e-9)


@pytest.mark.parametrize('eigenvalues', [(1e-6, 2e-4, 9e-4), (1e-6, 1e-6, 1e-3),
                                         (1e-6, 1e-3, 1e-3), (1e-3, 1e-3, 1e-3), (0, 0, 0)],
                         ids=['plane', 'line', 'disc', 'ball', 'zero'])
def test_the_smallest_eigenvector_is_numpys_for_planes_lines_and_balls(
        eigenvalues: tuple[float, float, float]) -> None:
    rng = np.random.default_rng(5)
    turns = np.linalg.qr(rng.normal(size=(2000, 3, 3)))[0]
    A = np.einsum('nij,j,nkj->nik', turns, eigenvalues, turns)
    vector = smallest_eigenvector({(k, m): A[:, k, m] for k in range(3) for m in range(k, 3)})
    assert np.allclose(np.linalg.norm(vector, axis=1), 1.0)
    residual = np.einsum('nij,nj->ni', A, vector) - eigenvalues[0] * vector
    # Two equal eigenvalues cost the closed form half its digits (arccos near its end).
    assert np.abs(residual).max() < 1e-7 * max(max(eigenvalues), 1e-3)
    if eigenvalues[0] < eigenvalues[1]:  # one such vector: numpy's, up to its sign
        assert np.allclose(np.abs(np.einsum('nd,nd->n', vector, np.linalg.eigh(A)[1][:, :, 0])),
                           1.0)


@pytest.mark.parametrize('stray', [False, True], ids=['dense_grid', 'stray_echo_sorted'])
def test_thinning_keeps_the_first_point_of_every_occupied_voxel(stray: bool) -> None:
    rng = np.random.default_rng(7)
    # On both sides of the origin, as a vehicle frame's points are, five a voxel, with
    # duplicate rows; an echo 300 m off spreads the voxels past a dense grid's.
    xyz = rng.uniform((-0.6, -0.15, 0.0), (0.6, 0.15, 0.3), (20000, 3))
    xyz = np.vstack([xyz, xyz[:50], [[300.0, 20.0, 10.0]] if stray else np.empty((0, 3))])
    spread = np.prod(np.floor(np.ptp(xyz, axis=0) / 0.03) + 1)
    assert (spread > DENSE_VOXELS) == stray
    thin = voxel_thin(xyz, 0.03)
    keys = np.floor((xyz - xyz.min(axis=0)) / 0.03).astype(np.int64)
    voxels, first = np.unique(keys, axis=0, return_index=True)
    assert len(voxels) < len(xyz) / 4
    assert np.array_equal(thin, xyz[first])  # in the voxels' order, each voxel's first


def test_dust_is_the_points_with_few_neighbours_and_no_surface_point_is() -> None:
    rng = np.random.default_rng(6)
    wall, _ = _wall(rng, 0.002)
    # Thinned to one point a voxel, a surface is a grid shaken within its cells.
    wall += rng.uniform(-0.015, 0.015, wall.shape)
    dust = rng.uniform((3.0, -5.0, -1.0), (9.0, 1.0, 4.0), (300, 3))
    xyz = np.vstack([wall, dust])
    tree = cKDTree(xyz)
    pairs = tree.query_pairs(0.06, output_type='ndarray')
    found = dust_echoes(xyz, tree, pairs, pair_distances(xyz, pairs), 8, 4.0, seed=0)
    assert found[len(wall):].mean() > 0.95
    assert found[:len(wall)].mean() < 0.01
    # The threshold from a sample, and the pairs' shortcut: the same points as every point's
    # eight nearest against the whole cloud's median and MAD.
    mean = tree.query(xyz, 9)[0][:, 1:].mean(axis=1)
    median = np.median(mean)
    exact = mean > median + 4.0 * 1.4826 * np.median(np.abs(mean - median))
    assert np.mean(found != exact) < 0.001


def test_a_clean_pass_needs_no_review() -> None:
    m = measured('open_with_tie_bars')
    assert not m.needs_review, m.review_reasons
    assert m.mae_m < InspectionConfig().review_mae_m


def test_without_the_lower_sensor_the_floor_is_flagged_for_review() -> None:
    m = measured('upper_sensor_only')
    assert m.needs_review
    assert 'floor_unseen' in m.review_reasons


def test_without_the_upper_sensor_the_side_wall_is_missing_and_says_so() -> None:
    # The lower sensor sees the side up to about 1.4 m abreast and 2.3 m at its field's
    # edges: too little of the side band for a carriage.
    done = inspected('lower_sensor_only')
    with pytest.raises(InspectionError, match='no upper sensor'):
        inspect_carriage(done.model.points, near=done.inspection.near)


def test_a_carriage_measured_more_than_10_cm_wrong_is_flagged_for_review() -> None:
    errors = dimension_errors('cab_flush')
    assert max(abs(e) for e in errors.values()) > 0.1, errors
    m = measured('cab_flush')
    assert m.needs_review
    assert 'no_cab_gap' in m.review_reasons


def test_a_box_whose_rear_half_registers_two_ways_comes_out_its_length() -> None:
    """A 12.8 m closed box at 2 m/s, turned round. One registration of its rear half, before
    the rear face is in sight, settles 0.31 m off one way (the wheels hold two minima); run
    both ways, that edge is left out and the motion prior bridges it."""
    spec = CarriageSpec(12.77, width_m=2.45, wall_height_m=2.54, floor_height_m=1.22,
                        open_top=False, cab_height_m=3.28, cab_gap_m=1.22)
    options = PassOptions(speed_mps=2.04, direction=-1, lane_y_m=-0.16, dust_rate=0.0046)
    inspection = simulate_inspection_pass(carriage_truck(spec), options, seed=9)
    model = reconstruct_inspection_pass(inspection)
    m = inspect_carriage(model.points, near=inspection.near,
                         motion_residual_m=model.motion_residual_m)
    assert abs(m.length_m - inspection.carriage.length_m) <= TOLERANCE_M
    assert model.motion_residual_m < InspectionConfig().review_motion_m
    assert not m.needs_review, m.review_reasons


def test_a_model_whose_registered_motion_jumps_is_flagged_for_review() -> None:
    done = inspected('closed_box')
    assert done.model.motion_residual_m < InspectionConfig().review_motion_m
    m = inspect_carriage(done.model.points, near=done.inspection.near, motion_residual_m=0.3)
    assert 'motion' in m.review_reasons
    assert m.needs_review


def test_a_model_with_a_misregistered_rear_is_flagged_for_review() -> None:
    # The side walls' rear 1.5 m of a good model again, 0.3 m further back: frames that saw
    # the side registered 0.3 m off those that saw the rear face.
    done = inspected('open_with_tie_bars')
    points = done.model.points
    walls = np.abs(points[:, 1]) > np.percentile(np.abs(points[:, 1]), 99) - 0.1
    rear = points[(points[:, 0] < points[:, 0].min() + 1.5) & walls] - (0.3, 0.0, 0.0)
    m = inspect_carriage(np.concatenate([points, rear]), near=done.inspection.near)
    assert m.needs_review, m


@pytest.mark.parametrize(('points', 'match'), [
    (np.zeros((0, 3)), 'at least'),
    (np.zeros((10, 2)), 'shape'),
    (np.full((1000, 3), np.nan), 'finite'),
])
def test_points_that_are_no_model_raise(points: np.ndarray, match: str) -> None:
    with pytest.raises(InspectionError, match=match):
        inspect_carriage(points)


@pytest.mark.parametrize(('unseen_m', 'far_wall'), [(0.1, False), (0.4, True)],
                         ids=['short_hole', 'long_hole_far_wall_seen'])
def test_the_cab_gap_holding_a_stray_point_is_still_the_gap(unseen_m: float,
                                                            far_wall: bool) -> None:
    # The near side's face in the side band, 10 points a 2 cm bin: a carriage from x = 0 to
    # 8 m with a stretch at 5.5 m that no sensor saw, a 0.3 m cab gap with one stray echo
    # in it, the cab's side to 10.3 m; and maybe the carriage's far wall, seen through its
    # open top, there where the near side is not.
    x, z = np.meshgrid(np.arange(0.0, 10.3, 0.01), np.arange(1.5, 2.41, 0.2))
    side = np.column_stack([x.ravel(), np.full(x.size, -1.25), z.ravel()])
    unseen = (side[:, 0] >= 5.5) & (side[:, 0] < 5.5 + unseen_m)
    gap = (side[:, 0] >= 8.0) & (side[:, 0] < 8.3)
    points = [side[~unseen & ~gap], [[8.15, -1.25, 2.0]]]
    if far_wall:
        inner = side[side[:, 0] < 8.0] * (1.0, -1.0, 1.0)
        points.append(inner[::2])
    rear, front, near, found = segment_carriage(np.vstack(points), InspectionConfig(), near=-1)
    assert found and near == -1
    assert rear == pytest.approx(0.0, abs=0.02)
    assert front == pytest.approx(8.0, abs=0.03)


def test_the_floors_edge_is_found_where_it_falls_on_a_bins_border() -> None:
    # The near side's face in 41 slices of 0.25 m, each seen from its lowest point up:
    # 21 slices over tyres flush with the side reach down to 0.50-0.54 m; of the other 20,
    # 14 end within 1 cm of the floor's edge, 1.28 m, 7 on each side of a bin's border,
    # and 6 up to 12 cm higher.
    lows = np.r_[[0.50] * 17, [0.52] * 3, 0.54, np.linspace(1.272, 1.279, 7),
                 np.linspace(1.281, 1.288, 7), [1.30] * 3, 1.32, 1.38, 1.40]
    plane = np.vstack([np.column_stack([np.full(30, 0.25 * k + 0.1), np.zeros(30),
                                        np.linspace(low, 2.5, 30)])
                       for k, low in enumerate(np.random.default_rng(10).permutation(lows))])
    assert floor_edge(plane) == pytest.approx(1.28, abs=0.01)


def test_a_car_has_no_carriage_to_measure() -> None:
    # A 4.5 m car's surface, 1.45 m tall: nothing stands in the side band.
    rng = np.random.default_rng(0)
    car = rng.uniform((-2.25, -0.9, 0.2), (2.25, 0.9, 1.45), (20_000, 3))
    with pytest.raises(InspectionError, match='a car'):
        inspect_carriage(car)


def test_config_values_out_of_range_name_the_field() -> None:
    with pytest.raises(ConfigError, match=r'InspectionConfig\.icp_threshold_share'):
        InspectionConfig(icp_threshold_share=0.0)
    with pytest.raises(ConfigError, match=r'InspectionConfig\.side_band_m'):
        InspectionConfig(side_band_m=(2.0, 1.0))
    with pytest.raises(ConfigError, match=r'InspectionConfig\.open_inside_m2'):
        InspectionConfig(open_inside_m2=0.0)
    with pytest.raises(ConfigError, match=r'InspectionConfig\.review_motion_m'):
        InspectionConfig(review_motion_m=-1.0)
    with pytest.raises(ConfigError, match=r'InspectionConfig\.tie_bar_max_alignment'):
        InspectionConfig(tie_bar_max_alignment=1.0)


def test_a_point_at_the_pass_time_is_interpolated_between_frame_poses() -> None:
    # A vehicle driving along +x at 5 m/s, turned 90 deg: frames at 0 and 1 s.
    stamps = np.array([0, 1_000_000_000])
    poses = [np.linalg.inv(yaw_pose(np.pi / 2, (x, 2.0, 0.0))) for x in (0.0, 5.0)]
    point = point_at_pass_time([1.0, 0.0, 3.0], frame_stamps_ns=stamps, frame_poses=poses,
                               pass_time_ns=400_000_000)
    assert np.allclose(point, [2.0, 3.0, 3.0])
    later = point_at_pass_time([1.0, 0.0, 3.0], frame_stamps_ns=stamps, frame_poses=poses,
                               pass_time_ns=2_000_000_000)
    assert np.allclose(later, [10.0, 3.0, 3.0])


def test_poses_that_do_not_match_the_stamps_raise() -> None:
    with pytest.raises(InspectionError, match='poses'):
        point_at_pass_time([0.0, 0.0, 0.0], frame_stamps_ns=[0, 1], frame_poses=[np.eye(4)],
                           pass_time_ns=0)


def test_a_carriage_picture_is_written(tmp_path: Path) -> None:
    done = inspected('open_with_tie_bars')
    out = plot_carriage(done.model.points, measured('open_with_tie_bars'),
                        tmp_path / 'carriage.png', title='paper_2')
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    # In the carriage frame the rear edge is x = 0 and the walls stand at +-width/2.
    local = carriage_frame_points(done.model.points, measured('open_with_tie_bars'))
    assert abs(np.percentile(local[:, 0], 0.5)) < 0.1


def test_a_carriage_without_a_width_or_a_floor_is_drawn_all_the_same(tmp_path: Path) -> None:
    # The node draws every carriage it publishes, unmeasured dimensions (NaN) included.
    unseen = replace(measured('open_with_tie_bars'), width_m=math.nan, floor_height_m=math.nan)
    alarm = OversizeAlarm('length_m', 'china_gb1589_2016', 14.0, 13.75, 0.05)
    title = carriage_title(3, [alarm])
    assert title == ('track 3: OVERSIZE length 14.00 m > 13.75 m (china_gb1589_2016, '
                     'margin 0.05 m)')
    out = plot_carriage(inspected('open_with_tie_bars').model.points, unseen,
                        tmp_path / 'unseen.png', title=title)
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert carriage_title(3, []) == 'track 3: within every limit checked'
