"""recorder: every per-vehicle result, written durably as it arrives, and the run's report.

Each vehicle model's points also go beside the report, ``<report stem>.models/track_<id>.pcd``
(fields x y z frame, vehicle frame), for ``lidar-fhwa view``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from lidar_fhwa_msgs.msg import (
    CarriageInspection,
    StreamStatus,
    VehicleClassification,
    VehicleModel,
    VehicleObservation,
)
from rclpy.executors import SingleThreadedExecutor

from lidar_fhwa.eval.report import RecordLog, build_report, read_records, write_report
from lidar_fhwa.io import IngestError
from lidar_fhwa.io.model_points import write_model_pcd
from lidar_fhwa.nodes.base import (
    CARRIAGE_TOPIC,
    CLASSES_TOPIC,
    MODELS_TOPIC,
    STATUS_QOS,
    VEHICLE_QOS,
    ParameterValueError,
    StageNode,
    run_node,
)
from lidar_fhwa.nodes.convert import model_of
from lidar_fhwa.nodes.records import (
    carriage_record,
    classification_record,
    model_record,
    observation_record,
    stream_record,
)

VEHICLE_TOPICS = (
    ('/lidar_fhwa/observations', VehicleObservation, observation_record),
    (MODELS_TOPIC, VehicleModel, model_record),
    (CLASSES_TOPIC, VehicleClassification, classification_record),
    (CARRIAGE_TOPIC, CarriageInspection, carriage_record),
)


class RecorderNode(StageNode):
    def __init__(self, **node_kwargs: object) -> None:
        super().__init__('recorder', **node_kwargs)
        self.declare_parameter('records_path', 'out/records.jsonl')
        self.declare_parameter('report_path', 'out/report.json')
        records = str(self.get_parameter('records_path').value)
        report = str(self.get_parameter('report_path').value)
        if not records or not report:
            raise ParameterValueError('records_path and report_path must be non-empty')
        self._drain_s = self.declare_drain_s(60.0)
        self._report_path = Path(report)
        self._models_dir = self._report_path.with_suffix('.models')
        # A restarted recorder keeps what it had: the records on disk, and re-sent samples
        # of transient-local topics are recognised as seen.
        self._seen = {self._key(r) for r in read_records(Path(records))}
        self._log = RecordLog(Path(records))
        self._stream: dict[str, Any] | None = None
        self.create_subscription(StreamStatus, '/lidar_fhwa/ingest/status', self._on_status,
                                 STATUS_QOS)
        for topic, msg_type, convert in VEHICLE_TOPICS:
            callback = (self._on_model if msg_type is VehicleModel
                        else lambda msg, c=convert: self._record(c(msg)))
            self.create_subscription(msg_type, topic, callback, VEHICLE_QOS)
        self.get_logger().info(f'recording to {records}, report to {report}')

    @staticmethod
    def _key(record: dict[str, Any]) -> tuple[str, int]:
        return (record['kind'], int(record.get('track_id', -1)))

    def _record(self, record: dict[str, Any]) -> None:
        if self._key(record) in self._seen:
            return
        self._seen.add(self._key(record))
        self._log.append(record)

    def _on_model(self, msg: VehicleModel) -> None:
        record = model_record(msg)
        if self._key(record) in self._seen:
            return
        # The points before the record: a recorder killed between the two has no record of
        # the model, so after a restart the re-sent sample writes both.
        path = self._models_dir / f'track_{record["track_id"]}.pcd'
        try:
            model = model_of(msg)
            write_model_pcd(path, model.points, model.point_frames)
        except (IngestError, OSError) as error:
            # The record counts for more than the picture: keep it without the file.
            self.get_logger().error(f'model of track {record["track_id"]} not saved: {error}')
        self._record(record)

    def _on_status(self, msg: StreamStatus) -> None:
        self._stream = stream_record(msg)
        if msg.finished:
            self._log.append(self._stream)

    def drain(self, executor: SingleThreadedExecutor) -> None:
        self.spin_for(executor, self._drain_s)
        if self._stream is not None:
            self._log.append(self._stream)
        self._log.close()
        report = build_report(read_records(self._log.path), source='')
        write_report(report, self._report_path)
        self.get_logger().info(
            f'report: {len(report["vehicles"])} vehicles, {report["frames"]} frames '
            f'-> {self._report_path}')


NODE_CLASS = RecorderNode


def main(args: list[str] | None = None) -> int:
    return run_node(RecorderNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
