"""reconstruction: one finished vehicle's frames in, its merged model out.

Stateless per observation, so several can run side by side: each builds the tracks whose id
modulo ``workers`` is its ``worker_index``. The model goes out in the vehicle frame on
MODELS_TOPIC and, for RViz, on MODEL_CLOUD_TOPIC in the road frame, placed where the vehicle
was in the frame nearest its pass time and stamped with that frame's stamp, so it lies over
that frame's points.
"""

from __future__ import annotations

import queue
import threading
import time
import traceback

from diagnostic_msgs.msg import DiagnosticArray
from lidar_fhwa_msgs.msg import VehicleModel, VehicleObservation
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import PointCloud2

from lidar_fhwa.core.errors import CoreError, ProfileError, ReconstructionError
from lidar_fhwa.core.ingest import DropCounter
from lidar_fhwa.core.profile import ProfileConfig, lower_profile
from lidar_fhwa.core.reconstruction import ReconstructionConfig, reconstruct
from lidar_fhwa.io import IngestError
from lidar_fhwa.io.pointcloud2 import rclpy_message_types
from lidar_fhwa.nodes.base import (
    MODEL_CLOUD_TOPIC,
    MODELS_TOPIC,
    OBSERVATIONS_TOPIC,
    POINTS_QOS,
    VEHICLE_QOS,
    ParameterValueError,
    StageNode,
    declare_config,
    run_node,
)
from lidar_fhwa.nodes.convert import (
    MessageError,
    diagnostics_msg,
    model_cloud_msg,
    model_msg,
    vehicle_pass_of,
)


class ReconstructionNode(StageNode):
    def __init__(self, **node_kwargs: object) -> None:
        super().__init__('reconstruction', **node_kwargs)
        try:
            self._config = declare_config(self, ReconstructionConfig())
            self._profile_config = declare_config(self, ProfileConfig(), 'profile.')
        except (CoreError, ValueError, TypeError) as error:
            raise ParameterValueError(str(error)) from error
        self.declare_parameter('workers', 1)
        self.declare_parameter('worker_index', 0)
        self.declare_parameter('frame_id', 'vehicle')
        self.declare_parameter('status_period_s', 1.0)
        self._workers = int(self.get_parameter('workers').value)
        self._worker_index = int(self.get_parameter('worker_index').value)
        if not 0 <= self._worker_index < self._workers:
            raise ParameterValueError(
                f'worker_index must be within 0..workers-1, got {self._worker_index!r} of '
                f'workers {self._workers!r}')
        self._frame_id = str(self.get_parameter('frame_id').value)
        self._drain_s = self.declare_drain_s()
        self._types = rclpy_message_types()
        self.drops = DropCounter()
        self.observations = 0
        self.models = 0
        self.without_profile = DropCounter()  # models sent with an empty profile, by reason
        self._build_s_total = 0.0
        self._build_s_max = 0.0
        self._last: dict[str, object] = {}
        self._models_pub = self.create_publisher(VehicleModel, MODELS_TOPIC, VEHICLE_QOS)
        self._cloud_pub = self.create_publisher(PointCloud2, MODEL_CLOUD_TOPIC, POINTS_QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        # A truck takes seconds to build: in a thread of its own, so that the executor keeps
        # serving the heartbeat (the supervisor kills a node silent for 10 s), diagnostics
        # and, in a one-process graph, the other nodes. None in the queue ends the thread.
        self._queue: queue.Queue[VehicleObservation | None] = queue.Queue()
        self._builder = threading.Thread(target=self._build_queued, name='reconstruction',
                                         daemon=True)
        self._builder.start()
        self.create_subscription(VehicleObservation, OBSERVATIONS_TOPIC, self._on_observation,
                                 VEHICLE_QOS)
        self.create_timer(float(self.get_parameter('status_period_s').value),
                          self._publish_diagnostics)

    def _on_observation(self, msg: VehicleObservation) -> None:
        # Every worker hears every vehicle; the track id says whose it is.
        if int(msg.track_id) % self._workers != self._worker_index:
            return
        self.observations += 1
        self._queue.put(msg)

    def _build_queued(self) -> None:
        while (msg := self._queue.get()) is not None:
            self._build(msg)

    def _drop(self, reason: str, track_id: int, detail: str) -> None:
        # Counted by reason alone; the detail (values, a traceback) goes to the log.
        self.drops.add(reason)
        self.get_logger().warn(f'track {track_id}: {reason}: {detail}')

    def _build(self, msg: VehicleObservation) -> None:
        track_id = int(msg.track_id)
        started = time.perf_counter()
        try:
            vehicle_pass = vehicle_pass_of(msg)
        except (MessageError, IngestError) as error:
            self._drop('malformed observation', track_id, str(error))
            return
        try:
            model = reconstruct(vehicle_pass, self._config)
        except ReconstructionError as error:
            self._drop('too little to reconstruct', track_id, str(error))
            return
        except Exception:  # noqa: BLE001 - a live graph outlives one vehicle's bug
            self.drops.add('internal error')
            self.get_logger().error(f'track {track_id}: internal error:\n'
                                    f'{traceback.format_exc()}')
            return
        # A model too sparse for the feature still has its size and points: it goes out
        # with an empty profile, counted, rather than not at all.
        profile = None
        try:
            profile = lower_profile(model.points, self._profile_config)
        except ProfileError as error:
            self.without_profile.add('model without lower profile')
            self.get_logger().warn(f'track {track_id}: no lower profile: {error}')
        except Exception:  # noqa: BLE001 - as above, and the model is still worth sending
            self.without_profile.add('internal error in the lower profile')
            self.get_logger().error(f'track {track_id}: internal error in the lower profile:'
                                    f'\n{traceback.format_exc()}')
        build_s = time.perf_counter() - started
        self._models_pub.publish(model_msg(model, self._frame_id, self._types,
                                           profile=profile))
        self._cloud_pub.publish(model_cloud_msg(model, msg.header.frame_id, self._types))
        self._build_s_total += build_s
        self._build_s_max = max(self._build_s_max, build_s)
        self.models += 1
        self._last = {'last_track_id': track_id, 'last_frames_used': model.frames_used,
                      'last_fitness': round(model.fitness, 3),
                      'last_rmse_m': round(model.rmse_m, 4),
                      'last_length_m': round(model.length_m, 2)}

    def _publish_diagnostics(self) -> None:
        mean_s = self._build_s_total / self.models if self.models else 0.0
        values = {'observations': self.observations, 'models': self.models,
                  'models_without_profile': self.without_profile.total,
                  'queued': self._queue.qsize(), 'observations_dropped': self.drops.total,
                  'build_ms_mean': round(1e3 * mean_s, 1),
                  'build_ms_max': round(1e3 * self._build_s_max, 1), **self._last}
        self._diag_pub.publish(diagnostics_msg(
            self.get_clock().now().to_msg(), f'lidar_fhwa/{self.get_name()}', values,
            warn=bool(self.drops.total or self.without_profile.total),
            message='; '.join(self.drops.lines() + self.without_profile.lines())))

    def drain(self, executor: SingleThreadedExecutor) -> None:
        # Upstream has handed on its last vehicles before this node is stopped: take every
        # observation still arriving until none has come for drain_s, build all of them,
        # and make sure the recorder has the models before the process goes.
        self.spin_until_quiet(executor, self._drain_s, lambda: self.observations)
        self._queue.put(None)
        while self._builder.is_alive():
            executor.spin_once(timeout_sec=0.05)
        self._models_pub.wait_for_all_acked(Duration(seconds=5))
        self._publish_diagnostics()
        self.get_logger().info(
            f'{self.models} models of {self.observations} observations '
            f'({self.drops.total} dropped{": " if self.drops.total else ""}'
            f'{"; ".join(self.drops.lines())})')


NODE_CLASS = ReconstructionNode


def main(args: list[str] | None = None) -> int:
    return run_node(ReconstructionNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
