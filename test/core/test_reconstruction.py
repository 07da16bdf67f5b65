"""Reconstruction: one model per simulated pass, against the vehicle's true size and pose."""

from __future__ import annotations

import dataclasses
import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from lidar_fhwa.core.errors import ConfigError, ReconstructionError
from lidar_fhwa.core.reconstruction import (
    ReconstructionConfig,
    VehicleModel,
    VehiclePass,
    reconstruct,
)
from lidar_fhwa.core.inspection import inspect_carriage
from lidar_fhwa.io.frame import Frame
from lidar_fhwa.sim.dataset import DatasetConfig, SimulatedPass, simulate_pass
from lidar_fhwa.sim.frames import simulate_frame
from lidar_fhwa.sim.inspection_passes import (
    PAPER_VEHICLES,
    STATION_RECONSTRUCTION,
    PassOptions,
    carriage_truck,
    simulate_inspection_pass,
)
from lidar_fhwa.sim.inspection_passes import vehicle_pass as station_vehicle_pass
from lidar_fhwa.sim.library import draw_class
from lidar_fhwa.sim.scene import RoadScene
from lidar_fhwa.sim.sensors import MountingPose, make_lidar
from lidar_fhwa.sim.vehicles import Trajectory, Vehicle

FIXTURES = Path(__file__).resolve().parents[1] / 'fixtures'

SEED = 0


@cache
def simulated(fhwa_class: int, index: int) -> SimulatedPass:
    return simulate_pass(DatasetConfig(), SEED, index, fhwa_class)


def as_pass(frames: list[Frame] | tuple[Frame, ...], speed_mps: float, direction: int = 1,
            ) -> VehiclePass:
    return VehiclePass(7, tuple(frames), (direction * speed_mps, 0.0), 0, direction, 6.0)


def yaw_error_deg(model: VehicleModel, direction: int) -> float:
    true = 0.0 if direction > 0 else math.pi
    yaws = np.arctan2(model.frame_poses[:, 1, 0], model.frame_poses[:, 0, 0])
    return float(np.degrees(np.abs(np.angle(np.exp(1j * (yaws + true))))).max())


@cache
def box_truck_model() -> VehicleModel:
    sim = simulated(5, 1)
    # The tracker's speed 10 % off: the stress case of DESIGN.md.
    return reconstruct(as_pass(sim.frames, 1.1 * sim.truth.speed_mps, sim.truth.direction))


def test_a_box_truck_comes_out_its_true_size_from_a_velocity_ten_percent_off() -> None:
    truth = simulated(5, 1).truth
    model = box_truck_model()
    assert model.length_m == pytest.approx(truth.length_m, abs=0.15)
    assert model.height_m == pytest.approx(truth.height_m, abs=0.1)
    assert yaw_error_deg(model, truth.direction) < 0.5
    assert model.fitness > 0.9
    assert model.rmse_m < 0.1


def test_the_model_is_in_the_vehicle_frame_front_forward_on_the_ground() -> None:
    model = box_truck_model()
    x, z = model.points[:, 0], model.points[:, 2]
    assert x.min() == pytest.approx(-x.max(), abs=0.05)
    assert model.length_m == pytest.approx(np.ptp(x), abs=0.05)
    assert z.min() == pytest.approx(0.0, abs=0.1)
    # The box truck's cab is lower than its box: the front metre is the lower end.
    front, rear = z[x > x.max() - 1.0].max(), z[x < x.min() + 1.0].max()
    assert front < rear - 0.3


def test_each_frame_pose_maps_its_road_points_onto_the_model() -> None:
    sim, model = simulated(5, 1), box_truck_model()
    stamps = [f.stamp_ns for f in sim.frames]
    frame = sim.frames[stamps.index(int(model.frame_stamps_ns[5]))]
    road = np.stack([frame.points[a] for a in 'xyz'], axis=1).astype(np.float64)
    road[:, 0] -= frame.points['time'] * sim.truth.direction * sim.truth.speed_mps
    moved = road @ model.frame_poses[5, :3, :3].T + model.frame_poses[5, :3, 3]
    from scipy.spatial import cKDTree

    distance, _ = cKDTree(model.points).query(moved)
    assert np.median(distance) < 0.05


def test_a_registration_that_slid_shows_as_a_step_in_the_registered_motion() -> None:
    model = box_truck_model()
    # The truck drove at a constant speed, and its frames were registered so.
    assert model.motion_residual_m < 0.02
    poses = model.frame_poses.copy()
    # The last third of the frames 0.3 m further back along the truck, as when a flat side
    # left their registration free to slide.
    third = 2 * len(poses) // 3
    poses[third:] = np.array([[1.0, 0, 0, -0.3], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
                             ) @ poses[third:]
    assert dataclasses.replace(model, frame_poses=poses).motion_residual_m > 0.05


def test_a_tractor_trailer_keeps_its_length_its_wheel_bottoms_and_its_top() -> None:
    sim = simulated(9, 1)
    model = reconstruct(as_pass(sim.frames, 1.1 * sim.truth.speed_mps, sim.truth.direction))
    assert model.length_m == pytest.approx(sim.truth.length_m, abs=0.15)
    # The lower profile reads the axles off the wheels that reach the ground.
    assert model.points[:, 2].min() < 0.05
    assert model.height_m == pytest.approx(sim.truth.height_m, abs=0.1)


def test_a_tractor_and_trailer_articulating_on_a_curve_turn_with_it_and_keep_their_length(
        ) -> None:
    from lidar_fhwa.sim.articulated import articulated_pass

    def model(radius_m: float) -> VehicleModel:
        sim, kingpins = articulated_pass(0, 0, radius_m=radius_m)
        times = np.array([f.stamp_ns for f in sim.frames]) * 1e-9
        velocity = np.polyfit(times, kingpins, 1)[0]
        # The kingpin's track stands for the tracker's box centres.
        return reconstruct(VehiclePass(0, tuple(sim.frames),
                                       (1.01 * velocity[0], velocity[1]), 0, 1,
                                       sim.truth.lateral_m, centres_m=kingpins))

    # A 53 ft van on a 300 m curve at 10 m/s: 2 degrees between the units, the pass turning
    # 6.7 degrees over the frames used.
    curve, straight = model(300.0), model(1e9)
    yaws = np.degrees(np.arctan2(curve.frame_poses[:, 1, 0], curve.frame_poses[:, 0, 0]))
    used = curve.frame_stamps_ns * 1e-9
    reference = len(used) // 2
    # Each frame is turned back onto the model by the curve's turn since the reference
    # frame, within the 0.5 degrees (the yaw prior alone, about no turn: 2 degrees
    # off at the ends).
    turned = -np.degrees(10.0 * (used - used[reference]) / 300.0)
    assert np.abs(yaws - yaws[reference] - turned).max() < 0.5
    # The curve costs no length: as long as the same draw driven straight.
    assert curve.length_m == pytest.approx(straight.length_m, abs=0.05)


def test_a_vehicle_on_a_road_below_the_calibrated_plane_is_lifted_onto_its_wheels() -> None:
    from lidar_fhwa.core.axles import detect_axles, near_side

    sim = simulated(9, 0)
    truth = sim.truth

    def model(drop_m: float) -> VehicleModel:
        # The road there 0.2 m below the plane the sensor was calibrated on, as a far
        # carriageway beyond the crown lies.
        frames = []
        for frame in sim.frames:
            points = frame.points.copy()
            points['z'] -= drop_m
            frames.append(dataclasses.replace(frame, points=points))
        return reconstruct(VehiclePass(3, tuple(frames), (truth.direction * truth.speed_mps,
                                                          0.0), 0, truth.direction,
                                       truth.lateral_m))

    on_plane, below, above = model(0.0), model(0.2), model(-0.1)
    assert below.height_m == pytest.approx(on_plane.height_m, abs=0.03)
    # A road above the plane is not lowered onto: wheel bottoms a scan line missed look
    # the same.
    assert above.height_m == pytest.approx(on_plane.height_m + 0.1, abs=0.03)
    assert below.height_m == pytest.approx(truth.height_m, abs=0.1)
    wheels = below.points[below.points[:, 2] < 0.1]
    assert np.percentile(wheels[:, 2], 5) > -0.05
    near = near_side(below.lateral_offset_m, below.direction)
    assert detect_axles(below.points, near=near).count == len(truth.axle_positions_m)


def test_a_neighbours_points_in_two_frames_stay_out_of_the_model() -> None:
    # The tracker handed over two frames holding a car 6.6 m to the side as well (heavy
    # occlusion, seed 0: a box truck came out 6.75 m wide): here a copy of part of each of
    # those frames, moved 6.6 m across the road.
    sim = simulated(5, 1)
    truth = sim.truth
    frames = list(sim.frames)
    for k in (len(frames) // 2, len(frames) // 2 + 1):
        neighbour = frames[k].points[::3].copy()
        neighbour['y'] += 6.6
        frames[k] = dataclasses.replace(frames[k], points=np.concatenate([frames[k].points,
                                                                          neighbour]))
    model = reconstruct(as_pass(frames, truth.speed_mps, truth.direction))
    clean = reconstruct(as_pass(sim.frames, truth.speed_mps, truth.direction))
    assert model.width_m == pytest.approx(clean.width_m, abs=0.02)
    assert model.width_m == pytest.approx(truth.width_m, abs=0.15)
    assert np.ptp(model.points[:, 1]) < truth.width_m + 0.5
    assert model.length_m == pytest.approx(clean.length_m, abs=0.05)


def test_a_box_truck_whose_far_side_shows_only_in_sparse_end_faces_keeps_its_width() -> None:
    # The sample bag's far-lane box truck, partly hidden, came out 0.58 m wide: the strict
    # outline kept its near side alone. Here every point over 0.3 m beyond the near side
    # is thinned to one in three in each frame: 0.82 m wide before the fix.
    sim = simulated(5, 1)
    truth = sim.truth
    frames = []
    for frame in sim.frames:
        y = np.abs(frame.points['y'])
        beyond = y > y.min() + 0.3
        keep = ~beyond | (np.arange(len(y)) % 3 == 0)
        frames.append(dataclasses.replace(frame, points=frame.points[keep]))
    model = reconstruct(VehiclePass(7, tuple(frames), (truth.direction * truth.speed_mps, 0.0),
                                    0, truth.direction, truth.lateral_m))
    assert model.width_m == pytest.approx(truth.width_m, abs=0.2)
    assert model.length_m == pytest.approx(truth.length_m, abs=0.3)


def test_box_centres_that_stray_across_a_straight_track_turn_no_frame() -> None:
    from lidar_fhwa.sim.articulated import articulated_pass

    sim, kingpins = articulated_pass(0, 1, radius_m=1e9)
    times = np.array([f.stamp_ns for f in sim.frames]) * 1e-9
    velocity = np.polyfit(times, kingpins, 1)[0]
    # Centres a few centimetres off the track, and up to a metre off in the first five
    # frames the model may use (those with a fifth of the peak's points or more), as the
    # vehicle entered the view and its box grew from the front corner.
    strayed = kingpins + np.column_stack([np.zeros(len(kingpins)),
                                          np.random.default_rng(0).normal(0, 0.05,
                                                                          len(kingpins))])
    counts = np.array([len(f.points) for f in sim.frames])
    strayed[np.flatnonzero(counts >= 0.2 * counts.max())[:5], 1] += np.linspace(1.0, 0.2, 5)
    model = reconstruct(VehiclePass(1, tuple(sim.frames), (1.01 * velocity[0], velocity[1]),
                                    0, 1, sim.truth.lateral_m, centres_m=strayed))
    yaws = np.degrees(np.arctan2(model.frame_poses[:, 1, 0], model.frame_poses[:, 0, 0]))
    # The path's fit weighs those five down (weighed in full: 1.8 degrees).
    assert np.ptp(yaws) < 0.4
    assert model.length_m == pytest.approx(sim.truth.length_m, abs=0.25)


@pytest.mark.parametrize('third', [0, 1, 2])
def test_seven_missing_frames_in_any_third_leave_the_length(third: int) -> None:
    # The middle third is the hard one: beside the sensor the box truck shows only its flat
    # side, and the one registration across the gap is blind along it.
    sim = simulated(5, 1)
    full = box_truck_model()
    usable = [k for k, f in enumerate(sim.frames) if len(f) >= 0.2 * max(map(len, sim.frames))]
    start = usable[0] + third * len(usable) // 3 + 2
    frames = [f for k, f in enumerate(sim.frames) if not start <= k < start + 7]
    model = reconstruct(as_pass(frames, 1.1 * sim.truth.speed_mps, sim.truth.direction))
    assert model.length_m == pytest.approx(full.length_m, abs=0.1)


def stopping_car_frames(stop_frames: int) -> tuple[list[Frame], float, np.ndarray]:
    """A car at 6 m/s that brakes (3 m/s^2) to stand ``stop_frames`` sweeps beside the sensor,
    then pulls away (2 m/s^2); its frames, length, and its centre at each (as a tracker that
    follows it well reports them)."""
    rng = np.random.default_rng(3)
    shape = draw_class(2, rng)
    lidar, mount = make_lidar('VLP-32C'), MountingPose(height_m=2.2)
    period = lidar.frame_period_s
    braking, pulling = 6 / 3.0, 6 / 2.0
    approach = (20 - 6 * braking / 2) / 6
    phases = np.cumsum([0, approach, braking, stop_frames * period, pulling, 3.0])
    times = np.arange(0, phases[-1], 0.05)
    speed = np.interp(times, phases, [6, 6, 0, 0, 6, 6])
    xs = -20 + np.concatenate([[0], np.cumsum((speed[1:] + speed[:-1]) / 2 * 0.05)])
    vehicle = Vehicle(0, shape, 6.0, Trajectory(times, xs))
    scene, T = RoadScene([], [vehicle]), mount.T_road_sensor()
    frames, centres = [], []
    for sweep in range(int(times[-1] / period)):
        sim = simulate_frame(lidar, mount, scene, sweep_index=sweep, sweep_start_s=sweep * period,
                             stamp_ns=round(sweep * period * 1e9), rng=rng, frame_id='road')
        points = sim.frame.points[sim.label == 0].copy()
        if len(points) < 20:
            continue
        xyz = np.stack([points[a] for a in 'xyz'], axis=1).astype(np.float64)
        road = xyz @ T[:3, :3].T + T[:3, 3]
        points['x'], points['y'], points['z'] = road.T
        frames.append(Frame(sim.frame.stamp_ns, points, 'road'))
        centres.append((np.interp((sweep + 0.5) * period, times, xs), 6.0))
    return frames, shape.length_m, np.array(centres)


def test_a_car_that_stands_for_twenty_frames_keeps_its_length() -> None:
    frames, length, _ = stopping_car_frames(20)
    shown = (frames[-1].stamp_ns - frames[0].stamp_ns) * 1e-9
    mean_speed = 30 / shown  # what the tracker's mean over the pass says, roughly
    model = reconstruct(as_pass(frames, mean_speed), ReconstructionConfig(max_frames=80))
    # Measured +0.29 m: the braking and pulling away are where the smooth-motion prior and
    # the registrations disagree most.
    assert model.length_m == pytest.approx(length, abs=0.4)
    assert yaw_error_deg(model, 1) < 0.5


def test_a_vehicle_that_stops_is_laid_out_where_the_tracker_saw_it() -> None:
    # Thinned to 30 frames over the whole stop, the frames lie seconds apart, and the mean
    # speed puts the car metres from where it stood: the tracker's box centres do not.
    frames, length, centres = stopping_car_frames(40)
    shown = (frames[-1].stamp_ns - frames[0].stamp_ns) * 1e-9
    mean_speed = 30 / shown
    guessed = reconstruct(as_pass(frames, mean_speed))
    tracked = reconstruct(dataclasses.replace(as_pass(frames, mean_speed), centres_m=centres))
    assert abs(tracked.length_m - length) < 0.4
    assert abs(tracked.length_m - length) < abs(guessed.length_m - length)
    print(f'length error {tracked.length_m - length:+.2f} m with the centres, '
          f'{guessed.length_m - length:+.2f} m with the mean speed')
    with pytest.raises(ReconstructionError, match=r'centres_m must be \(\d+, 2\)'):
        reconstruct(dataclasses.replace(as_pass(frames, mean_speed), centres_m=centres[1:]))
    # A lost centre is a clear error, not a failed fit of the path's turn.
    lost = np.array(centres, np.float64)
    lost[len(lost) // 2] = np.nan
    with pytest.raises(ReconstructionError, match='finite x-y'):
        reconstruct(dataclasses.replace(as_pass(frames, mean_speed), centres_m=lost))


def test_a_model_too_sparse_for_an_envelope_is_not_lifted() -> None:
    import warnings

    from lidar_fhwa.core.reconstruction import _lift_onto_wheels

    # Three points, each alone in its bin along the vehicle: no envelope, no wheels.
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        assert _lift_onto_wheels(np.array([[0.0, 0.0, -0.3], [1.0, 0.0, -0.3],
                                           [2.0, 0.0, -0.3]])) == 0.0


def test_a_station_trucks_strays_of_its_tracker_centres_do_not_become_its_motion() -> None:
    # The graph's tracker placed a 17 m truck's box centre 0.2-0.6 m off along the lane where
    # an end entered or left the view, and 1-2 m sideways at the view's edges. Taken as
    # motion between frames (centre_sigma_m 0), the length came out 0.085 m short.
    table = np.loadtxt(FIXTURES / 'station_tracker_centres.csv', delimiter=',')
    inspection = simulate_inspection_pass(carriage_truck(PAPER_VEHICLES['paper_1']),
                                          PassOptions(speed_mps=4.95), seed=3)
    # The errors as they ran along the truck's pass through the view, not by the clock.
    along = table[:, 0] / np.abs(table[:, 0]).max()
    reach = inspection.options.view_half_length_m + inspection.shape.length_m / 2
    true_x = np.array([inspection.vehicle.position_at(f.stamp_ns * 1e-9)[0]
                       for f in inspection.frames])
    centres = np.column_stack([true_x + np.interp(true_x / reach, along, table[:, 1]),
                               np.interp(true_x / reach, along, table[:, 2])])
    vehicle_pass = dataclasses.replace(  # the tracker's velocity then: 1.4 % slow, 0.1 sideways
        station_vehicle_pass(inspection), velocity_mps=(4.88, 0.098), centres_m=centres)
    model = reconstruct(vehicle_pass, STATION_RECONSTRUCTION)
    carriage = inspect_carriage(model.points, near=inspection.near,
                                motion_residual_m=model.motion_residual_m)
    truth = inspection.carriage
    assert abs(carriage.length_m - truth.length_m) < 0.05
    assert len(carriage.tie_bars_x_m) == len(truth.tie_bars_x_m)
    np.testing.assert_allclose(carriage.tie_bars_x_m, truth.tie_bars_x_m, atol=0.05)


def test_a_two_frame_track_gives_a_model_with_one_edge() -> None:
    sim = simulated(2, 1)
    dense = sorted(range(len(sim.frames)), key=lambda k: -len(sim.frames[k]))[:1][0]
    model = reconstruct(as_pass(sim.frames[dense:dense + 2], sim.truth.speed_mps))
    assert model.frames_used == 2
    assert model.edge_fitness.shape == model.edge_rmse.shape == (1,)
    assert model.frame_poses.shape == (2, 4, 4)
    assert 2.0 < model.length_m < sim.truth.length_m + 0.3


def test_a_one_frame_track_is_that_frame() -> None:
    sim = simulated(2, 1)
    frame = max(sim.frames, key=len)
    model = reconstruct(as_pass([frame], sim.truth.speed_mps))
    assert model.frames_used == 1
    assert model.fitness == 1.0 and model.rmse_m == 0.0
    assert len(model.points) > 0.5 * len(frame)


def line_frame(stamp_ns: int, x0: float) -> Frame:
    """Points on one line along the road, like a pole's top seen edge-on or a rail."""
    rng = np.random.default_rng(stamp_ns)
    points = np.zeros(200, dtype=simulated(2, 1).frames[0].points.dtype)
    points['x'] = x0 + np.linspace(0, 4, 200)
    points['y'] = 6.0 + rng.normal(0, 1e-3, 200)
    points['z'] = 1.0 + rng.normal(0, 1e-3, 200)
    return Frame(stamp_ns, points, 'road')


def test_nearly_collinear_points_give_a_model_not_a_crash() -> None:
    frames = [line_frame(k * 100_000_000, 0.5 * k) for k in range(6)]
    model = reconstruct(as_pass(frames, 5.0))
    assert model.frames_used == 6
    assert np.isfinite(model.frame_poses).all()
    # Outlier removal trims a line's ends (their neighbours lie on one side only).
    assert model.length_m == pytest.approx(4.0, abs=0.5)


def test_nan_and_duplicate_points_change_nothing() -> None:
    sim = simulated(2, 1)
    clean = reconstruct(as_pass(sim.frames, sim.truth.speed_mps))
    dirty = []
    for frame in sim.frames:
        points = np.concatenate([frame.points, frame.points[::3]])
        points['x'][::17] = np.nan
        dirty.append(Frame(frame.stamp_ns, points, 'road'))
    model = reconstruct(as_pass(dirty, sim.truth.speed_mps))
    assert np.isfinite(model.points).all()
    assert model.length_m == pytest.approx(clean.length_m, abs=0.05)


def test_a_pass_without_enough_points_is_refused_by_name() -> None:
    sim = simulated(2, 1)
    sparse = [Frame(f.stamp_ns, f.points[:5], 'road') for f in sim.frames[:4]]
    with pytest.raises(ReconstructionError, match='Track 7: none of its 4 frames'):
        reconstruct(as_pass(sparse, 5.0))
    with pytest.raises(ReconstructionError, match='none of its 0 frames'):
        reconstruct(as_pass([], 5.0))


@pytest.mark.parametrize(('field', 'value'), [
    ('min_peak_share', 1.5), ('min_frame_points', 2), ('outlier_neighbours', 1),
    ('voxel_m', 0.0), ('skip_edges', (1,)), ('min_edge_fitness', 1.0), ('max_frames', 0),
    ('prior_speed_sigma_mps', 0.0), ('prior_accel_sigma_mps2', -1.0), ('robust_scale', 0.0),
    ('max_source_points', 5), ('reverse_check_m', -0.1), ('centre_sigma_m', -0.1),
    ('reskew_mps', -0.1),
])
def test_bad_settings_are_refused_by_name(field: str, value: object) -> None:
    with pytest.raises(ConfigError, match=f'ReconstructionConfig.{field}'):
        ReconstructionConfig(**{field: value})
