"""The segmentation node over DDS segments each frame with the tracks of the frame before it,
as when the graph keeps up with a sensor: a replay running as fast as it can had the tracker
frames behind, and one bag came out differently run to run."""

from __future__ import annotations

import os
import signal
import time
from functools import partial
from pathlib import Path

import numpy as np
import node_helpers
from node_helpers import spin_until

ROOT = Path(__file__).resolve().parents[2]
PARAMS = ROOT / 'config' / 'segmentation.yaml'
T0_NS = 1_780_000_000_000_000_000
FRAME_NS = 100_000_000

start_node = partial(node_helpers.start_node, 'lidar_fhwa.nodes.segmentation', PARAMS)


def _frame(stamp_ns: int):  # noqa: ANN202 (rclpy msg)
    """A patch of ground 20 m from a sensor 5 m up (each frame the same)."""
    from lidar_fhwa.io import rclpy_message_types
    from lidar_fhwa.io.frame import POINT_DTYPE
    from lidar_fhwa.io.pointcloud2 import array_to_pointcloud2

    grid = np.stack(np.meshgrid(np.arange(18.0, 22.0, 0.1), np.arange(-2.0, 2.0, 0.1)),
                    -1).reshape(-1, 2)
    points = np.zeros(len(grid), POINT_DTYPE)
    points['x'], points['y'] = grid[:, 0], grid[:, 1]
    return array_to_pointcloud2(points, stamp_ns=stamp_ns, frame_id='road',
                                types=rclpy_message_types())


def _tracks(stamp_ns: int):  # noqa: ANN202 (rclpy msg)
    from lidar_fhwa_msgs.msg import TrackArray
    from std_msgs.msg import Header

    from lidar_fhwa.nodes.convert import stamp_msg

    return TrackArray(header=Header(stamp=stamp_msg(stamp_ns), frame_id='road'), tracks=[])


def test_a_frame_waits_for_the_tracks_of_the_frame_before_it(ros, graph_env) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from lidar_fhwa_msgs.msg import DetectedObjectArray, TrackArray
    from sensor_msgs.msg import PointCloud2

    from lidar_fhwa.nodes.base import (
        OBJECTS_QOS,
        OBJECTS_TOPIC,
        POINTS_QOS,
        POINTS_TOPIC,
        TRACKS_TOPIC,
    )
    from lidar_fhwa.nodes.convert import stamp_ns_of

    objects: dict[int, float] = {}
    status: list = []

    def on_objects(msg) -> None:
        objects[stamp_ns_of(msg.header.stamp)] = time.monotonic()

    def on_diagnostics(msg) -> None:
        status.extend(s for s in msg.status if s.name == 'lidar_fhwa/segmentation')

    ros.create_subscription(DetectedObjectArray, OBJECTS_TOPIC, on_objects, OBJECTS_QOS)
    ros.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
    points = ros.create_publisher(PointCloud2, POINTS_TOPIC, POINTS_QOS)
    tracks = ros.create_publisher(TrackArray, TRACKS_TOPIC, 10)
    node = start_node(graph_env, 'extrinsics:=[0.0, 0.0, 5.0, 0.0, 0.0, 0.0]',
                      'status_period_s:=0.2')
    t1, t2, t3 = (T0_NS + k * FRAME_NS for k in (1, 2, 3))
    try:
        assert spin_until(ros, lambda: points.get_subscription_count() > 0
                          and tracks.get_subscription_count() > 0, 30), 'no subscriber'
        # No tracker heard yet: a frame goes straight on.
        points.publish(_frame(t1))
        assert spin_until(ros, lambda: t1 in objects, 30)
        # A tracker heard, its tracks not yet of t1: the next frame waits for them.
        tracks.publish(_tracks(T0_NS))
        spin_until(ros, lambda: False, 0.3)
        points.publish(_frame(t2))
        spin_until(ros, lambda: t2 in objects, 1.0)
        assert t2 not in objects, 'segmented before the tracks of the frame before it'
        sent = time.monotonic()
        tracks.publish(_tracks(t1))
        assert spin_until(ros, lambda: t2 in objects, 10)
        assert objects[t2] - sent < 1.0
        # Tracks that never come (a tracker that dropped t2): on after TRACKS_WAIT_S, counted.
        sent = time.monotonic()
        points.publish(_frame(t3))
        assert spin_until(ros, lambda: t3 in objects, 10)
        assert objects[t3] - sent >= 1.9

        def waited() -> str | None:
            return {v.key: v.value for v in status[-1].values}.get(
                'frames_without_last_tracks') if status else None

        assert spin_until(ros, lambda: waited() == '1', 10), waited()
    finally:
        os.killpg(node.pid, signal.SIGINT)
        out, _ = node.communicate(timeout=30)
    assert 'a frame segmented without the tracks of the frame before it' in out
    assert node.returncode == 0, out
