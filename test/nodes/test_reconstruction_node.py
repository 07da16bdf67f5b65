"""The reconstruction node over DDS: a simulated vehicle comes out as a model of its size, bad
observations are counted drops, and a vehicle in hand at the stop is still built."""

from __future__ import annotations

import array
import os
import signal
from functools import partial
from pathlib import Path

import numpy as np
import pytest
import yaml
import node_helpers
from node_helpers import assert_stops_with, flat_keys, spin_until
from simulated_observation import simulated, simulated_observation

ROOT = Path(__file__).resolve().parents[2]
PARAMS = ROOT / 'config' / 'reconstruction.yaml'

start_node = partial(node_helpers.start_node, 'lidar_fhwa.nodes.reconstruction', PARAMS)


def test_a_vehicle_becomes_a_model_and_bad_observations_are_counted_drops(
        ros, graph_env) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from lidar_fhwa_msgs.msg import VehicleModel, VehicleObservation
    from sensor_msgs.msg import PointCloud2

    from lidar_fhwa.nodes.base import (
        MODEL_CLOUD_TOPIC,
        MODELS_TOPIC,
        OBSERVATIONS_TOPIC,
        POINTS_QOS,
        VEHICLE_QOS,
    )

    sedan = simulated(2)
    truncated = simulated_observation(sedan, track_id=7)
    cloud = truncated.detections[5].cloud
    cloud.data = array.array('B', bytes(cloud.data)[:100])
    empty = simulated_observation(sedan, track_id=8)
    empty.detections = []
    models: list = []
    clouds: list = []
    status: list = []

    def on_diagnostics(msg) -> None:
        status.extend(s for s in msg.status if s.name == 'lidar_fhwa/reconstruction')

    ros.create_subscription(VehicleModel, MODELS_TOPIC, models.append, VEHICLE_QOS)
    ros.create_subscription(PointCloud2, MODEL_CLOUD_TOPIC, clouds.append, POINTS_QOS)
    ros.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
    pub = ros.create_publisher(VehicleObservation, OBSERVATIONS_TOPIC, VEHICLE_QOS)
    node = start_node(graph_env, 'status_period_s:=0.2')
    try:
        assert spin_until(ros, lambda: pub.get_subscription_count() > 0, 30), 'no subscriber'
        for msg in (truncated, empty, simulated_observation(sedan, track_id=1)):
            pub.publish(msg)

        def values() -> dict[str, str]:
            return {v.key: v.value for v in status[-1].values} if status else {}

        built = spin_until(ros, lambda: models and clouds and values().get('models') == '1'
                           and values().get('observations_dropped') == '2', 60)
        assert node.poll() is None, 'reconstruction died'
        # Still serving after the drops and the build: the next vehicle is built too, from
        # the 8 frames whose points tracking handed on (its cloud_frames).
        thinned = simulated_observation(sedan, track_id=2, cloud_frames=8)
        pub.publish(thinned)
        assert spin_until(ros, lambda: len(models) == 2, 60)
    finally:
        os.killpg(node.pid, signal.SIGINT)
        out, _ = node.communicate(timeout=30)
    assert built, (values(), out)
    assert [m.track_id for m in models] == [1, 2], out
    model = models[0]
    assert abs(model.length - sedan.truth.length_m) < 0.3, model.length
    assert abs(model.height - sedan.truth.height_m) < 0.2, model.height
    assert model.frames_used >= 10 and 0.5 < model.fitness <= 1.0
    assert model.header.frame_id == 'vehicle' and model.cloud.width > 1000
    assert [f.name for f in model.cloud.fields] == ['x', 'y', 'z', 'frame']
    profile = np.array(model.lower_profile)
    assert profile.shape == (200,) and profile.min() == -1.0 and profile.max() == 1.0, profile
    assert 199 * model.lower_profile_step == pytest.approx(model.length, abs=0.1)
    assert clouds[0].header.frame_id == 'road'
    from_eight = models[1]
    assert len(thinned.detections) > 20
    assert from_eight.frames_used == 8, from_eight.frames_used
    assert from_eight.frames_dropped == len(thinned.detections) - 8
    assert abs(from_eight.length - sedan.truth.length_m) < 0.3, from_eight.length
    assert status[-1].message == '2 x malformed observation', status[-1]
    assert 'track 7: malformed observation: PointCloud2 data holds 100 bytes' in out
    assert 'track 8: malformed observation: observation of track 8 has no detection' in out
    assert node.returncode == 0, out


def test_a_vehicle_arriving_as_the_node_stops_is_still_built(ros, graph_env) -> None:
    from lidar_fhwa_msgs.msg import VehicleModel, VehicleObservation

    from lidar_fhwa.nodes.base import MODELS_TOPIC, OBSERVATIONS_TOPIC, VEHICLE_QOS

    models: list = []
    ros.create_subscription(VehicleModel, MODELS_TOPIC, models.append, VEHICLE_QOS)
    pub = ros.create_publisher(VehicleObservation, OBSERVATIONS_TOPIC, VEHICLE_QOS)
    node = start_node(graph_env)
    try:
        assert spin_until(ros, lambda: pub.get_subscription_count() > 0, 30), 'no subscriber'
        pub.publish(simulated_observation(simulated(2), track_id=4))
    finally:
        os.killpg(node.pid, signal.SIGINT)  # as the supervisor stops it, upstream done
    spin_until(ros, lambda: bool(models), 60)
    out, _ = node.communicate(timeout=30)
    assert [m.track_id for m in models] == [4], out
    assert '1 models of 1 observations (0 dropped)' in out
    assert node.returncode == 0, out


def test_a_model_too_sparse_for_its_lower_profile_still_goes_out(ros, graph_env) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from lidar_fhwa_msgs.msg import VehicleModel, VehicleObservation

    from lidar_fhwa.nodes.base import MODELS_TOPIC, OBSERVATIONS_TOPIC, VEHICLE_QOS

    models: list = []
    status: list = []
    ros.create_subscription(VehicleModel, MODELS_TOPIC, models.append, VEHICLE_QOS)
    ros.create_subscription(DiagnosticArray, '/diagnostics', lambda msg: status.extend(
        s for s in msg.status if s.name == 'lidar_fhwa/reconstruction'), 10)
    pub = ros.create_publisher(VehicleObservation, OBSERVATIONS_TOPIC, VEHICLE_QOS)
    # No model has ten million points: every profile fails.
    node = start_node(graph_env, 'status_period_s:=0.2', 'profile.min_points:=10000000')
    try:
        assert spin_until(ros, lambda: pub.get_subscription_count() > 0, 30), 'no subscriber'
        pub.publish(simulated_observation(simulated(2), track_id=3))
        spin_until(ros, lambda: models and status and status[-1].message
                   == '1 x model without lower profile', 60)
    finally:
        os.killpg(node.pid, signal.SIGINT)
        out, _ = node.communicate(timeout=30)
    assert [m.track_id for m in models] == [3], out
    assert list(models[0].lower_profile) == [] and models[0].length > 4, out
    assert status and status[-1].message == '1 x model without lower profile', out
    values = {v.key: v.value for v in status[-1].values}
    assert values['models_without_profile'] == '1' and values['observations_dropped'] == '0'
    assert 'track 3: no lower profile: lower_profile needs 10000000 finite points' in out
    assert node.returncode == 0, out


@pytest.mark.parametrize(('params', 'message'), [
    (['voxel_m:=5.0'], 'ReconstructionConfig.voxel_m is out of range: 5.0'),
    (['registration.fine.objective:=nope'], "FilterRegConfig.objective is out of range: 'nope'"),
    (['workers:=2', 'worker_index:=2'], 'worker_index must be within 0..workers-1, got 2'),
    (['drain_s:=-1.0'], 'drain_s must be within 0..10 s, got -1.0'),
    (['profile.window_m:=0.0'], 'ProfileConfig.window_m is out of range: 0.0'),
])
def test_bad_parameter_values_stop_the_node_with_a_clear_message(
        graph_env, params: list[str], message: str) -> None:
    assert_stops_with(start_node(graph_env, *params), message)



def test_every_setting_of_the_parameter_file_is_a_parameter_of_the_node(ros) -> None:
    from lidar_fhwa.core.reconstruction import ReconstructionConfig
    from lidar_fhwa.nodes.reconstruction import ReconstructionNode

    # A misspelt or retired setting would be ignored without a word.
    node = ReconstructionNode(cli_args=['--ros-args', '--params-file', str(PARAMS)])
    try:
        settings = flat_keys(yaml.safe_load(PARAMS.read_text())['/**']['ros__parameters'])
        assert [k for k in settings if not node.has_parameter(k)] == []
        assert node.has_parameter('registration.coarse.sigma_init_m')
        assert node._config == ReconstructionConfig()  # the file states the core's defaults
    finally:
        node.destroy_node()
