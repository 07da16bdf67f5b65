"""Observations to passes and models to messages and back, without a graph."""

from __future__ import annotations

import array
import math

import numpy as np
import pytest
from simulated_observation import simulated, simulated_observation

from lidar_fhwa.core.profile import LowerProfile
from lidar_fhwa.core.reconstruction import ReconstructionConfig, VehicleModel, reconstruct, yaw_pose
from lidar_fhwa.io import PointCloudError, rclpy_message_types
from lidar_fhwa.nodes.convert import (
    MessageError,
    model_cloud_msg,
    model_msg,
    model_of,
    stamp_ns_of,
    vehicle_pass_of,
)

PASS_NS = 1_780_000_000_500_000_000


@pytest.fixture(scope='module')
def sedan():
    return simulated(2)


def hand_built_model(frames: int = 4, points: int = 500) -> VehicleModel:
    """A box of points seen in ``frames`` frames 0.1 s apart, the vehicle moving 2 m a frame
    along road x at 5 m road y: T_vehicle_road undoes that."""
    rng = np.random.default_rng(3)
    stamps = PASS_NS + (np.arange(frames, dtype=np.int64) - 1) * 100_000_000
    poses = np.stack([yaw_pose(0.01 * k, [-2.0 * k, -5.0, 0.0]) for k in range(frames)])
    return VehicleModel(
        track_id=42, points=rng.uniform([-3, -1, 0], [3, 1, 2.5], (points, 3)),
        point_frames=rng.integers(0, frames, points).astype(np.int32),
        frame_stamps_ns=stamps, frame_poses=poses, frames_dropped=2,
        edge_fitness=np.linspace(0.8, 0.9, frames - 1), edge_rmse=np.full(frames - 1, 0.02),
        length_m=6.0, width_m=2.0, height_m=2.5, velocity_mps=(20.0, 0.1),
        pass_time_ns=PASS_NS, direction=1, lateral_offset_m=5.0)


def test_an_observation_comes_back_as_the_pass_it_was_made_from(sedan) -> None:
    msg = simulated_observation(sedan, track_id=9)
    vehicle_pass = vehicle_pass_of(msg)
    assert vehicle_pass.track_id == 9
    assert [f.stamp_ns for f in vehicle_pass.frames] == [f.stamp_ns for f in sedan.frames]
    for got, sent in zip(vehicle_pass.frames, sedan.frames, strict=True):
        assert got.frame_id == 'road'
        for name in ('x', 'y', 'z', 'intensity', 'ring', 'time'):
            np.testing.assert_array_equal(got.points[name], sent.points[name])
    truth = sedan.truth
    assert vehicle_pass.direction == truth.direction
    assert vehicle_pass.velocity_mps == pytest.approx((truth.direction * truth.speed_mps, 0.0))
    assert vehicle_pass.lateral_offset_m == pytest.approx(truth.lateral_m, abs=1e-5)
    assert vehicle_pass.pass_time_ns == stamp_ns_of(msg.pass_time)
    # The tracker's box centre at each detection: how the vehicle moved, frame by frame.
    assert vehicle_pass.centres_m.shape == (len(sedan.frames), 2)
    np.testing.assert_allclose(vehicle_pass.centres_m[:, 1], truth.lateral_m, atol=1e-6)
    steps = np.diff(vehicle_pass.centres_m[:, 0])
    assert np.all(steps * truth.direction > 0)


def test_an_observation_with_the_points_of_the_registered_frames_only_builds_the_same_model(
        sedan) -> None:
    # Tracking's cloud_frames at the reconstruction's max_frames: the frames left empty are
    # those it would not have registered, and its motion still comes from every centre.
    config = ReconstructionConfig(max_frames=8)
    whole = reconstruct(vehicle_pass_of(simulated_observation(sedan)), config)
    thinned_msg = simulated_observation(sedan, cloud_frames=8)
    thinned = reconstruct(vehicle_pass_of(thinned_msg), config)
    assert sum(d.cloud.width > 0 for d in thinned_msg.detections) == 8
    assert np.array_equal(thinned.frame_stamps_ns, whole.frame_stamps_ns)
    assert np.array_equal(thinned.points, whole.points)
    assert thinned.frames_dropped == whole.frames_dropped == len(thinned_msg.detections) - 8


@pytest.mark.parametrize(('change', 'message'), [
    (lambda m: setattr(m, 'detections', []), 'has no detection'),
    (lambda m: setattr(m, 'direction', 0), 'has direction 0'),
    (lambda m: setattr(m.velocity, 'x', math.nan), 'has velocity'),
    (lambda m: setattr(m, 'detections', m.detections[::-1]),
     'has detections out of order: 1 at 3500000000 ns after 0 at 3600000000 ns'),
    (lambda m: setattr(m, 'centres', m.centres[:-1]), 'has 36 centres for 37 detections'),
    (lambda m: setattr(m.centres[2], 'x', math.inf), 'has 37 centres for 37 detections, or a'),
])
def test_a_malformed_observation_is_refused_naming_its_fault(sedan, change, message) -> None:
    msg = simulated_observation(sedan, track_id=5)
    change(msg)
    with pytest.raises(MessageError, match=f'track 5 {message}'):
        vehicle_pass_of(msg)


def test_an_observation_with_a_truncated_cloud_is_a_point_cloud_error(sedan) -> None:
    msg = simulated_observation(sedan)
    cloud = msg.detections[3].cloud
    cloud.data = array.array('B', bytes(cloud.data)[:100])
    with pytest.raises(PointCloudError, match='data holds 100 bytes'):
        vehicle_pass_of(msg)


def test_a_model_survives_its_message() -> None:
    model = hand_built_model()
    msg = model_msg(model, 'vehicle', rclpy_message_types(), profile=None)
    assert msg.header.frame_id == msg.cloud.header.frame_id == 'vehicle'
    assert stamp_ns_of(msg.header.stamp) == stamp_ns_of(msg.pass_time) == PASS_NS
    assert [f.name for f in msg.cloud.fields] == ['x', 'y', 'z', 'frame']
    assert (msg.frames_used, msg.frames_dropped) == (4, 2)
    assert msg.fitness == pytest.approx(0.85) and msg.rmse == pytest.approx(0.02)
    assert list(msg.lower_profile) == [] and msg.lower_profile_step == 0.0
    back = model_of(msg)
    np.testing.assert_allclose(back.points, model.points, atol=1e-6)
    np.testing.assert_array_equal(back.point_frames, model.point_frames)
    np.testing.assert_array_equal(back.frame_stamps_ns, model.frame_stamps_ns)
    np.testing.assert_allclose(back.frame_poses, model.frame_poses, atol=1e-12)
    np.testing.assert_allclose(back.edge_fitness, model.edge_fitness, atol=1e-6)
    np.testing.assert_allclose(back.edge_rmse, model.edge_rmse, atol=1e-6)
    for name in ('track_id', 'frames_dropped', 'pass_time_ns', 'direction'):
        assert getattr(back, name) == getattr(model, name), name
    for name in ('length_m', 'width_m', 'height_m', 'lateral_offset_m'):
        assert getattr(back, name) == pytest.approx(getattr(model, name)), name
    assert back.velocity_mps == pytest.approx(model.velocity_mps)


def test_a_models_lower_profile_goes_out_front_to_rear_with_its_step() -> None:
    x_m = np.linspace(3.0, -3.0, 200)
    values = np.cos(x_m * 2)  # any shape: the message carries it as it is
    profile = LowerProfile(values=values, height_m=values + 1, x_m=x_m, step_m=6.0 / 199,
                           side_yaw_rad=0.0)
    msg = model_msg(hand_built_model(), 'vehicle', rclpy_message_types(), profile=profile)
    np.testing.assert_allclose(msg.lower_profile, values, atol=1e-6)
    assert msg.lower_profile_step == pytest.approx(6.0 / 199)


def test_a_model_of_no_frame_field_cannot_come_back() -> None:
    msg = model_msg(hand_built_model(), 'vehicle', rclpy_message_types(), profile=None)
    msg.cloud.fields = msg.cloud.fields[:3]
    with pytest.raises(PointCloudError, match=r"lack field\(s\) \['frame'\]"):
        model_of(msg)


def test_the_road_cloud_lies_where_the_vehicle_was_in_the_frame_nearest_its_pass() -> None:
    from lidar_fhwa.io import pointcloud2_to_array

    model = hand_built_model()  # frame 1 is stamped at the pass time
    msg = model_cloud_msg(model, 'road', rclpy_message_types())
    assert msg.header.frame_id == 'road'
    assert stamp_ns_of(msg.header.stamp) == PASS_NS
    cloud = pointcloud2_to_array(msg)
    road = np.stack([cloud['x'], cloud['y'], cloud['z']], axis=1)
    # T_vehicle_road of frame 1 turns by 0.01 rad, then moves by (-2, -5, 0): undone.
    undo_turn = yaw_pose(-0.01, [0.0, 0.0, 0.0])[:3, :3]
    expected = (model.points + [2.0, 5.0, 0.0]) @ undo_turn.T
    np.testing.assert_allclose(road, expected, atol=1e-5)
    np.testing.assert_array_equal(cloud['frame'], model.point_frames)
