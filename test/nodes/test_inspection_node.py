"""The inspection node over DDS: a 2.7 m wide open carriage reconstructed from a simulated
station pass comes out measured, with its tie bars, its rear corner in the station frame, a
width alarm against the US federal limit and its picture; a car has no carriage (counted),
a malformed model is a counted drop, a picture that cannot be written is counted and said,
and bad settings stop the node clearly."""

from __future__ import annotations

import array
import os
import signal
from functools import partial
from pathlib import Path

import numpy as np
import pytest
import node_helpers
from node_helpers import assert_stops_with, spin_until

ROOT = Path(__file__).resolve().parents[2]
PARAMS = ROOT / 'config' / 'inspection.yaml'
BARS = (2.0, 4.5, 7.0)

start_node = partial(node_helpers.start_node, 'lidar_fhwa.nodes.inspection', PARAMS)


def _model_msg(model, track_id: int):  # noqa: ANN001, ANN202 (core model, rclpy msg)
    from lidar_fhwa.core.profile import lower_profile
    from lidar_fhwa.io import rclpy_message_types
    from lidar_fhwa.nodes.convert import model_msg

    msg = model_msg(model, 'vehicle', rclpy_message_types(), profile=lower_profile(model.points))
    msg.track_id = track_id
    return msg


@pytest.fixture(scope='module')
def wide_truck():  # noqa: ANN201
    """A 9 m open carriage 2.7 m wide with three tie bars, through the station at 4 m/s."""
    from lidar_fhwa.sim.inspection_passes import (
        CarriageSpec,
        PassOptions,
        carriage_truck,
        reconstruct_inspection_pass,
        simulate_inspection_pass,
    )

    spec = CarriageSpec(9.0, width_m=2.7, tie_bars_x_m=BARS)
    inspection = simulate_inspection_pass(carriage_truck(spec), PassOptions(speed_mps=4.0),
                                          seed=2)
    return _model_msg(reconstruct_inspection_pass(inspection), 4), inspection


def test_a_wide_carriage_is_measured_and_raises_a_width_alarm(ros, graph_env, wide_truck,
                                                              tmp_path: Path) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from lidar_fhwa_msgs.msg import CarriageInspection, VehicleModel
    from visualization_msgs.msg import MarkerArray

    from lidar_fhwa.core.reconstruction import reconstruct
    from lidar_fhwa.nodes.base import CARRIAGE_TOPIC, MARKERS_TOPIC, MODELS_TOPIC, VEHICLE_QOS
    from lidar_fhwa.sim.dataset import DatasetConfig, simulate_pass

    good, inspection = wide_truck
    sim = simulate_pass(DatasetConfig(), 0, 9003, 2)
    car = _model_msg(reconstruct(_vehicle_pass(sim)), 5)
    broken = _model_msg(reconstruct(_vehicle_pass(sim)), 6)
    broken.cloud.data = array.array('B', bytes(broken.cloud.data)[:64])
    carriages: list = []
    markers: list = []
    status: list = []
    ros.create_subscription(CarriageInspection, CARRIAGE_TOPIC, carriages.append, VEHICLE_QOS)
    ros.create_subscription(MarkerArray, MARKERS_TOPIC, lambda msg: markers.extend(
        m for m in msg.markers if m.ns == 'carriage'), 10)
    ros.create_subscription(DiagnosticArray, '/diagnostics', lambda msg: status.extend(
        s for s in msg.status if s.name == 'lidar_fhwa/inspection'), 10)
    pub = ros.create_publisher(VehicleModel, MODELS_TOPIC, VEHICLE_QOS)
    pictures = tmp_path / 'carriages'
    node = start_node(graph_env, 'status_period_s:=0.2', 'frame_id:=station',
                      'sensor_y_m:=-3.5', f'pictures_dir:={pictures}')
    try:
        assert spin_until(ros, lambda: pub.get_subscription_count() > 0, 30), 'no subscriber'
        for msg in (broken, car, good):
            pub.publish(msg)
        spin_until(ros, lambda: carriages and markers and status and any(
            v.key == 'pictures' and v.value == '1' for v in status[-1].values), 60)
        assert node.poll() is None, 'inspection died'
    finally:
        os.killpg(node.pid, signal.SIGINT)
        out, _ = node.communicate(timeout=30)
    assert [c.track_id for c in carriages] == [4], out
    result = carriages[0]
    truth = inspection.carriage
    assert result.length == pytest.approx(truth.length_m, abs=0.1), out
    assert result.width == pytest.approx(truth.width_m, abs=0.1), out
    assert list(result.tie_bars_x) == pytest.approx(sorted(truth.tie_bars_x_m), abs=0.1), out
    corner = np.array([result.rear_corner.x, result.rear_corner.y, result.rear_corner.z])
    assert np.linalg.norm(corner - inspection.true_rear_corner()) < 0.15, out
    assert result.header.frame_id == 'station' and result.header.stamp == good.pass_time
    assert list(result.oversize) == ['width']
    (alarm,) = [a for a in result.alarms if a.profile == 'us_federal']
    assert (alarm.dimension, alarm.limit) == ('width', pytest.approx(2.59))
    assert alarm.measured == pytest.approx(result.width) and alarm.margin == pytest.approx(0.05)
    assert 'OVERSIZE width' in markers[0].text and markers[0].color.r == 1.0
    values = {v.key: v.value for v in status[-1].values}
    assert (values['inspected'], values['no_carriage'], values['models_dropped']) == (
        '1', '1', '1'), values
    assert values['oversize_width'] == '1'  # over two profiles' limits: one vehicle
    # The picture of the one carriage, with its alarm written on it.
    assert [p.name for p in pictures.iterdir()] == ['track_4.png']
    assert (pictures / 'track_4.png').read_bytes()[:4] == b'\x89PNG'
    assert values['pictures_failed'] == '0' and values['models'] == '3', values
    assert 'track 5: no carriage measured' in out and 'track 6: malformed model' in out
    assert node.returncode == 0, out


def test_a_roadside_model_gives_what_one_side_shows(ros, graph_env, tmp_path: Path) -> None:
    """A tractor and 53 ft van past a roadside VLP-32C: the length of its van, its width
    from the rear face (the far side is never seen), the carriage flagged for review, and no
    length alarm (53 ft is legal). Its picture cannot be written (the folder would lie
    inside a file): said, and the carriage published all the same."""
    from lidar_fhwa_msgs.msg import CarriageInspection, VehicleModel

    from lidar_fhwa.core.reconstruction import reconstruct
    from lidar_fhwa.nodes.base import CARRIAGE_TOPIC, MODELS_TOPIC, VEHICLE_QOS
    from lidar_fhwa.sim.dataset import DatasetConfig, simulate_pass
    from lidar_fhwa.sim.library import draw_class

    sim = simulate_pass(DatasetConfig(), 0, 9002, 9)
    truth = draw_class(9, np.random.default_rng([0, 9002])).carriage  # the pass's own draw
    carriages: list = []
    ros.create_subscription(CarriageInspection, CARRIAGE_TOPIC, carriages.append, VEHICLE_QOS)
    pub = ros.create_publisher(VehicleModel, MODELS_TOPIC, VEHICLE_QOS)
    blocker = tmp_path / 'a_file'
    blocker.write_text('')
    node = start_node(graph_env, f'pictures_dir:={blocker / "carriages"}')
    try:
        assert spin_until(ros, lambda: pub.get_subscription_count() > 0, 30), 'no subscriber'
        pub.publish(_model_msg(reconstruct(_vehicle_pass(sim)), 8))
        spin_until(ros, lambda: bool(carriages), 60)
    finally:
        os.killpg(node.pid, signal.SIGINT)
        out, _ = node.communicate(timeout=30)
    (result,) = carriages
    assert result.length == pytest.approx(truth.length_m, abs=0.3), out
    assert result.width == pytest.approx(truth.width_m, abs=0.05), out
    assert result.needs_review, out
    assert list(result.oversize) == [], out
    assert 'track 8: picture not written' in out and '0 pictures in' in out, out
    assert node.returncode == 0, out


def _vehicle_pass(sim):  # noqa: ANN001, ANN202
    from lidar_fhwa.core.reconstruction import VehiclePass

    truth = sim.truth
    return VehiclePass(0, tuple(sim.frames), (truth.direction * truth.speed_mps, 0.0), 0,
                       truth.direction, truth.lateral_m)


@pytest.mark.parametrize(('params', 'message'), [
    (['limit_profiles:=["mars"]'], "unknown limit profile(s) ['mars']"),
    (['alarm_margin_m:=-0.1'], 'alarm_margin_m must be within 0..1 m'),
    (['size_limits_file:=/nope.yaml'], 'cannot read limit profiles'),
])
def test_bad_settings_stop_the_node_clearly(graph_env, params: list[str], message: str) -> None:
    assert_stops_with(start_node(graph_env, *params), message)
