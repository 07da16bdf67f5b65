"""Live sensors on driver topics take their poses from /tf_static, over DDS, as tf2 would."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
STAMP_NS = 1_780_000_000_000_000_000


def transform(parent: str, child: str, xyz: tuple[float, float, float],
              quaternion_xyzw: tuple[float, float, float, float]):
    from geometry_msgs.msg import TransformStamped

    stamped = TransformStamped()
    stamped.header.frame_id, stamped.child_frame_id = parent, child
    t, q = stamped.transform.translation, stamped.transform.rotation
    t.x, t.y, t.z = xyz
    q.x, q.y, q.z, q.w = quaternion_xyzw
    return stamped


def cloud(frame_id: str, xyz: list[tuple[float, float, float]], stamp_ns: int):
    from lidar_fhwa.io import POINT_DTYPE, array_to_pointcloud2, rclpy_message_types

    points = np.zeros(len(xyz), dtype=POINT_DTYPE)
    points['x'], points['y'], points['z'] = np.array(xyz, np.float32).T
    return array_to_pointcloud2(points, stamp_ns=stamp_ns, frame_id=frame_id,
                                types=rclpy_message_types())


def test_two_live_sensors_wait_for_tf_static_then_merge_in_its_root_frame(
        ros, graph_env) -> None:
    import rclpy
    from lidar_fhwa_msgs.msg import StreamStatus
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import PointCloud2
    from tf2_msgs.msg import TFMessage

    from lidar_fhwa.io import pointcloud2_to_array
    from lidar_fhwa.nodes.base import STATUS_QOS, TF_STATIC_QOS

    node = subprocess.Popen(
        [sys.executable, '-m', 'lidar_fhwa.nodes.ingest', '--ros-args',
         '-p', 'sources:=["topic:/upper/points", "topic:/lower/points"]',
         '-p', 'status_period_s:=0.2'],
        cwd=ROOT, env=graph_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        start_new_session=True)
    statuses: list = []
    merged: list = []
    ros.create_subscription(StreamStatus, '/lidar_fhwa/ingest/status', statuses.append,
                            STATUS_QOS)
    ros.create_subscription(PointCloud2, '/lidar_fhwa/points', merged.append,
                            qos_profile_sensor_data)
    upper = ros.create_publisher(PointCloud2, '/upper/points', qos_profile_sensor_data)
    lower = ros.create_publisher(PointCloud2, '/lower/points', qos_profile_sensor_data)
    tf_static = ros.create_publisher(TFMessage, '/tf_static', TF_STATIC_QOS)
    # The upper sensor hangs from a mast 6 m up, turned 90 degrees about z; the lower one
    # stands 2 m along the lane, level.
    half = np.sqrt(0.5)
    tree = TFMessage(transforms=[
        transform('station', 'mast', (0.0, -3.0, 6.0), (0.0, 0.0, 0.0, 1.0)),
        transform('mast', 'hap_upper', (0.0, 0.0, 0.0), (0.0, 0.0, half, half)),
        transform('station', 'hap_lower', (2.0, -3.0, 0.5), (0.0, 0.0, 0.0, 1.0))])

    def send(stamp_ns: int) -> None:
        upper.publish(cloud('hap_upper', [(1.0, 0.0, 0.0)] * 5, stamp_ns))
        lower.publish(cloud('hap_lower', [(1.0, 0.0, 0.0)] * 3, stamp_ns))
        for _ in range(3):
            rclpy.spin_once(ros, timeout_sec=0.05)

    try:
        deadline = time.monotonic() + 20
        while (upper.get_subscription_count() == 0 or lower.get_subscription_count() == 0
               or tf_static.get_subscription_count() == 0) and time.monotonic() < deadline:
            rclpy.spin_once(ros, timeout_sec=0.1)
        # No transforms yet: each sensor's frame is a counted drop, nothing goes out.
        stamp = STAMP_NS
        while time.monotonic() < deadline and not (
                statuses and statuses[-1].frames_dropped >= 4):
            send(stamp)
            stamp += 100_000_000
            rclpy.spin_once(ros, timeout_sec=0.1)
        waiting = statuses[-1]
        assert waiting.frames_dropped >= 4 and not merged, node.poll()
        assert any('waiting for /tf_static: nothing received' in e for e in waiting.errors), (
            waiting.errors)
        assert not waiting.sensor_poses
        tf_static.publish(tree)
        while time.monotonic() < deadline and not merged:
            send(stamp)
            stamp += 100_000_000
        assert node.poll() is None, 'ingest died'
        while time.monotonic() < deadline and not (statuses and statuses[-1].sensor_poses):
            rclpy.spin_once(ros, timeout_sec=0.1)
    finally:
        os.killpg(node.pid, signal.SIGINT)
        out, _ = node.communicate(timeout=20)
    assert merged, out
    points = pointcloud2_to_array(merged[0])
    by_sensor = {int(k): np.stack([points['x'], points['y'], points['z']], axis=1)[
        points['sensor'] == k] for k in np.unique(points['sensor'])}
    # (1, 0, 0) of the turned upper sensor lies 1 m to the left of the mast; the lower
    # sensor's 1 m ahead of it.
    np.testing.assert_allclose(by_sensor[0], [[0.0, -2.0, 6.0]] * 5, atol=1e-5)
    np.testing.assert_allclose(by_sensor[1], [[3.0, -3.0, 0.5]] * 3, atol=1e-5)
    poses = statuses[-1].sensor_poses
    assert [(p.position.x, p.position.y, p.position.z) for p in poses] == [
        (0.0, -3.0, 6.0), (2.0, -3.0, 0.5)]
    assert 'sensor poses from /tf_static, root frame station' in out
    assert node.returncode == 0, out


def test_the_built_tf2_messages_are_ros_jazzys() -> None:
    """vendor/tf2_msgs against rosbags' copy of the Jazzy definitions: fields and constants."""
    from rosbags.typesys import Stores, get_typestore
    from tf2_msgs.msg import TF2Error, TFMessage

    jazzy = get_typestore(Stores.ROS2_JAZZY).fielddefs
    constants, fields = jazzy['tf2_msgs/msg/TF2Error']
    assert {name: getattr(TF2Error, name) for name, _, _ in constants} == {
        name: value for name, _, value in constants}
    assert list(TF2Error.get_fields_and_field_types()) == [name for name, _ in fields]
    assert [name for name, _ in jazzy['tf2_msgs/msg/TFMessage'][1]] == ['transforms']
    assert TFMessage.get_fields_and_field_types() == {
        'transforms': 'sequence<geometry_msgs/TransformStamped>'}
