"""classification: a vehicle model in, its FHWA-CA class, axle count and spacings out.

The axles are read from the model's wheels; the class comes from the rule table
(``rules_path``, default ``config/class_rules.yaml``, which a state can replace with its
own), fused with the bagging DNN (``model_path``, default the shipped
``models/fhwa_bagging.safetensors``; "" for the rules alone) as `core.classification.fuse`
says. Each class also goes to the markers as a label above where the vehicle crossed road
x = 0.
"""

from __future__ import annotations

import collections
import time
import traceback
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from lidar_fhwa_msgs.msg import VehicleClassification, VehicleModel
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from visualization_msgs.msg import MarkerArray

from lidar_fhwa.core.class_rules import load_rule_table
from lidar_fhwa.core.bagging import BaggingClassifier
from lidar_fhwa.core.classification import ClassificationConfig, classify
from lidar_fhwa.core.errors import CoreError
from lidar_fhwa.core.ingest import DropCounter
from lidar_fhwa.io import IngestError
from lidar_fhwa.nodes.base import (
    CLASSES_TOPIC,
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
    class_label_marker,
    classification_msg,
    diagnostics_msg,
    model_of,
)

SHIPPED_RULES = Path('config') / 'class_rules.yaml'
SHIPPED_MODEL = Path('models') / 'fhwa_bagging.safetensors'


class ClassificationNode(StageNode):
    def __init__(self, **node_kwargs: object) -> None:
        super().__init__('classification', **node_kwargs)
        self.declare_parameter('rules_path', '')
        self.declare_parameter('model_path', 'shipped')
        self.declare_parameter('frame_id', 'road')
        self.declare_parameter('status_period_s', 1.0)
        try:
            self._config = declare_config(self, ClassificationConfig())
            rules = str(self.get_parameter('rules_path').value) or shipped(SHIPPED_RULES)
            self._table = load_rule_table(rules)
            model = str(self.get_parameter('model_path').value)
            if model == 'shipped':
                model = str(shipped(SHIPPED_MODEL))
            self._classifier = BaggingClassifier.load(model) if model else None
        except (CoreError, ValueError, TypeError) as error:
            raise ParameterValueError(str(error)) from error
        self._frame_id = str(self.get_parameter('frame_id').value)
        self._drain_s = self.declare_drain_s()
        self.drops = DropCounter()
        self.models = 0
        self.classified = 0
        self.unknown = 0
        self._classify_s_max = 0.0
        self._classes_pub = self.create_publisher(VehicleClassification, CLASSES_TOPIC,
                                                  VEHICLE_QOS)
        self._markers_pub = self.create_publisher(MarkerArray, MARKERS_TOPIC, 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_subscription(VehicleModel, MODELS_TOPIC, self._on_model, VEHICLE_QOS)
        self.create_timer(float(self.get_parameter('status_period_s').value),
                          self._publish_diagnostics)
        self.methods: collections.Counter[str] = collections.Counter()  # by what decided
        self.get_logger().info(
            f'rules: {len(self._table.rules)} from {rules}; DNN: '
            f'{f"{model} ({self._classifier.feature_set})" if self._classifier else "none"}')

    def _on_model(self, msg: VehicleModel) -> None:
        self.models += 1
        track_id = int(msg.track_id)
        started = time.perf_counter()
        try:
            result = classify(model_of(msg), msg.lower_profile, self._table, self._classifier,
                              self._config)
        except (CoreError, IngestError) as error:
            self.drops.add('malformed model')
            self.get_logger().warn(f'track {track_id}: malformed model: {error}')
            return
        except Exception:  # noqa: BLE001 - a live graph outlives one vehicle's bug
            self.drops.add('internal error')
            self.get_logger().error(f'track {track_id}: internal error:\n'
                                    f'{traceback.format_exc()}')
            return
        self._classify_s_max = max(self._classify_s_max, time.perf_counter() - started)
        self._classes_pub.publish(classification_msg(result, msg))
        self._markers_pub.publish(MarkerArray(
            markers=[class_label_marker(result, msg, self._frame_id)]))
        self.classified += 1
        self.unknown += result.fhwa_class == 0
        self.methods[result.method] += 1
        self.get_logger().info(
            f'track {track_id}: class {result.fhwa_class or "unknown"} by {result.method} '
            f'(rule: {result.rule or "none matched"}), {result.axles.count} axles '
            f'{[round(s, 2) for s in result.axles.spacings_m]} m')

    def _publish_diagnostics(self) -> None:
        values = {'models': self.models, 'classified': self.classified,
                  'unknown_class': self.unknown, 'models_dropped': self.drops.total,
                  'classify_ms_max': round(1e3 * self._classify_s_max, 1),
                  **{f'by_{method}': n for method, n in self.methods.items()}}
        self._diag_pub.publish(diagnostics_msg(
            self.get_clock().now().to_msg(), 'lidar_fhwa/classification', values,
            warn=bool(self.drops.total), message='; '.join(self.drops.lines())))

    def drain(self, executor: SingleThreadedExecutor) -> None:
        # Reconstruction has sent its last models before this node is stopped: take those
        # still arriving, then make sure the recorder has every class.
        self.spin_until_quiet(executor, self._drain_s, lambda: self.models)
        self._classes_pub.wait_for_all_acked(Duration(seconds=5))
        self._publish_diagnostics()
        self.get_logger().info(f'{self.classified} classified of {self.models} models '
                               f'({self.unknown} of unknown class, {self.drops.total} dropped)')


NODE_CLASS = ClassificationNode


def main(args: list[str] | None = None) -> int:
    return run_node(ClassificationNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
