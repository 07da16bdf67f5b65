"""The classification node over DDS: a reconstructed tractor-trailer comes out as Class 9 with
its five axles, a malformed model is a counted drop, and bad settings stop it clearly."""

from __future__ import annotations

import array
import os
import signal
from functools import partial
from pathlib import Path

import pytest
import yaml
import node_helpers
from node_helpers import assert_stops_with, flat_keys, spin_until

ROOT = Path(__file__).resolve().parents[2]
PARAMS = ROOT / 'config' / 'classification.yaml'

start_node = partial(node_helpers.start_node, 'lidar_fhwa.nodes.classification', PARAMS)


def tractor_trailer_model(track_id: int):  # noqa: ANN201 (rclpy msg)
    """A tractor and 53 ft van reconstructed from a simulated pass, as its message."""
    from lidar_fhwa.core.profile import lower_profile
    from lidar_fhwa.core.reconstruction import VehiclePass, reconstruct
    from lidar_fhwa.io import rclpy_message_types
    from lidar_fhwa.nodes.convert import model_msg
    from lidar_fhwa.sim.dataset import DatasetConfig, simulate_pass

    sim = simulate_pass(DatasetConfig(), 0, 9002, 9)
    truth = sim.truth
    model = reconstruct(VehiclePass(track_id, tuple(sim.frames), (truth.direction
                                    * truth.speed_mps, 0.0), 0, truth.direction,
                                    truth.lateral_m))
    msg = model_msg(model, 'vehicle', rclpy_message_types(), profile=lower_profile(model.points))
    return msg, truth


def test_a_model_becomes_its_class_and_axles_and_a_malformed_one_is_a_counted_drop(
        ros, graph_env) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from lidar_fhwa_msgs.msg import VehicleClassification, VehicleModel
    from visualization_msgs.msg import MarkerArray

    from lidar_fhwa.nodes.base import CLASSES_TOPIC, MARKERS_TOPIC, MODELS_TOPIC, VEHICLE_QOS

    good, truth = tractor_trailer_model(track_id=4)
    broken, _ = tractor_trailer_model(track_id=5)
    broken.cloud.data = array.array('B', bytes(broken.cloud.data)[:64])
    classes: list = []
    labels: list = []
    status: list = []
    ros.create_subscription(VehicleClassification, CLASSES_TOPIC, classes.append, VEHICLE_QOS)
    ros.create_subscription(MarkerArray, MARKERS_TOPIC, lambda msg: labels.extend(
        m for m in msg.markers if m.ns == 'class'), 10)
    ros.create_subscription(DiagnosticArray, '/diagnostics', lambda msg: status.extend(
        s for s in msg.status if s.name == 'lidar_fhwa/classification'), 10)
    pub = ros.create_publisher(VehicleModel, MODELS_TOPIC, VEHICLE_QOS)
    node = start_node(graph_env, 'status_period_s:=0.2', 'model_path:=""')  # the rules alone
    try:
        assert spin_until(ros, lambda: pub.get_subscription_count() > 0, 30), 'no subscriber'
        pub.publish(broken)
        pub.publish(good)
        spin_until(ros, lambda: classes and labels and status
                   and status[-1].message == '1 x malformed model'
                   and any(v.key == 'classified' and v.value == '1'
                           for v in status[-1].values), 30)
        assert node.poll() is None, 'classification died'
    finally:
        os.killpg(node.pid, signal.SIGINT)
        out, _ = node.communicate(timeout=30)
    assert [c.track_id for c in classes] == [4], out
    result = classes[0]
    assert (result.fhwa_class, result.method, result.axle_count) == (9, 'rules', 5), out
    assert list(result.axle_spacings) == pytest.approx(truth.axle_spacings_m, abs=0.15)
    assert len(result.axle_positions) == len(result.dual_tires) == 5
    assert result.class_scores[8] == 1.0 and sum(result.class_scores) == 1.0
    assert result.length == pytest.approx(good.length) and result.direction == truth.direction
    assert result.speed == pytest.approx(truth.speed_mps, rel=0.05)
    assert result.pass_time == good.pass_time and result.header.frame_id == 'vehicle'
    assert labels[0].text.startswith('4: class 9, 5 axles') and labels[0].id == 4
    values = {v.key: v.value for v in status[-1].values}
    assert values['classified'] == '1' and values['models_dropped'] == '1', values
    assert values['by_rules'] == '1' and 'DNN: none' in out
    assert 'track 5: malformed model' in out
    assert node.returncode == 0, out


def classify_over_dds(ros, graph_env, model, *params: str) -> tuple[list, str]:  # noqa: ANN001
    """One model through a classification node of ``params``: its classes, and its log."""
    from lidar_fhwa_msgs.msg import VehicleClassification, VehicleModel

    from lidar_fhwa.nodes.base import CLASSES_TOPIC, MODELS_TOPIC, VEHICLE_QOS

    classes: list = []
    ros.create_subscription(VehicleClassification, CLASSES_TOPIC, classes.append, VEHICLE_QOS)
    pub = ros.create_publisher(VehicleModel, MODELS_TOPIC, VEHICLE_QOS)
    node = start_node(graph_env, *params)
    try:
        assert spin_until(ros, lambda: pub.get_subscription_count() > 0, 30), 'no subscriber'
        pub.publish(model)
        spin_until(ros, lambda: bool(classes), 30)
    finally:
        os.killpg(node.pid, signal.SIGINT)
        out, _ = node.communicate(timeout=30)
    return classes, out


def test_the_shipped_dnn_and_the_rules_agree_on_a_tractor_trailer(ros, graph_env) -> None:
    good, _ = tractor_trailer_model(track_id=6)
    classes, out = classify_over_dds(ros, graph_env, good)
    assert 'DNN: ' in out and 'fhwa_bagging.safetensors (lower_profile_size_axles/1)' in out
    assert [(c.fhwa_class, c.method) for c in classes] == [(9, 'fused')], out
    assert max(classes[0].class_scores) == classes[0].class_scores[8] >= 0.6
    assert sum(classes[0].class_scores) == pytest.approx(1.0, abs=1e-4)


def test_the_dnn_overrides_the_rules_where_it_is_sure(ros, graph_env, tmp_path: Path) -> None:
    """A classifier taught that this very vehicle is Class 14 (five axles, as read) says so, and
    is believed."""
    import numpy as np

    from lidar_fhwa.core.bagging import BaggingConfig, train_bagging
    from lidar_fhwa.core.classification import classify_by_rules
    from lidar_fhwa.core.class_rules import load_rule_table
    from lidar_fhwa.core.features import EXTENDED_FEATURES, vehicle_features
    from lidar_fhwa.nodes.convert import model_of

    good, _ = tractor_trailer_model(track_id=7)
    axles = classify_by_rules(model_of(good), load_rule_table(
        ROOT / 'config' / 'class_rules.yaml')).axles
    mine = vehicle_features(np.array(good.lower_profile), axles.spacings_m,
                            axle_count=axles.count, length_m=good.length, width_m=good.width,
                            height_m=good.height, feature_set=EXTENDED_FEATURES)
    rng = np.random.default_rng(0)
    others = mine + rng.normal(0, 1.0, (20, len(mine))).astype(np.float32)
    near = mine + rng.normal(0, 0.01, (20, len(mine))).astype(np.float32)
    bag = train_bagging(np.concatenate([near, others]), [14] * 20 + [5] * 20,
                        feature_set=EXTENDED_FEATURES,
                        config=BaggingConfig(members=2, hidden_units=32, epochs=40), seed=0)
    path = tmp_path / 'taught.safetensors'
    bag.save(path)
    classes, out = classify_over_dds(ros, graph_env, good, f'model_path:={path}',
                                     'min_dnn_score:=0.6')
    assert [(c.fhwa_class, c.method, c.axle_count) for c in classes] == [(14, 'dnn', 5)], out
    assert 'class 14 by dnn (rule: tractor and tandem semitrailer)' in out


@pytest.mark.parametrize(('params', 'message'), [
    (['axles.bin_m:=0.0'], 'AxleConfig.bin_m is out of range: 0.0'),
    (['model_path:=/nonexistent/bag.safetensors'], 'cannot read the classifier'),
    (['rules_path:=/nonexistent/rules.yaml'], 'cannot read the class rule table'),
    (['drain_s:=11.0'], 'drain_s must be within 0..10 s, got 11.0'),
])
def test_bad_parameter_values_stop_the_node_with_a_clear_message(
        graph_env, params: list[str], message: str) -> None:
    assert_stops_with(start_node(graph_env, *params), message)


def test_a_states_own_rule_table_is_checked_rule_by_rule(graph_env, tmp_path: Path) -> None:
    bad = tmp_path / 'state_rules.yaml'
    bad.write_text('rules: [{class: 9, name: five axles, axles: 5, gaps: [1, 2]}]\n')
    node = start_node(graph_env, f'rules_path:={bad}')
    out, _ = node.communicate(timeout=30)
    assert node.returncode == 2, out
    assert f"{bad}: rule 1 (five axles): unknown fields ['gaps']" in out



def test_every_setting_of_the_parameter_file_is_a_parameter_of_the_node(ros) -> None:
    from lidar_fhwa.core.classification import ClassificationConfig
    from lidar_fhwa.nodes.classification import ClassificationNode

    node = ClassificationNode(cli_args=['--ros-args', '--params-file', str(PARAMS)])
    try:
        settings = flat_keys(yaml.safe_load(PARAMS.read_text())['/**']['ros__parameters'])
        assert [k for k in settings if not node.has_parameter(k)] == []
        assert node._config == ClassificationConfig()  # the file states the core's defaults
    finally:
        node.destroy_node()
