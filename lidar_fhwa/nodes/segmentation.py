"""segmentation: road-frame points in, the frame's objects (boxes and points) out."""

from __future__ import annotations

import collections
import time
import traceback
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from lidar_fhwa_msgs.msg import DetectedObjectArray, StreamStatus, TrackArray
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from lidar_fhwa.core.background import BackgroundConfig, BackgroundModel
from lidar_fhwa.core.boxes import BoxFitConfig
from lidar_fhwa.core.clustering import ClusteringConfig
from lidar_fhwa.core.errors import CoreError
from lidar_fhwa.core.ingest import DropCounter
from lidar_fhwa.core.road_frame import Extrinsics
from lidar_fhwa.core.segmentation import SegmentationConfig, Segmenter
from lidar_fhwa.core.tracking import TrackState
from lidar_fhwa.io import IngestError, pointcloud2_to_array, to_point_frame
from lidar_fhwa.io.frame import SENSOR_FIELD, sensor_indices
from lidar_fhwa.io.pointcloud2 import rclpy_message_types
from lidar_fhwa.nodes.base import (
    CONSUMED_TOPIC,
    OBJECTS_QOS,
    OBJECTS_TOPIC,
    POINTS_QOS,
    POINTS_TOPIC,
    STATUS_QOS,
    STATUS_TOPIC,
    TRACKS_TOPIC,
    ParameterValueError,
    StageNode,
    run_node,
)
from lidar_fhwa.nodes.convert import (
    box_of_track,
    detection_msg,
    diagnostics_msg,
    matrix_from_pose,
    stamp_ns_of,
)

PENDING_FRAMES = 50
"""Frames held while the sensor's pose is not yet known (ingest sends it with its status)."""


TRACKER_WAIT_S = 4.0

TRACKS_WAIT_S = 2.0
"""Longest a frame waits for the tracks of the frame before it [s]; then it is segmented
with the tracks at hand (a tracker that dropped that frame, or is restarting)."""

WAITING_FRAMES = 10
"""Frames held for tracks at most: beyond, the oldest goes on with the tracks at hand."""

class SegmentationNode(StageNode):
    def __init__(self, **node_kwargs: object) -> None:
        super().__init__('segmentation', **node_kwargs)
        self.declare_parameter('sensor_model', 'VLP-32C')
        self.declare_parameter('clustering_method', 'adaptive_dbscan')
        self.declare_parameter('box_method', 'l_shape')
        self.declare_parameter('warmup_frames', 10)
        self.declare_parameter('background_path', '')
        self.declare_parameter('save_background_path', '')
        self.declare_parameter('extrinsics', [0.0])
        self.declare_parameter('frame_id', 'road')
        self.declare_parameter('status_period_s', 1.0)
        param = self.get_parameter
        try:
            config = SegmentationConfig(
                background=BackgroundConfig.for_sensor(str(param('sensor_model').value)),
                clustering=ClusteringConfig(method=str(param('clustering_method').value)),
                boxes=BoxFitConfig(method=str(param('box_method').value)),
                warmup_frames=int(param('warmup_frames').value))
            background_path = str(param('background_path').value)
            backgrounds = BackgroundModel.load_site(background_path) if background_path else ()
        except (CoreError, OSError) as error:
            raise ParameterValueError(str(error)) from error
        extrinsics = [float(v) for v in param('extrinsics').value]
        if extrinsics != [0.0] and len(extrinsics) != 6:
            raise ParameterValueError(
                f'extrinsics must be [x y z roll pitch yaw] or [0.0] (from ingest), '
                f'got {extrinsics!r}')
        # (S, 4, 4): the pose of each sensor of the (merged) clouds
        self._T: np.ndarray | None = (
            None if extrinsics == [0.0] else Extrinsics.from_list(extrinsics).matrix()[None])
        self._warned_unmerged = False
        self._save_path = str(param('save_background_path').value)
        self._frame_id = str(param('frame_id').value)
        self._segmenter = Segmenter(config, backgrounds)
        self._types = rclpy_message_types()
        self._live_boxes: list = []
        self._pending: list[PointCloud2] = []
        # The live tracks a frame is segmented with are those of the frame before it, as
        # when the graph keeps up with a sensor: a replay running as fast as it can had the
        # tracker frames behind, and a replay of one bag came out differently run to run.
        self._waiting: collections.deque[tuple[float, PointCloud2]] = collections.deque()
        self._sent_ns: int | None = None
        self._tracks_ns: int | None = None
        self.frames_without_last_tracks = 0
        self.drops = DropCounter()
        self.frames = 0
        self._stats: list[tuple[float, int, int]] = []
        self._objects_pub = self.create_publisher(DetectedObjectArray, OBJECTS_TOPIC, OBJECTS_QOS)
        self._tracker_waited = False
        self._ack_pub = self.create_publisher(Header, CONSUMED_TOPIC, 50)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_subscription(PointCloud2, POINTS_TOPIC, self._on_points, POINTS_QOS)
        self.create_subscription(StreamStatus, STATUS_TOPIC, self._on_status, STATUS_QOS)
        self.create_subscription(TrackArray, TRACKS_TOPIC, self._on_tracks, 10)
        self.create_timer(float(param('status_period_s').value), self._publish_diagnostics)
        self.create_timer(0.05, self._release_overdue)
        self.get_logger().info(
            f'{config.clustering.method}, {config.boxes.method} boxes, background '
            f'{background_path or "learned from this run"}'
            f'{f" ({len(backgrounds)} sensors)" if len(backgrounds) > 1 else ""}')

    def _on_status(self, msg: StreamStatus) -> None:
        if self._T is None and msg.sensor_poses:
            self._T = np.stack([matrix_from_pose(pose) for pose in msg.sensor_poses])
            for cloud in self._pending:
                self._on_points(cloud)
            self._pending = []

    def _on_tracks(self, msg: TrackArray) -> None:
        self._live_boxes = [box_of_track(t) for t in msg.tracks
                            if t.state in (TrackState.CONFIRMED, TrackState.LOST)]
        self._tracks_ns = stamp_ns_of(msg.header.stamp)
        self._release()

    def _release(self) -> None:
        """Segment the frames waiting whose tracks are in: the first frames go on before
        any tracker is heard, then each once the tracks of the frame sent before it are."""
        while self._waiting:
            tracked = (self._tracks_ns is None or self._sent_ns is None
                       or self._tracks_ns >= self._sent_ns)
            if not tracked and len(self._waiting) <= WAITING_FRAMES:
                return
            self._segment_next(tracked=tracked)

    def _release_overdue(self) -> None:
        if self._waiting and time.monotonic() - self._waiting[0][0] > TRACKS_WAIT_S:
            self._segment_next(tracked=False)
            self._release()

    def _segment_next(self, *, tracked: bool) -> None:
        if not tracked:
            self.frames_without_last_tracks += 1
            self.get_logger().warn('a frame segmented without the tracks of the frame before '
                                   f'it (waited {TRACKS_WAIT_S} s or behind {WAITING_FRAMES} '
                                   'frames)', throttle_duration_sec=5.0)
        self._segment(self._waiting.popleft()[1])

    def _wait_for_tracker(self) -> None:
        """Before the first frame's objects: give DDS a moment to match the tracker.

        Under load (five processes starting on two cores) the tracker sometimes matched
        only after a short replay's last frame, and a demo reported no vehicle at all.
        Bounded below ingest's 5 s backpressure wait, and done once.
        """
        if self._tracker_waited:
            return
        self._tracker_waited = True
        deadline = time.monotonic() + TRACKER_WAIT_S
        while not self._objects_pub.get_subscription_count() and time.monotonic() < deadline:
            time.sleep(0.05)

    def _on_points(self, msg: PointCloud2) -> None:
        if self._T is None:
            if len(self._pending) >= PENDING_FRAMES:
                self._drop('no sensor pose from ingest yet')
                self._ack(msg.header)
                return
            self._pending.append(msg)
            return
        self._waiting.append((time.monotonic(), msg))
        self._release()

    def _segment(self, msg: PointCloud2) -> None:
        self._wait_for_tracker()
        started = time.perf_counter()
        stamp_ns = stamp_ns_of(msg.header.stamp)
        try:
            raw = pointcloud2_to_array(msg)
            points, _ = to_point_frame(raw, stamp_ns=stamp_ns)
            sensor = sensor_indices(raw)
            if sensor is None and len(self._T) > 1 and not self._warned_unmerged:
                self._warned_unmerged = True
                self.get_logger().warn(f'{len(self._T)} sensors but clouds without a '
                                       f'{SENSOR_FIELD!r} field: background cells follow '
                                       'the first sensor')
            result = self._segmenter.segment(stamp_ns, points, T_road_sensor=self._T,
                                             sensor=sensor, live_boxes=self._live_boxes)
        except (IngestError, CoreError) as error:
            self._drop(f'malformed points: {error}')
            result = None
        except Exception:  # noqa: BLE001 - a live graph outlives one frame's bug
            self._drop('internal error')
            self.get_logger().error(f'frame not segmented:\n{traceback.format_exc()}',
                                    throttle_duration_sec=5.0)
            result = None
        out = DetectedObjectArray(header=Header(stamp=msg.header.stamp, frame_id=self._frame_id))
        if result is not None:
            out.foreground_points = result.foreground_points
            out.objects = [detection_msg(d, i, self._frame_id, self._types)
                           for i, d in enumerate(result.detections)]
        # One array per frame, empty or not: the tracker counts frames by them.
        self._objects_pub.publish(out)
        self._sent_ns = stamp_ns
        self._ack(msg.header)
        self.frames += 1
        self._stats.append((time.perf_counter() - started,
                            0 if result is None else result.foreground_points, len(out.objects)))

    def _ack(self, header: Header) -> None:
        self._ack_pub.publish(header)

    def _drop(self, reason: str) -> None:
        self.drops.add(reason)
        self.get_logger().warn(f'frame dropped: {reason}', throttle_duration_sec=5.0)

    def _publish_diagnostics(self) -> None:
        stats, self._stats = self._stats, []
        values = {'frames': self.frames, 'frames_dropped': self.drops.total,
                  'frames_without_last_tracks': self.frames_without_last_tracks,
                  'frames_in_period': len(stats),
                  'latency_ms_median': 1e3 * float(np.median([s[0] for s in stats]))
                  if stats else 0.0,
                  'foreground_points_mean': float(np.mean([s[1] for s in stats]))
                  if stats else 0.0,
                  'objects_mean': float(np.mean([s[2] for s in stats])) if stats else 0.0,
                  'background_frames_learned': self._segmenter.frames_learned,
                  'warming_up': (self._segmenter.frames_learned
                                 < self._segmenter.config.warmup_frames)}
        self._diag_pub.publish(diagnostics_msg(
            self.get_clock().now().to_msg(), 'lidar_fhwa/segmentation', values,
            warn=bool(self.drops.total), message='; '.join(self.drops.lines())))

    def drain(self, executor: SingleThreadedExecutor) -> None:
        self.spin_for(executor, 0.5)
        deadline = time.monotonic() + TRACKS_WAIT_S * (len(self._waiting) + 1)
        while self._waiting and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        if self._waiting:  # never lost: segmented with the tracks at hand
            while self._waiting:
                self._segment_next(tracked=False)
            self.spin_for(executor, 0.5)
        if self._save_path:
            Path(self._save_path).parent.mkdir(parents=True, exist_ok=True)
            self._segmenter.background(0)  # a run that saw no frame saves an empty model
            BackgroundModel.save_site(self._segmenter.backgrounds, self._save_path)
            self.get_logger().info(f'background saved to {self._save_path}')


NODE_CLASS = SegmentationNode


def main(args: list[str] | None = None) -> int:
    return run_node(SegmentationNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
