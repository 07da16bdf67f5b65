"""The tracking node keeps non-vehicles out of the vehicle stream: a cyclist riding beside a
passing car is tracked, judged by the shipped object-type PointNet and left out (counted);
without the network both come out as observations."""

from __future__ import annotations

import os
import signal
from functools import partial
from pathlib import Path

import numpy as np
import pytest
import node_helpers
from node_helpers import spin_until

ROOT = Path(__file__).resolve().parents[2]
PARAMS = ROOT / 'config' / 'tracking.yaml'
FRAMES = 50

start_node = partial(node_helpers.start_node, 'lidar_fhwa.nodes.tracking', PARAMS)


def _objects_of_frames():  # noqa: ANN202 (rclpy msgs)
    """Per 10 Hz frame, the detections of a car (8 m/s along -x, 4 m beyond the sensor) and
    a cyclist (5 m/s along +x, 5 m on the near side), cut from simulated VLP-32C frames by
    their ground-truth labels as segmentation would cut them."""
    from lidar_fhwa_msgs.msg import DetectedObjectArray
    from std_msgs.msg import Header

    from lidar_fhwa.core.boxes import fit_box
    from lidar_fhwa.core.objects import Detection
    from lidar_fhwa.io import rclpy_message_types
    from lidar_fhwa.nodes.convert import detection_msg, stamp_msg
    from lidar_fhwa.sim.frames import simulate_frame
    from lidar_fhwa.sim.library import draw_vehicle
    from lidar_fhwa.sim.road_users import GROUND_CUT_M, cyclist_mesh
    from lidar_fhwa.sim.scene import BACKGROUND_LABEL, RoadScene, StaticObject
    from lidar_fhwa.sim.sensors import MountingPose, make_lidar
    from lidar_fhwa.sim.vehicles import Vehicle

    rng = np.random.default_rng(3)
    lidar, mount = make_lidar('VLP-32C'), MountingPose(height_m=2.2)
    T = mount.T_road_sensor()
    car = Vehicle.constant_speed(0, draw_vehicle('sedan', rng), lane_y_m=-4.0, x0_m=14.0,
                                 speed_mps=-8.0)
    bicycle = cyclist_mesh(rng)
    types = rclpy_message_types()
    frames = []
    for k in range(FRAMES):
        t = 0.1 * k
        cyclist = StaticObject('cyclist', bicycle.transformed(np.eye(3), (-6.0 + 5.0 * t,
                                                                          5.0, 0.0)), 0.5)
        stamp_ns = 1_700_000_000_000_000_000 + round(t * 1e9)
        sim = simulate_frame(lidar, mount, RoadScene([cyclist], [car]), sweep_index=k,
                             sweep_start_s=t, stamp_ns=stamp_ns, rng=rng, frame_id='road')
        objects = []
        for label in (0, BACKGROUND_LABEL):
            points = sim.frame.points[sim.label == label].copy()
            xyz = np.stack([points['x'], points['y'], points['z']], axis=1) @ T[:3, :3].T
            xyz += T[:3, 3]
            points['x'], points['y'], points['z'] = xyz.T
            points = points[points['z'] > GROUND_CUT_M]
            if len(points) >= 20:
                detection = Detection(stamp_ns, fit_box(points), points)
                objects.append(detection_msg(detection, len(objects), 'road', types))
        frames.append(DetectedObjectArray(
            header=Header(stamp=stamp_msg(stamp_ns), frame_id='road'), objects=objects))
    return frames


@pytest.fixture(scope='module')
def frames():  # noqa: ANN201
    return _objects_of_frames()


def _run(ros, graph_env, frames, *params: str) -> tuple[list, list, str]:  # noqa: ANN001
    from diagnostic_msgs.msg import DiagnosticArray
    from lidar_fhwa_msgs.msg import DetectedObjectArray, VehicleObservation

    from lidar_fhwa.nodes.base import OBJECTS_QOS, OBJECTS_TOPIC, OBSERVATIONS_TOPIC, VEHICLE_QOS

    observations: list = []
    status: list = []
    ros.create_subscription(VehicleObservation, OBSERVATIONS_TOPIC, observations.append,
                            VEHICLE_QOS)
    ros.create_subscription(DiagnosticArray, '/diagnostics', lambda msg: status.extend(
        s for s in msg.status if s.name == 'lidar_fhwa/tracking'), 10)
    pub = ros.create_publisher(DetectedObjectArray, OBJECTS_TOPIC, OBJECTS_QOS)
    node = start_node(graph_env, 'status_period_s:=0.2', 'roi_x_m:=[-15.0, 15.0]', *params)
    try:
        assert spin_until(ros, lambda: pub.get_subscription_count() > 0, 60), 'never matched'
        for msg in frames:
            pub.publish(msg)
            spin_until(ros, lambda: False, 0.02)
        spin_until(ros, lambda: any(
            {v.key: v.value for v in s.values}.get('frames') == str(FRAMES) for s in status), 30)
        spin_until(ros, lambda: False, 1.0)  # the last observations in flight
    finally:
        os.killpg(node.pid, signal.SIGINT)
        out, _ = node.communicate(timeout=30)
    last = {v.key: v.value for v in status[-1].values} if status else {}
    return observations, [last], out


def test_a_cyclist_beside_a_car_is_left_out_of_the_vehicle_stream(ros, graph_env,
                                                                  frames) -> None:
    observations, (diag,), out = _run(ros, graph_env, frames)
    assert [round(o.velocity.x) for o in observations] == [-8], out
    assert diag.get('non_vehicles_cyclist') == '1', (diag, out)
    assert 'a cyclist, not a vehicle' in out


def test_without_the_network_the_cyclist_is_a_vehicle(ros, graph_env, frames) -> None:
    observations, (diag,), out = _run(ros, graph_env, frames, 'object_type_model:=""')
    assert sorted(round(o.velocity.x) for o in observations) == [-8, 5], out
    assert not any(k.startswith('non_vehicles') for k in diag)
    # Every frame's box goes out, the points of at most 30 (tracking.yaml's cloud_frames).
    (car,) = (o for o in observations if o.velocity.x < 0)
    with_points = [d for d in car.detections if d.cloud.width * d.cloud.height > 0]
    assert len(car.detections) > 30 and len(with_points) == 30, len(car.detections)
    assert len(car.centres) == len(car.detections)


def test_a_negative_cloud_frames_stops_the_node_clearly(graph_env) -> None:
    node_helpers.assert_stops_with(start_node(graph_env, 'cloud_frames:=-1'),
                                   'cloud_frames must be 0 (every frame) or more, got -1')


def test_a_broken_model_file_stops_the_node_clearly(graph_env, tmp_path: Path) -> None:
    bad = tmp_path / 'object_type.safetensors'
    bad.write_bytes(b'not a model')
    node_helpers.assert_stops_with(start_node(graph_env, f'object_type_model:={bad}'),
                                   'cannot read the object-type model')
