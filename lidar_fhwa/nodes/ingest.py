"""ingest: points from a driver topic, Velodyne or Livox UDP, a pcap or a bag, into the road
frame on /lidar_fhwa/points; counts on /lidar_fhwa/ingest/status and /diagnostics."""

from __future__ import annotations

import threading
import time

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from lidar_fhwa_msgs.msg import StreamStatus
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from tf2_msgs.msg import TFMessage

from lidar_fhwa.core.errors import CoreError
from lidar_fhwa.core.ingest import (
    DropCounter,
    FrameMerger,
    PacingConfig,
    ReplayClock,
    points_to_road_in_place,
)
from lidar_fhwa.core.road_frame import (
    Extrinsics,
    fit_ground_plane,
    road_from_ground,
    sensor_poses,
)
from lidar_fhwa.io import (
    IngestError,
    VelodyneConfig,
    array_to_pointcloud2,
    pointcloud2_to_array,
    rclpy_message_types,
    to_point_frame,
)
from lidar_fhwa.io.bags import read_bag_frames_and_transforms, static_transforms_of_messages
from lidar_fhwa.io.frame import with_sensor_field
from lidar_fhwa.io.sources import (
    SourceSpec,
    iter_recorded_sources,
    open_live_source,
    parse_source,
)
from lidar_fhwa.nodes.base import (
    CONSUMED_TOPIC,
    POINTS_QOS,
    POINTS_TOPIC,
    SENSOR_QOS,
    STATUS_QOS,
    STATUS_TOPIC,
    TF_STATIC_QOS,
    ParameterValueError,
    StageNode,
    run_node,
)
from lidar_fhwa.nodes.convert import diagnostics_msg, pose_from_matrix


DISCOVERY_SETTLE_S = 1.0
"""Matched consumers unchanged this long: discovery is done."""
DISCOVERY_MAX_S = 5.0


def stamp_to_msg(stamp_ns: int) -> Time:
    return Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)


class IngestNode(StageNode):
    def __init__(self, **node_kwargs: object) -> None:
        super().__init__('ingest', **node_kwargs)
        self.declare_parameter('sources', ['topic:/points'])
        self.declare_parameter('extrinsics', [0.0])  # [x y z roll pitch yaw] per sensor
        self.declare_parameter('time_offsets_s', [0.0])
        self.declare_parameter('velodyne_model', '')
        self.declare_parameter('rate', 1.0)
        self.declare_parameter('max_in_flight', 2)
        self.declare_parameter('required_subscribers', 0)
        self.declare_parameter('required_status_subscribers', 0)
        self.declare_parameter('merge_window_s', 0.05)
        self.declare_parameter('min_points', 1)
        self.declare_parameter('frame_id', 'road')
        self.declare_parameter('status_period_s', 1.0)
        try:
            self._configure()
        except (CoreError, IngestError, ValueError) as error:
            raise ParameterValueError(str(error)) from error

        self._types = rclpy_message_types()
        self._lock = threading.Lock()
        self._acked = threading.Condition(self._lock)
        self._consumed = 0
        self.published = 0
        self.drops = DropCounter()
        self.points_dropped = 0
        self._first_ns: int | None = None
        self._last_ns: int | None = None
        self._latency_s: list[float] = []
        self._points_pub = self.create_publisher(PointCloud2, POINTS_TOPIC, POINTS_QOS)
        self._status_pub = self.create_publisher(StreamStatus, STATUS_TOPIC, STATUS_QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_subscription(Header, CONSUMED_TOPIC, self._on_consumed, 50)
        self.create_timer(self._status_period_s, self._publish_status)
        self._stop = threading.Event()
        self._live = []
        if self._tf_live:
            self.create_subscription(TFMessage, '/tf_static', self._on_tf_static, TF_STATIC_QOS)
        for index, spec in enumerate(self._specs):
            if spec.kind == 'topic':
                self.create_subscription(
                    PointCloud2, spec.location,
                    lambda msg, i=index: self._on_cloud(i, msg), SENSOR_QOS)
            elif not spec.finite:
                self._live.append((index, open_live_source(spec, self._velodyne)))
        self._worker: threading.Thread | None = None
        if self._recorded or self._live:
            self._worker = threading.Thread(target=self._run_sources, daemon=True)
            self._worker.start()
        poses = self._extrinsics_from
        if self._tf_live:
            poses += ', live: frames wait for it'
        elif self._extrinsics_from == '/tf_static':
            poses += f', root frame {self._tf_root}'
        self.get_logger().info(
            f'reading {", ".join(s.kind + ":" + s.location for s in self._specs)} '
            f'-> {POINTS_TOPIC} ({poses})')

    # --- configuration ------------------------------------------------------------------

    def _configure(self) -> None:
        param = self.get_parameter
        texts = list(param('sources').value)
        if not texts:
            raise ValueError('sources is empty: name at least one source')
        self._specs: list[SourceSpec] = [parse_source(t) for t in texts]
        self._recorded = any(spec.finite for spec in self._specs)
        if self._recorded and not all(spec.finite for spec in self._specs):
            raise ValueError(f'cannot mix recorded and live sources: {texts!r}')
        extrinsics = list(param('extrinsics').value)
        n = len(self._specs)
        self._extrinsics_from = 'extrinsics'
        # Live sensors on driver topics wait for their poses on /tf_static, as tf2 would.
        self._tf_live = extrinsics == [0.0] and n > 1 and all(
            spec.kind == 'topic' for spec in self._specs)
        self._static: dict = {}
        self._frame_ids: list[str | None] = [None] * n
        if self._tf_live:
            self._T: list | None = None
            self._extrinsics_from = '/tf_static'
        elif extrinsics == [0.0] and n > 1:
            self._T = self._bag_tf_static(n)
            self._extrinsics_from = '/tf_static'
        elif extrinsics == [0.0]:
            self._T = None  # auto-calibrate from the ground
            self._extrinsics_from = 'auto-calibrated'
        elif len(extrinsics) != 6 * n:
            raise ValueError(f'extrinsics need 6 values per sensor ({6 * n}), got {extrinsics!r}')
        else:
            self._T = [Extrinsics.from_list(extrinsics[6 * i:6 * i + 6]).matrix() for i in range(n)]
        offsets = list(param('time_offsets_s').value)
        if offsets == [0.0]:
            offsets = [0.0] * n
        if len(offsets) != n or not np.all(np.isfinite(offsets)):
            raise ValueError(f'time_offsets_s needs one finite value per sensor, got {offsets!r}')
        self._offsets_ns = [int(round(o * 1e9)) for o in offsets]
        model = param('velodyne_model').value
        self._velodyne = VelodyneConfig(model=model or None)
        self._pacing = PacingConfig(rate=float(param('rate').value),
                                    max_in_flight=int(param('max_in_flight').value))
        self._required_subscribers = int(param('required_subscribers').value)
        self._required_status_subscribers = int(param('required_status_subscribers').value)
        if self._required_subscribers < 0 or self._required_status_subscribers < 0:
            raise ValueError('required_subscribers and required_status_subscribers must be >= 0')
        self._merger = (FrameMerger(n, float(param('merge_window_s').value)) if n > 1 else None)
        self._min_points = int(param('min_points').value)
        if self._min_points < 1:
            raise ValueError(f'min_points must be >= 1, got {self._min_points!r}')
        self._frame_id = str(param('frame_id').value)
        self._status_period_s = float(param('status_period_s').value)
        if not self._status_period_s > 0:
            raise ValueError(f'status_period_s must be > 0, got {self._status_period_s!r}')

    def _bag_tf_static(self, n: int) -> list:
        """Each sensor's pose from the bags' ``/tf_static``: the chain from its clouds'
        ``frame_id`` to the root of the tree, which must be one frame for all."""
        if not all(spec.kind == 'bag' for spec in self._specs):
            raise ValueError(f'{n} live sensors need extrinsics: 6 values each, got none '
                             '(sensors on driver topics take theirs from /tf_static)')
        trees, frames = [], []
        for spec in self._specs:
            names, static = read_bag_frames_and_transforms(spec.location, [spec.topic])
            if not static:
                raise ValueError(f'{n} sensors need extrinsics: 6 values each, or a '
                                 f'/tf_static in the bag; {spec.location} has none')
            trees.append(static)
            frames.append(names[0])
        self._tf_root, poses = sensor_poses(trees, frames)
        return poses

    def _on_tf_static(self, msg: TFMessage) -> None:
        with self._lock:
            self._static.update(static_transforms_of_messages([msg]))

    def _live_tf_static(self) -> tuple[list | None, str]:
        """The sensors' poses once /tf_static holds every sensor's frame, else None and what
        is missing."""
        with self._lock:
            frames, static = list(self._frame_ids), dict(self._static)
        if None in frames:
            missing = self._specs[frames.index(None)].location
            return None, f'no frame from {missing} yet, so its frame_id is unknown'
        if not static:
            return None, 'nothing received'
        try:
            self._tf_root, poses = sensor_poses([static] * len(frames), frames)
        except CoreError as error:
            return None, str(error)
        self.get_logger().info(f'sensor poses from /tf_static, root frame {self._tf_root}')
        return poses, ''

    # --- frames in ----------------------------------------------------------------------

    def _on_cloud(self, sensor: int, msg: PointCloud2) -> None:
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if self._tf_live:
            self._frame_ids[sensor] = msg.header.frame_id
        try:
            points = pointcloud2_to_array(msg)
        except IngestError as error:
            self._drop(f'malformed PointCloud2: {error}')
            return
        self._handle(sensor, stamp_ns, points)

    def _run_sources(self) -> None:
        try:
            if self._recorded:
                self._wait_for_subscribers()
                self._settle_discovery()
                self._replay()
            else:
                self._poll_live()
        except IngestError as error:
            # A broken bag or busy port is reported, not retried: a restart cannot mend it.
            self.get_logger().error(f'source failed: {error}')
            self._drop(f'source failed: {error}')
        finally:
            for _, source in self._live:
                source.close()
        if self._recorded:
            self._finish()

    def _replay(self) -> None:
        clock = ReplayClock(self._pacing.rate)
        for index, item in iter_recorded_sources(self._specs, self._velodyne):
            if self._stop.is_set():
                break
            time.sleep(clock.delay_s(item.recv_ns, time.monotonic()))
            if item.frame is None:
                self._drop(item.error or 'undecodable message')
                continue
            self._handle(index, item.frame.stamp_ns, item.frame.points)

    def _poll_live(self) -> None:
        while not self._stop.is_set():
            for index, source in self._live:
                for frame in source.poll(timeout_s=0.02):
                    self._handle(index, frame.stamp_ns, frame.points)

    def _settle_discovery(self) -> None:
        """Before a replay's first frame or status: let DDS match every consumer already up.

        The supervisor starts a source after its consumers, but discovery between the new
        process and each of them still takes a moment under load; a status published before
        the recorder matched, by a source that then exits, never reaches it.
        """
        settled, deadline = None, time.monotonic() + DISCOVERY_MAX_S
        since = time.monotonic()
        while time.monotonic() < deadline and not self._stop.is_set():
            seen = (self._points_pub.get_subscription_count(),
                    self._status_pub.get_subscription_count(),
                    self.count_publishers(CONSUMED_TOPIC))
            if seen != settled:
                settled, since = seen, time.monotonic()
            elif time.monotonic() - since >= DISCOVERY_SETTLE_S and (
                    any(seen) or time.monotonic() > deadline - DISCOVERY_MAX_S / 2):
                return  # unchanged for a while (and someone there, or half the time gone)
            time.sleep(0.05)

    def _wait_for_subscribers(self) -> None:
        """A replay waits for the consumers its graph names before its first frame or error.

        A frame sent before the segmentation matched is lost (volatile), and so is the status
        of a source that fails at once and exits before the recorder matched: both happened in
        CI, where the timing heuristic of `_settle_discovery` alone returned too early. With
        rate 0.0 the consumer's acknowledgements must be heard too, or the frames outrun it.
        """
        start = time.monotonic()
        while not self._stop.is_set():
            missing = self._missing_consumers()
            if not missing:
                return
            if time.monotonic() - start > 5.0:
                self.get_logger().info(f'waiting for {missing}', throttle_duration_sec=5.0)
            time.sleep(0.05)

    def _missing_consumers(self) -> str:
        wanted = [(self._required_subscribers, self._points_pub.get_subscription_count(),
                   f'subscribers of {POINTS_TOPIC}'),
                  (self._required_status_subscribers, self._status_pub.get_subscription_count(),
                   f'subscribers of {STATUS_TOPIC}')]
        if self._pacing.rate == 0.0 and self._required_subscribers:
            wanted.append((1, self.count_publishers(CONSUMED_TOPIC),
                           f'publishers of {CONSUMED_TOPIC}'))
        return ', '.join(f'{need - have} more {what}' for need, have, what in wanted if have < need)

    # --- frames out ---------------------------------------------------------------------

    def _handle(self, sensor: int, stamp_ns: int, points: np.ndarray) -> None:
        """One sensor frame, in any point layout: filter, into the road frame, merge, publish."""
        started = time.perf_counter()
        try:
            # Ingest's own copy, moved in place below.
            road, nonfinite = to_point_frame(points, stamp_ns=stamp_ns)
        except IngestError as error:
            self._drop(f'malformed points: {error}')
            return
        with self._lock:
            self.points_dropped += nonfinite
        if len(road) < self._min_points:
            self._drop('empty frame' if len(road) == 0 else 'too few points')
            return
        T = self._road_transform(sensor, road)
        if T is None:
            return
        stamp_ns += self._offsets_ns[sensor]
        points_to_road_in_place(road, T)
        if self._merger is not None:
            merged = self._merger.add(sensor, stamp_ns, road)
            if merged is None:
                return
            stamp_ns, road = merged.stamp_ns, with_sensor_field(merged.points, merged.sensor)
        self._publish(stamp_ns, road, started)

    def _road_transform(self, sensor: int, points: np.ndarray) -> np.ndarray | None:
        if self._T is not None:
            return self._T[sensor]
        if self._tf_live:
            self._T, missing = self._live_tf_static()
            if self._T is None:
                self._drop(f'waiting for /tf_static: {missing}')
                return None
            # Segmentation needs the sensors' poses before the first frame it sees.
            self._status_pub.publish(self._status(finished=False))
            return self._T[sensor]
        try:
            plane = fit_ground_plane(np.stack([points['x'], points['y'], points['z']], axis=1))
        except CoreError as error:
            self._drop(f'auto-calibration: {error}')
            return None
        self._T = [road_from_ground(plane)]
        self.get_logger().info(
            f'auto-calibrated: sensor {plane.sensor_height_m:.2f} m above the ground, '
            f'ground normal {np.round(plane.normal, 3).tolist()} in the sensor frame')
        # Segmentation needs the sensor's pose before the first frame it sees.
        self._status_pub.publish(self._status(finished=False))
        return self._T[0]

    def _publish(self, stamp_ns: int, points: np.ndarray, started: float) -> None:
        if self._recorded and self._pacing.rate == 0.0 and self.count_publishers(CONSUMED_TOPIC):
            self._wait_for_consumer()
        msg = array_to_pointcloud2(points, stamp_ns=stamp_ns, frame_id=self._frame_id,
                                   types=self._types)
        self._points_pub.publish(msg)
        with self._lock:
            self.published += 1
            self._first_ns = stamp_ns if self._first_ns is None else self._first_ns
            self._last_ns = stamp_ns
            self._latency_s.append(time.perf_counter() - started)

    def _wait_for_consumer(self) -> None:
        """Backpressure: stay at most max_in_flight frames ahead of the consumer's acks."""
        with self._acked:
            while self.published - self._consumed >= self._pacing.max_in_flight:
                if self._stop.is_set() or not self._acked.wait(timeout=5.0):
                    if self._stop.is_set() or not self.count_publishers(CONSUMED_TOPIC):
                        return
                    # A consumer that restarted lost what it held; resynchronise, and count.
                    lost = self.published - self._consumed
                    self.drops.add('not acknowledged by the consumer within 5 s', lost)
                    self.get_logger().warn(f'{lost} frames not acknowledged within 5 s')
                    self._consumed = self.published

    def _on_consumed(self, _msg: Header) -> None:
        with self._acked:
            self._consumed += 1
            self._acked.notify_all()

    def _drop(self, reason: str) -> None:
        with self._lock:
            self.drops.add(reason)
        self.get_logger().warn(f'frame dropped: {reason}', throttle_duration_sec=2.0)

    # --- status -------------------------------------------------------------------------

    def _status(self, finished: bool) -> StreamStatus:
        with self._lock:
            status = StreamStatus(
                source=';'.join(s.kind + ':' + s.location for s in self._specs),
                frames_published=self.published, frames_dropped=self.drops.total,
                finished=finished, errors=self.drops.lines() + [
                    f'{count} x packet dropped (sensor {index}): {reason}'
                    for index, source in self._live
                    for reason, count in sorted(source.dropped.items())])
            if self._first_ns is not None:
                status.first_stamp = stamp_to_msg(self._first_ns)
                status.last_stamp = stamp_to_msg(self._last_ns)
            status.sensor_poses = [pose_from_matrix(T) for T in self._T or []]
        status.header.stamp = self.get_clock().now().to_msg()
        status.header.frame_id = self._frame_id
        return status

    def _publish_status(self) -> None:
        status = self._status(finished=False)
        self._status_pub.publish(status)
        with self._lock:
            latency = self._latency_s
            self._latency_s = []
        values = {
            'frames_published': status.frames_published,
            'frames_dropped': status.frames_dropped,
            'points_dropped_nonfinite': self.points_dropped,
            'frame_rate_hz': len(latency) / self._status_period_s,
            'latency_ms_mean': 1e3 * float(np.mean(latency)) if latency else 0.0,
        }
        self._diag_pub.publish(diagnostics_msg(
            status.header.stamp, 'lidar_fhwa/ingest', values,
            warn=bool(status.frames_dropped), message='; '.join(status.errors),
            hardware_id=status.source))

    def _finish(self) -> None:
        """A finite source is done: say so, reliably, then let the process end."""
        if self._merger is not None and self._merger.unmatched:
            with self._lock:
                self.drops.add('no partner frame from the other sensor', self._merger.unmatched)
        self._settle_discovery()
        self._status_pub.publish(self._status(finished=True))
        self._status_pub.wait_for_all_acked(Duration(seconds=5))
        self.get_logger().info(
            f'source done: {self.published} frames published, {self.drops.total} dropped')
        self.finished.set()

    def drain(self, executor: SingleThreadedExecutor) -> None:
        self._stop.set()
        with self._acked:
            self._acked.notify_all()
        if self._worker is not None:
            self._worker.join(timeout=5.0)


NODE_CLASS = IngestNode


def main(args: list[str] | None = None) -> int:
    return run_node(IngestNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
