"""The ingest node fed bad input over DDS: each bad frame is a counted drop, the node lives on."""

from __future__ import annotations

import array
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def ros():
    import rclpy

    rclpy.init()
    node = rclpy.create_node('bad_input_feeder')
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


def cloud(points: np.ndarray, **changes):
    from lidar_fhwa.io import array_to_pointcloud2, rclpy_message_types

    msg = array_to_pointcloud2(points, stamp_ns=1_780_000_000_000_000_000, frame_id='velodyne',
                               types=rclpy_message_types())
    for key, value in changes.items():
        setattr(msg, key, value)
    return msg


def test_malformed_clouds_are_counted_drops_and_good_ones_still_pass(ros, graph_env) -> None:
    from lidar_fhwa.io import POINT_DTYPE
    from lidar_fhwa_msgs.msg import StreamStatus
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import PointCloud2

    from lidar_fhwa.nodes.base import STATUS_QOS

    node = subprocess.Popen(
        [sys.executable, '-m', 'lidar_fhwa.nodes.ingest', '--ros-args',
         '--params-file', str(ROOT / 'config' / 'ingest.yaml'),
         '-p', 'sources:=["topic:/test/points"]', '-p', 'extrinsics:=[0.,0.,2.,0.,0.,0.]',
         '-p', 'status_period_s:=0.2'],
        cwd=ROOT, env=graph_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        start_new_session=True)
    statuses: list = []
    road: list = []
    ros.create_subscription(StreamStatus, '/lidar_fhwa/ingest/status', statuses.append, STATUS_QOS)
    ros.create_subscription(PointCloud2, '/lidar_fhwa/points', road.append,
                            qos_profile_sensor_data)
    pub = ros.create_publisher(PointCloud2, '/test/points', qos_profile_sensor_data)
    try:
        deadline = time.monotonic() + 20
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            import rclpy
            rclpy.spin_once(ros, timeout_sec=0.1)
        good = np.zeros(100, dtype=POINT_DTYPE)
        good['x'] = np.arange(100)
        nan = good.copy()
        nan['x'][:40] = np.nan
        nan['z'][40:50] = np.inf
        short = cloud(good)
        short.data = array.array('B', bytes(short.data)[:500])
        unknown = cloud(good)
        unknown.fields[3].datatype = 42
        bad = [short, unknown, cloud(good[:0]), cloud(np.full(5, np.nan, dtype=POINT_DTYPE))]
        import rclpy
        # Discovery settles before the bad input: a first frame must make it through.
        while not road and time.monotonic() < deadline:
            pub.publish(cloud(good))
            rclpy.spin_once(ros, timeout_sec=0.2)
        settle = time.monotonic() + 1.0  # warm-up frames still on their way count as such
        while time.monotonic() < settle:
            rclpy.spin_once(ros, timeout_sec=0.1)
        warm_up = len(road)
        for msg in [*bad, cloud(nan), cloud(good)]:
            pub.publish(msg)
            for _ in range(3):
                rclpy.spin_once(ros, timeout_sec=0.05)
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and not (
                statuses and len(road) >= warm_up + 2 and statuses[-1].frames_dropped == 4):
            rclpy.spin_once(ros, timeout_sec=0.1)
        assert node.poll() is None, 'ingest died'
    finally:
        os.killpg(node.pid, signal.SIGINT)
        out, _ = node.communicate(timeout=20)
    status = statuses[-1]
    assert status.frames_dropped == 4, (status, out)
    reasons = ' '.join(status.errors)
    assert 'data holds 500 bytes' in reasons, reasons
    assert 'datatype' in reasons, reasons
    assert 'empty frame' in reasons, reasons
    assert [msg.width for msg in road[warm_up:]] == [50, 100]
    assert all(msg.header.frame_id == 'road' for msg in road)
    assert node.returncode == 0, out


def test_a_replay_that_fails_at_once_waits_for_its_recorder_however_late(
        ros, graph_env, make_ground_bag, tmp_path: Path) -> None:
    """The recorder matches 8 s after the source started, past every discovery timeout."""
    import rclpy
    from lidar_fhwa_msgs.msg import StreamStatus

    from lidar_fhwa.nodes.base import STATUS_QOS

    bag = make_ground_bag(tmp_path / 'cut', 10, storage='sqlite3')
    db3 = next(bag.glob('*.db3'))
    db3.write_bytes(db3.read_bytes()[: db3.stat().st_size // 2])
    node = subprocess.Popen(
        [sys.executable, '-m', 'lidar_fhwa.nodes.ingest', '--ros-args',
         '--params-file', str(ROOT / 'config' / 'ingest.yaml'),
         '-p', f'sources:=["bag:{bag}"]', '-p', 'required_status_subscribers:=1'],
        cwd=ROOT, env=graph_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        start_new_session=True)
    try:
        time.sleep(8.0)
        assert node.poll() is None, 'ingest ended before anyone could hear how'
        statuses: list = []
        ros.create_subscription(StreamStatus, '/lidar_fhwa/ingest/status', statuses.append,
                                STATUS_QOS)
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not any(s.finished for s in statuses):
            rclpy.spin_once(ros, timeout_sec=0.1)
    finally:
        if node.poll() is None:
            os.killpg(node.pid, signal.SIGINT)
        out, _ = node.communicate(timeout=20)
    finished = [s for s in statuses if s.finished]
    assert finished, out
    assert finished[-1].frames_published == 0
    assert any('source failed' in e for e in finished[-1].errors), finished[-1].errors


@pytest.mark.parametrize(('params', 'message'), [
    (['sources:=["nope:x"]'], 'source must be KIND:LOCATION'),
    (['sources:=["velodyne_udp:localhost:99999"]'], 'velodyne_udp:HOST:PORT'),
    (['extrinsics:=[1.0, 2.0]'], 'extrinsics need 6 values per sensor'),
    (['rate:=-1.0'], 'rate must be >= 0'),
    (['required_status_subscribers:=-1'], 'required_status_subscribers must be >= 0'),
    (['sources:=["bag:/a", "topic:/b"]'], 'cannot mix recorded and live sources'),
    (['sources:=["velodyne_udp:127.0.0.1:2368", "velodyne_udp:127.0.0.1:2369"]'],
     '2 live sensors need extrinsics'),
    # Two sensors of a bag without extrinsics: their poses come from the bag's /tf_static.
    (['sources:=["bag:/nope#/a", "bag:/nope#/b"]'], "Bag '/nope' does not exist"),
])
def test_bad_parameter_values_stop_the_node_with_a_clear_message(
    graph_env, params: list[str], message: str
) -> None:
    args = [sys.executable, '-m', 'lidar_fhwa.nodes.ingest', '--ros-args']
    for item in params:
        args += ['-p', item]
    done = subprocess.run(args, cwd=ROOT, env=graph_env, capture_output=True, text=True,
                          timeout=30)
    assert done.returncode == 2
    assert message in done.stderr
    assert 'Traceback' not in done.stderr


def test_two_sensors_of_a_bag_without_tf_static_or_extrinsics_stop_clearly(
        graph_env, ground_bag: Path) -> None:
    topic = '/points'
    args = [sys.executable, '-m', 'lidar_fhwa.nodes.ingest', '--ros-args', '-p',
            f'sources:=["bag:{ground_bag}#{topic}", "bag:{ground_bag}#{topic}"]']
    done = subprocess.run(args, cwd=ROOT, env=graph_env, capture_output=True, text=True,
                          timeout=30)
    assert done.returncode == 2, done.stderr
    assert 'or a /tf_static in the bag' in done.stderr
