"""tracking: each frame's objects in, live tracks and one observation per finished vehicle out."""

from __future__ import annotations

import collections
import time
import traceback
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from lidar_fhwa_msgs.msg import DetectedObjectArray, TrackArray, VehicleObservation
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from lidar_fhwa.core.boxes import as_xyz
from lidar_fhwa.core.errors import CoreError
from lidar_fhwa.core.ingest import DropCounter
from lidar_fhwa.core.object_type import ObjectTypeClassifier, ObjectTypeConfig, track_object_type
from lidar_fhwa.core.tracking import Tracker, TrackerConfig, TrackState, VehicleTrack
from lidar_fhwa.io import IngestError
from lidar_fhwa.io.pointcloud2 import rclpy_message_types
from lidar_fhwa.nodes.base import (
    MARKERS_TOPIC,
    OBJECTS_QOS,
    OBJECTS_TOPIC,
    OBSERVATIONS_TOPIC,
    TRACKS_TOPIC,
    VEHICLE_QOS,
    ParameterValueError,
    StageNode,
    declare_config,
    run_node,
    shipped,
)
from lidar_fhwa.nodes.convert import (
    detection_of,
    diagnostics_msg,
    observation_msg,
    stamp_ns_of,
    track_markers,
    track_msg,
)

SHIPPED_OBJECT_TYPE_MODEL = Path('models') / 'object_type.safetensors'


DRAIN_LIMIT_S = 12.0
"""Longest :meth:`TrackingNode.drain` waits [s]: under the supervisor's 15 s stop timeout."""


class TrackingNode(StageNode):
    def __init__(self, **node_kwargs: object) -> None:
        super().__init__('tracking', **node_kwargs)
        self.declare_parameter('min_hits', 3)
        self.declare_parameter('max_missed_frames', 10)
        self.declare_parameter('roi_x_m', [-100.0, 100.0])
        self.declare_parameter('roi_y_m', [-50.0, 50.0])
        self.declare_parameter('sensor_xy_m', [0.0, 0.0])
        self.declare_parameter('carry_centres', False)
        self.declare_parameter('cloud_frames', 0)
        self.declare_parameter('frame_id', 'road')
        self.declare_parameter('status_period_s', 1.0)
        self.declare_parameter('object_type_model', 'shipped')
        param = self.get_parameter
        try:
            config = TrackerConfig(
                min_hits=int(param('min_hits').value),
                max_missed_frames=int(param('max_missed_frames').value),
                roi_x_m=tuple(float(v) for v in param('roi_x_m').value),
                roi_y_m=tuple(float(v) for v in param('roi_y_m').value),
                sensor_xy_m=tuple(float(v) for v in param('sensor_xy_m').value),
                carry_centres=bool(param('carry_centres').value))
            self._type_config = declare_config(self, ObjectTypeConfig(), 'object_type.')
            model = str(param('object_type_model').value)
            if model == 'shipped':
                model = str(shipped(SHIPPED_OBJECT_TYPE_MODEL))
            self._typer = ObjectTypeClassifier.load(model) if model else None
            self._cloud_frames = int(param('cloud_frames').value)
            if self._cloud_frames < 0:
                msg = f'cloud_frames must be 0 (every frame) or more, got {self._cloud_frames}'
                raise ValueError(msg)
        except (CoreError, ValueError, TypeError) as error:
            raise ParameterValueError(str(error)) from error
        self.non_vehicles: collections.Counter[str] = collections.Counter()
        self._frame_id = str(param('frame_id').value)
        self._tracker = Tracker(config)
        self._types = rclpy_message_types()
        self.drops = DropCounter()
        self.frames = 0
        self.vehicles = 0
        self._live = 0
        self._latency_s: list[float] = []
        self._tracks_pub = self.create_publisher(TrackArray, TRACKS_TOPIC, 10)
        self._observations_pub = self.create_publisher(VehicleObservation, OBSERVATIONS_TOPIC,
                                                       VEHICLE_QOS)
        self._markers_pub = self.create_publisher(MarkerArray, MARKERS_TOPIC, 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_subscription(DetectedObjectArray, OBJECTS_TOPIC, self._on_objects,
                                 OBJECTS_QOS)
        self.create_timer(float(param('status_period_s').value), self._publish_diagnostics)

    def _on_objects(self, msg: DetectedObjectArray) -> None:
        started = time.perf_counter()
        stamp_ns = stamp_ns_of(msg.header.stamp)
        try:
            detections = [detection_of(o) for o in msg.objects]
            output = self._tracker.update(stamp_ns, detections)
        except (CoreError, IngestError) as error:
            # A repeated or out-of-order frame, or a malformed object: count it, go on.
            self.drops.add(f'frame not tracked: {error}')
            self.get_logger().warn(f'frame not tracked: {error}', throttle_duration_sec=5.0)
            return
        except Exception:  # noqa: BLE001 - a live graph outlives one frame's bug
            self.drops.add('frame not tracked: internal error')
            self.get_logger().error(f'frame not tracked:\n{traceback.format_exc()}',
                                    throttle_duration_sec=5.0)
            return
        self.frames += 1
        self._live = sum(s.state != TrackState.FINISHED for s in output.tracks)
        header = Header(stamp=msg.header.stamp, frame_id=self._frame_id)
        self._tracks_pub.publish(TrackArray(
            header=header, tracks=[track_msg(s, self._frame_id) for s in output.tracks]))
        self._markers_pub.publish(MarkerArray(markers=track_markers(output.tracks,
                                                                    self._frame_id)))
        self._publish_vehicles(output.finished)
        self._latency_s.append(time.perf_counter() - started)

    def _publish_vehicles(self, vehicles: tuple[VehicleTrack, ...]) -> None:
        for vehicle in vehicles:
            if self._typer is not None and not self._is_vehicle(vehicle):
                continue
            if self._cloud_frames:
                vehicle = vehicle.with_clouds_thinned(self._cloud_frames)
            self._observations_pub.publish(observation_msg(vehicle, self._frame_id, self._types))
            self.vehicles += 1

    def _is_vehicle(self, vehicle: VehicleTrack) -> bool:
        """The object-type network's verdict; a track it cannot judge stays a vehicle."""
        try:
            kind = track_object_type(self._typer, [as_xyz(d.points) for d in vehicle.detections],
                                     vehicle.speed_mps, self._type_config)
        except Exception:  # noqa: BLE001 - never lose a vehicle to a typing bug
            self.get_logger().error(f'track {vehicle.track_id}: object type failed, kept as a '
                                    f'vehicle:\n{traceback.format_exc()}')
            return True
        if kind.is_vehicle:
            return True
        self.non_vehicles[kind.object_type] += 1
        scores = ', '.join(f'{t} {s:.2f}' for t, s in kind.scores.items())
        self.get_logger().info(f'track {vehicle.track_id}: a {kind.object_type}, not a vehicle '
                               f'({scores}; {vehicle.speed_mps:.1f} m/s): left out')
        return False

    def _publish_diagnostics(self) -> None:
        latency, self._latency_s = self._latency_s, []
        values = {'frames': self.frames, 'frames_not_tracked': self.drops.total,
                  'live_tracks': self._live, 'vehicles': self.vehicles,
                  'fragments_dropped': self._tracker.fragments_dropped,
                  **{f'non_vehicles_{t}': n for t, n in sorted(self.non_vehicles.items())},
                  'latency_ms_max': 1e3 * max(latency) if latency else 0.0}
        self._diag_pub.publish(diagnostics_msg(
            self.get_clock().now().to_msg(), 'lidar_fhwa/tracking', values,
            warn=bool(self.drops.total), message='; '.join(self.drops.lines())))

    def drain(self, executor: SingleThreadedExecutor) -> None:
        # Objects still in flight first, then every live vehicle: a stream that ends must
        # not lose the vehicle in view. Their delivery is waited for as long as the
        # supervisor's stop timeout leaves, and one not acknowledged is said.
        started = time.monotonic()
        self.spin_for(executor, 0.5)
        last = self._tracker.finish_all()
        self._publish_vehicles(last)
        left = max(1.0, DRAIN_LIMIT_S - (time.monotonic() - started))
        if last and not self._observations_pub.wait_for_all_acked(Duration(seconds=left)):
            self.get_logger().warn(
                f'the last {len(last)} vehicle(s) were not acknowledged by every subscriber '
                f'within {time.monotonic() - started:.1f} s of the stop: they may be lost')
        self.get_logger().info(f'{self.vehicles} vehicles over {self.frames} frames '
                               f'(drained in {time.monotonic() - started:.1f} s)')


NODE_CLASS = TrackingNode


def main(args: list[str] | None = None) -> int:
    return run_node(TrackingNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
