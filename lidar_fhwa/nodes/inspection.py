"""inspection: a vehicle model in, its carriage's dimensions, tie bars and oversize alarms out.

The carriage is measured by `core.inspection.inspect_carriage`; its right-rear top corner is
put into the station frame at the pass time with the model's frame poses, and each
dimension is checked against the limit profiles named in ``limit_profiles``
(``size_limits_file``, default ``config/size_limits.yaml``). A model without a carriage (a
car, a bare tractor) is counted, not published. ``sensor_y_m`` says where the sensors stand
across the road (0 for a roadside pole: the road frame's origin is below it; -3.5 at the
station): the side of the vehicle they see follows from it. With ``pictures_dir`` set, each
measured carriage is also drawn there (``track_<id>.png``: `lidar_fhwa.eval.carriage_plot`);
a picture that cannot be written is counted and said, the carriage still published.
"""

from __future__ import annotations

import collections
import time
import traceback
from pathlib import Path

import numpy as np
import numpy.typing as npt
from diagnostic_msgs.msg import DiagnosticArray
from lidar_fhwa_msgs.msg import CarriageInspection, VehicleModel
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from visualization_msgs.msg import MarkerArray

from lidar_fhwa.core.axles import near_side
from lidar_fhwa.core.errors import CoreError, InspectionError
from lidar_fhwa.core.ingest import DropCounter
from lidar_fhwa.core.inspection import (
    CarriageMeasurement,
    InspectionConfig,
    inspect_carriage,
    point_at_pass_time,
)
from lidar_fhwa.core.size_limits import (
    OversizeAlarm,
    load_limit_profiles,
    oversize_alarms,
    select_profiles,
)
from lidar_fhwa.eval.carriage_plot import carriage_title, plot_carriage
from lidar_fhwa.io import IngestError
from lidar_fhwa.nodes.base import (
    CARRIAGE_TOPIC,
    MARKERS_TOPIC,
    MODELS_TOPIC,
    VEHICLE_QOS,
    ParameterValueError,
    StageNode,
    declare_config,
    run_node,
    shipped,
)
from lidar_fhwa.nodes.convert import (
    carriage_markers,
    carriage_msg,
    diagnostics_msg,
    model_of,
)

SHIPPED_LIMITS = Path('config') / 'size_limits.yaml'


class InspectionNode(StageNode):
    def __init__(self, **node_kwargs: object) -> None:
        super().__init__('inspection', **node_kwargs)
        self.declare_parameter('size_limits_file', '')
        self.declare_parameter('limit_profiles', ['us_federal'])
        self.declare_parameter('alarm_margin_m', 0.05)
        self.declare_parameter('sensor_y_m', 0.0)
        self.declare_parameter('frame_id', 'station')
        self.declare_parameter('status_period_s', 1.0)
        self.declare_parameter('pictures_dir', '')
        param = self.get_parameter
        try:
            self._config = declare_config(self, InspectionConfig())
            limits = str(param('size_limits_file').value) or shipped(SHIPPED_LIMITS)
            self._profiles = select_profiles(load_limit_profiles(limits),
                                             list(param('limit_profiles').value))
            self._margin_m = float(param('alarm_margin_m').value)
            if not 0 <= self._margin_m < 1:
                raise ValueError(f'alarm_margin_m must be within 0..1 m, got {self._margin_m!r}')
        except (CoreError, ValueError, TypeError) as error:
            raise ParameterValueError(str(error)) from error
        self._sensor_y_m = float(param('sensor_y_m').value)
        self._frame_id = str(param('frame_id').value)
        pictures = str(param('pictures_dir').value)
        self._pictures_dir = Path(pictures) if pictures else None
        self._drain_s = self.declare_drain_s()
        self.drops = DropCounter()
        self.models = 0
        self.inspected = 0
        self.no_carriage = 0
        self.needs_review = 0
        self.pictures = 0
        self.pictures_failed = 0
        self.alarms: collections.Counter[str] = collections.Counter()
        self._inspect_s_max = 0.0
        self._carriage_pub = self.create_publisher(CarriageInspection, CARRIAGE_TOPIC,
                                                   VEHICLE_QOS)
        self._markers_pub = self.create_publisher(MarkerArray, MARKERS_TOPIC, 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_subscription(VehicleModel, MODELS_TOPIC, self._on_model, VEHICLE_QOS)
        self.create_timer(float(param('status_period_s').value), self._publish_diagnostics)
        self.get_logger().info(f'limits: {", ".join(p.name for p in self._profiles)} from '
                               f'{limits}, margin {self._margin_m} m')

    def _on_model(self, msg: VehicleModel) -> None:
        self.models += 1
        track_id = int(msg.track_id)
        started = time.perf_counter()
        try:
            model = model_of(msg)
            near = near_side(model.lateral_offset_m - self._sensor_y_m, model.direction)
            measurement = inspect_carriage(model.points, self._config, near=near,
                                           motion_residual_m=model.motion_residual_m)
            corner = point_at_pass_time(
                measurement.rear_corner, frame_stamps_ns=model.frame_stamps_ns,
                frame_poses=model.frame_poses, pass_time_ns=model.pass_time_ns)
            alarms = [a for p in self._profiles
                      for a in oversize_alarms(measurement, p, self._margin_m)]
        except InspectionError as error:
            self.no_carriage += 1
            self.get_logger().info(f'track {track_id}: no carriage measured: {error}')
            return
        except (CoreError, IngestError) as error:
            self.drops.add('malformed model')
            self.get_logger().warn(f'track {track_id}: malformed model: {error}')
            return
        except Exception:  # noqa: BLE001 - a live graph outlives one vehicle's bug
            self.drops.add('internal error')
            self.get_logger().error(f'track {track_id}: internal error:\n'
                                    f'{traceback.format_exc()}')
            return
        self._inspect_s_max = max(self._inspect_s_max, time.perf_counter() - started)
        self._carriage_pub.publish(carriage_msg(measurement, corner, alarms, msg,
                                                self._frame_id))
        self._markers_pub.publish(MarkerArray(markers=carriage_markers(
            measurement, corner, alarms, msg, self._frame_id)))
        self.inspected += 1
        self.needs_review += measurement.needs_review
        # Vehicles over a limit, each dimension once however many profiles it breaks.
        self.alarms.update({a.dimension.removesuffix('_m') for a in alarms})
        over = '; '.join(f'{a.dimension} {a.measured:.2f} > {a.limit:.2f} ({a.profile})'
                         for a in alarms) or 'none'
        review = (f' (review: {", ".join(measurement.review_reasons)})'
                  if measurement.needs_review else '')
        self.get_logger().info(
            f'track {track_id}: carriage {measurement.length_m:.2f} x {measurement.width_m:.2f}'
            f' x {measurement.height_m:.2f} m, floor {measurement.floor_height_m:.2f} m, '
            f'{len(measurement.tie_bars_x_m)} tie bars, Hausdorff {measurement.hausdorff_m:.2f}'
            f' m{review}; oversize: {over}')
        if self._pictures_dir is not None:
            self._draw(self._pictures_dir / f'track_{track_id}.png', track_id, model.points,
                       measurement, alarms)

    def _draw(self, path: Path, track_id: int, points: npt.NDArray[np.float64],
              measurement: CarriageMeasurement, alarms: list[OversizeAlarm]) -> None:
        try:
            plot_carriage(points, measurement, path, title=carriage_title(track_id, alarms))
        except OSError as error:
            reason = str(error)
        except Exception:  # noqa: BLE001 - a picture is not worth the node, nor the next truck
            reason = f'internal error:\n{traceback.format_exc()}'
        else:
            self.pictures += 1
            return
        self.pictures_failed += 1
        self.get_logger().warn(f'track {track_id}: picture not written: {reason}')

    def _publish_diagnostics(self) -> None:
        values = {'models': self.models, 'inspected': self.inspected,
                  'no_carriage': self.no_carriage, 'needs_review': self.needs_review,
                  'models_dropped': self.drops.total,
                  'inspect_ms_max': 1e3 * self._inspect_s_max,
                  'pictures': self.pictures, 'pictures_failed': self.pictures_failed,
                  **{f'oversize_{d}': n for d, n in sorted(self.alarms.items())}}
        problems = self.drops.lines()
        if self.pictures_failed:
            problems.append(f'{self.pictures_failed} x picture not written')
        self._diag_pub.publish(diagnostics_msg(
            self.get_clock().now().to_msg(), 'lidar_fhwa/inspection', values,
            warn=bool(problems), message='; '.join(problems)))

    def drain(self, executor: SingleThreadedExecutor) -> None:
        # Reconstruction has sent its last models before this node is stopped: take those
        # still arriving, then make sure the recorder has every carriage.
        self.spin_until_quiet(executor, self._drain_s, lambda: self.models)
        self._carriage_pub.wait_for_all_acked(Duration(seconds=5))
        self._publish_diagnostics()
        drawn = ''
        if self._pictures_dir is not None:
            drawn = (f'; {self.pictures} pictures in {self._pictures_dir} '
                     f'({self.pictures_failed} not written)')
        self.get_logger().info(f'{self.inspected} carriages of {self.models} models '
                               f'({self.no_carriage} without one, {self.drops.total} dropped)'
                               f'{drawn}')


NODE_CLASS = InspectionNode


def main(args: list[str] | None = None) -> int:
    return run_node(InspectionNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
