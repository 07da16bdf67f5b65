"""The class rule table: axle groups and gaps to FHWA-CA classes, and a state's own table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lidar_fhwa.core.axles import Axles
from lidar_fhwa.core.class_rules import (
    RuleTable,
    VehicleMeasures,
    axle_groups,
    load_rule_table,
)
from lidar_fhwa.core.classification import (
    CLASS_UNKNOWN,
    ClassificationConfig,
    VehicleClass,
    classify_by_rules,
    fuse,
)
from lidar_fhwa.core.errors import RuleTableError
from lidar_fhwa.core.reconstruction import VehicleModel

ROOT = Path(__file__).resolve().parents[2]
TABLE = load_rule_table(ROOT / 'config' / 'class_rules.yaml')


def measures(spacings: list[float], length: float, height: float, *, width: float = 2.6,
             lead_height: float | None = None) -> VehicleMeasures:
    positions = np.concatenate([[0.0], -np.cumsum(spacings)]) if spacings else np.zeros(0)
    axles = Axles(tuple(positions), (False,) * len(positions))
    return VehicleMeasures(axles, length, width, height,
                           height if lead_height is None else lead_height)


def test_spacings_within_the_tandem_limit_join_into_groups() -> None:
    assert axle_groups([3.4, 1.3, 9.4, 1.3]) == ((1, 2, 2), (3.4, 9.4))
    assert axle_groups([4.4, 1.45, 4.1, 4.4]) == ((1, 2, 1, 1), (4.4, 4.1, 4.4))
    # 96 in is still a tandem; 97 in is not.
    assert axle_groups([2.44]) == ((2,), ())
    assert axle_groups([2.47]) == ((1, 1), (2.47,))
    assert axle_groups([]) == ((), ())


@pytest.mark.parametrize(('spacings', 'length', 'height', 'kwargs', 'fhwa_class'), [
    ([1.55], 2.4, 1.7, {'width': 0.7}, 1),                  # motorcycle
    ([2.8], 4.8, 1.45, {'width': 1.8}, 2),                  # sedan
    ([2.9], 5.0, 1.8, {'width': 2.0}, 3),                   # SUV
    ([3.7], 5.9, 2.3, {'width': 2.1}, 3),                   # van
    ([2.5, 4.3, 0.9], 10.0, 1.5, {'width': 1.9}, 2),        # car and 2-axle trailer
    ([6.4], 12.1, 3.2, {}, 4),                              # transit bus
    ([4.1], 6.7, 3.7, {}, 5),                               # box truck
    ([4.4, 1.4], 8.3, 3.0, {}, 6),                          # dump truck
    ([4.1, 1.5, 1.3], 9.2, 3.0, {}, 7),                     # dump truck with a pusher
    ([1.8, 3.45, 1.45], 8.8, 3.5, {}, 7),                   # twin-steer mixer
    ([3.8, 6.0], 12.3, 4.1, {}, 8),                         # 2-axle tractor, pup
    ([3.4, 1.4, 6.6], 13.9, 4.1, {}, 8),                    # 3-axle tractor, single axle
    ([4.7, 1.3, 9.4, 1.35], 21.4, 3.8, {}, 9),              # tractor and 53 ft van
    ([4.9, 1.4, 8.4, 1.25, 1.25], 21.5, 3.9, {}, 10),       # tri-axle trailer
    ([3.9, 6.0, 3.4, 6.4], 22.4, 4.0, {}, 11),              # 28 ft doubles
    ([3.2, 1.4, 5.5, 3.2, 5.9], 22.1, 4.1, {}, 12),         # doubles, tandem tractor
    ([4.0, 6.3, 3.2, 6.5, 3.2, 6.5], 32.1, 4.0, {}, 13),    # triples
    ([4.4, 1.45, 4.1, 4.4], 16.8, 3.0, {}, 14),             # truck and full trailer
])
def test_each_class_is_read_from_its_axles_and_size(
        spacings: list[float], length: float, height: float, kwargs: dict,
        fhwa_class: int) -> None:
    rule = TABLE.classify(measures(spacings, length, height, **kwargs))
    assert rule is not None and rule.fhwa_class == fhwa_class, rule


def test_a_tractor_trailer_whose_steer_axle_showed_no_wheel_is_still_class_9() -> None:
    # Its drive and trailer tandems read, the steer axle not: two tandems 8 m apart on a 19 m
    # vehicle (a reefer of seed 12, a tanker and a container chassis of seed 14 went out as
    # Class 8). A twin-steer unit has its two tandems closer, on a shorter body.
    rule = TABLE.classify(measures([1.5, 7.9, 1.3], 19.0, 4.0))
    assert rule is not None and rule.fhwa_class == 9 and 'steer axle unread' in rule.name
    assert TABLE.classify(measures([1.8, 3.45, 1.45], 8.8, 3.5)).fhwa_class == 7


def test_doubles_whose_steer_axle_showed_no_wheel_are_still_class_11() -> None:
    # Two 28 ft doubles of seed 17, their steer axles unread: the drive, semitrailer, dolly
    # and pup axles 5.9, 3.6 and 6.0 m apart on 22 m. The DNN, sure of Class 11 (1.00), was
    # overruled for the four axles read (Class 11 has five), and the node said Class 8.
    rule = TABLE.classify(measures([5.86, 3.64, 6.03], 22.0, 4.0))
    assert rule is not None and rule.fhwa_class == 11 and 'steer axle unread' in rule.name


def test_a_light_car_towing_is_class_2_even_behind_a_tall_trailer() -> None:
    towing = measures([2.7, 3.9], 9.5, 2.6, width=2.0, lead_height=1.5)
    assert TABLE.classify(towing).fhwa_class == 2


def test_a_car_towing_with_an_axle_misread_is_no_truck() -> None:
    # A car and tandem trailer, five axles read (one 0.9 m behind the car's rear axle): the
    # groups of a tractor and tandem semitrailer, but a car's height ahead of the second
    # axle, where a tractor's cab stands 2.9-4.1 m tall (seeds 11-16); seed 15 read one as
    # Class 9. Nor is a 1.5 m tall car, its trailer's axle unread, a 6-tyre truck (seed 16).
    towing = measures([2.86, 0.92, 3.36, 0.81], 10.3, 1.86, width=1.85, lead_height=1.49)
    assert TABLE.classify(towing) is None
    assert TABLE.classify(measures([3.9], 9.3, 1.5, width=1.9)) is None
    assert TABLE.classify(measures([4.7, 1.3, 9.4, 1.35], 21.4, 3.8, lead_height=3.5)
                          ).fhwa_class == 9


def test_a_vehicle_no_rule_fits_has_no_class() -> None:
    assert TABLE.classify(measures([], 4.5, 1.5)) is None  # no axles seen
    assert TABLE.classify(measures([1.2, 1.2, 1.2, 1.2], 6.0, 3.0)) is None


def test_the_first_matching_rule_wins_and_a_state_may_bring_its_own() -> None:
    table = RuleTable.from_mapping({'tandem_max_m': 2.0, 'rules': [
        {'class': 5, 'name': 'short', 'axles': 2, 'length_m': [0, 8]},
        {'class': 3, 'name': 'any two', 'axles': 2},
    ]})
    assert table.classify(measures([4.0], 6.0, 3.0)).name == 'short'
    assert table.classify(measures([4.0], 9.0, 3.0)).name == 'any two'
    assert axle_groups([2.2], table.tandem_max_m) == ((1, 1), (2.2,))


def box_side() -> np.ndarray:
    """The near side of an 8 m box body, from 1.1 m up to 3.6 m."""
    x, z = np.meshgrid(np.arange(-4.0, 4.0, 0.05), np.arange(1.1, 3.6, 0.05))
    return np.stack([x.ravel(), np.full(x.size, -1.25), z.ravel()], axis=1)


def box_truck_model(points: np.ndarray) -> VehicleModel:
    """A model of a box truck's size, of ``points``."""
    return VehicleModel(
        track_id=3, points=points, point_frames=np.zeros(len(points), np.int32),
        frame_stamps_ns=np.zeros(1, np.int64), frame_poses=np.eye(4)[None],
        frames_dropped=0, edge_fitness=np.zeros(0), edge_rmse=np.zeros(0), length_m=8.0,
        width_m=2.5, height_m=3.6, velocity_mps=(10.0, 0.0), pass_time_ns=0, direction=1,
        lateral_offset_m=6.0)


def test_the_rules_classify_a_model_through_its_axles() -> None:
    # A box truck: a body from 1.1 m up, its two wheels touching the road 5 m apart.
    body = box_side()
    r, a = np.meshgrid(np.linspace(0, 0.5, 12), np.linspace(0, 2 * np.pi, 90))
    wheels = [np.stack([c + (r * np.cos(a)).ravel(), np.full(r.size, -1.25),
                        0.5 + (r * np.sin(a)).ravel()], axis=1) for c in (3.0, -2.0)]
    points = np.concatenate([body, *wheels])
    model = box_truck_model(points)
    result = classify_by_rules(model, TABLE)
    assert (result.fhwa_class, result.method, result.axles.count) == (5, 'rules', 2)
    assert result.class_scores[4] == 1.0 and sum(result.class_scores) == 1.0
    np.testing.assert_allclose(result.axles.spacings_m, [5.0], atol=0.05)
    floating = VehicleModel(**{**model.__dict__, 'points': body})
    unknown = classify_by_rules(floating, TABLE)
    assert unknown.fhwa_class == CLASS_UNKNOWN and sum(unknown.class_scores) == 0.0
    assert unknown.rule == ''


@pytest.mark.parametrize(('data', 'message'), [
    ({'rules': [{'class': 15}]}, r'rule 1 \(unnamed\): class must be 1..14, got 15'),
    ({'rules': [{'class': 2, 'name': 'car', 'wheels': 4}]}, r"unknown fields \['wheels'\]"),
    ({'rules': [{'class': 2, 'length_m': [6, 4]}]}, 'min 6.0 is above max 4.0'),
    ({'rules': [{'class': 2, 'groups': [1, 0]}]}, 'groups must be a list of group sizes'),
    ({'rules': [{'class': 2, 'spacings_m': [2.0]}]}, r'spacings_m\[0\] must be \[min, max\]'),
    ({'rules': [{'class': 2, 'height_m': ['low', 2]}]}, 'must be a number'),
    ({'rules': []}, 'no rules'),
    ({'rules': [{'class': 2}], 'tandem': 2.4}, r"unknown keys in the rule table: \['tandem'\]"),
    ({'rules': [{'class': 2}], 'tandem_max_m': 0}, 'tandem_max_m must be > 0'),
    ([1, 2], 'a mapping with a list under "rules"'),
])
def test_a_malformed_table_is_refused_naming_the_rule(data: object, message: str) -> None:
    with pytest.raises(RuleTableError, match=message):
        RuleTable.from_mapping(data)


def test_an_unreadable_table_file_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(RuleTableError, match='cannot read the class rule table'):
        load_rule_table(tmp_path / 'missing.yaml')
    broken = tmp_path / 'broken.yaml'
    broken.write_text('rules: [{class: 2\n')
    with pytest.raises(RuleTableError, match='cannot read the class rule table'):
        load_rule_table(broken)
    wrong = tmp_path / 'wrong.yaml'
    wrong.write_text('rules: [{class: 0}]\n')
    with pytest.raises(RuleTableError, match=f'{wrong}: rule 1'):
        load_rule_table(wrong)


def rules_result(fhwa_class: int) -> VehicleClass:
    scores = [0.0] * 14
    if fhwa_class:
        scores[fhwa_class - 1] = 1.0
    return VehicleClass(fhwa_class, tuple(scores), 'rules', 'a rule' if fhwa_class else '',
                        Axles((0.0, -5.0), (False, False)))


@pytest.mark.parametrize(('rules', 'scores', 'outside', 'expected'), [
    (5, [0.1, 0.9], False, (4, 'dnn')),      # sure and in its domain: the DNN decides
    (4, [0.1, 0.9], False, (4, 'fused')),    # ... and agrees with the rules
    (5, [0.45, 0.55], False, (5, 'rules')),  # unsure: the rules decide
    (5, [0.0, 1.0], True, (5, 'rules')),     # outside what it was trained on: the rules
    (0, [0.45, 0.55], False, (4, 'dnn')),    # no rule matched: the DNN, however unsure
])
def test_the_dnn_decides_where_it_is_sure_and_in_its_domain(
        rules: int, scores: list[float], outside: bool, expected: tuple[int, str]) -> None:
    bus_sized = measures([5.0], 11.0, 3.2)  # a 2-axle bus or a 6-tyre single unit
    fused = fuse(rules_result(rules), bus_sized, scores, (5, 4), outside, TABLE,
                 ClassificationConfig())
    assert (fused.fhwa_class, fused.method) == expected
    assert sum(fused.class_scores) == pytest.approx(1.0)
    if expected[1] != 'rules':
        assert fused.class_scores[3] == scores[1] and fused.class_scores[4] == scores[0]


def test_the_dnn_is_overruled_where_its_class_cannot_have_the_axles_read() -> None:
    # A tractor and tandem semitrailer with its five axles read: the DNN, sure of Class 10
    # (six or more axles), is overruled; sure of Class 9, it agrees.
    tractor = measures([5.5, 1.3, 9.2, 1.3], 20.0, 4.0)
    by_rules = VehicleClass(9, (0.0,) * 14, 'rules', 'tractor and tandem semitrailer',
                            tractor.axles)
    assert TABLE.allows(9, tractor) and not TABLE.allows(10, tractor)
    overruled = fuse(by_rules, tractor, [0.05, 0.95], (9, 10), False, TABLE,
                     ClassificationConfig())
    assert (overruled.fhwa_class, overruled.method) == (9, 'rules')
    agreed = fuse(by_rules, tractor, [0.95, 0.05], (9, 10), False, TABLE,
                  ClassificationConfig())
    assert (agreed.fhwa_class, agreed.method) == (9, 'fused')
    # With no axles read, the axles contradict nothing: the size rule's class is overruled.
    car = measures([], 4.5, 1.5, width=1.8)
    unread = VehicleClass(2, (0.0,) * 14, 'rules', 'car by size (axles unread)', car.axles)
    assert fuse(unread, car, [0.05, 0.95], (2, 3), False, TABLE,
                ClassificationConfig()).fhwa_class == 3


def test_the_dnn_is_overruled_where_its_class_cannot_have_the_size_measured() -> None:
    # A far-lane dump truck, its three axles read: the DNN was sure of a motorcycle (0.99,
    # through the graph). No motorcycle rule allows an 8 m, 2.6 m wide vehicle with three
    # axles; the rules' 3-axle single unit stands. Three axles read on a sedan, as long as
    # a car: the DNN's Class 2 needs no rule with three axles (the car-by-size one).
    truck = measures([4.2, 1.4], 8.0, 3.0)
    by_rules = VehicleClass(6, (0.0,) * 14, 'rules', '3-axle single unit', truck.axles)
    assert not TABLE.allows(1, truck) and TABLE.allows(6, truck)
    fused = fuse(by_rules, truck, [0.99, 0.01], (1, 6), False, TABLE, ClassificationConfig())
    assert (fused.fhwa_class, fused.method) == (6, 'rules')
    assert TABLE.allows(2, measures([0.8, 2.0], 4.3, 1.3, width=1.9))
    assert TABLE.allows(1, measures([], 2.2, 1.2, width=0.8))


def test_the_dnn_is_overruled_where_its_class_cannot_have_the_height_measured() -> None:
    # An SUV, 1.8 m tall, its two axles read: the DNN was sure of a car (0.96, 560 simulated
    # passes); no car rule allows that height, and the rules' Class 3 stands.
    suv = measures([2.8], 4.9, 1.8, width=1.9)
    by_rules = VehicleClass(3, (0.0,) * 14, 'rules', 'pickup, van or SUV', suv.axles)
    assert not TABLE.allows(2, suv) and TABLE.allows(3, suv)
    fused = fuse(by_rules, suv, [0.96, 0.04], (2, 3), False, TABLE, ClassificationConfig())
    assert (fused.fhwa_class, fused.method) == (3, 'rules')


def test_the_dnn_is_overruled_where_its_class_cannot_have_the_lead_vehicles_height() -> None:
    # A pickup and trailer, three axles read: the DNN was sure of a car (seeds 11 and 14);
    # no car rule allows a vehicle 2.1 m tall ahead of its second axle. With under two axles
    # read, that height is the whole model's (a car's trailer, heavy occlusion seed 0), and
    # is not tested.
    towing = measures([3.6, 4.4], 10.6, 2.2, width=2.1, lead_height=2.1)
    by_rules = VehicleClass(3, (0.0,) * 14, 'rules', 'light truck with 1-axle trailer',
                            towing.axles)
    assert TABLE.classify(towing).fhwa_class == 3 and not TABLE.allows(2, towing)
    fused = fuse(by_rules, towing, [0.95, 0.05], (2, 3), False, TABLE, ClassificationConfig())
    assert (fused.fhwa_class, fused.method) == (3, 'rules')
    assert TABLE.allows(2, measures([], 8.7, 2.6, width=1.8))


def test_a_school_bus_shorter_than_the_bus_rule_is_the_dnns_bus() -> None:
    # A 10.0 m school bus, two axles 5.4 m apart: too short for the 2-axle bus rule (from
    # 10.5 m), so the rules say a 6-tyre single unit; the DNN, sure of a bus, decides: only
    # a size above a class's rules rules the class out. A 2-axle box 3.8 m tall is no bus.
    bus = measures([5.4], 10.0, 3.1, width=2.4)
    by_rules = VehicleClass(5, (0.0,) * 14, 'rules', '2-axle 6-tyre single unit', bus.axles)
    assert TABLE.classify(bus).fhwa_class == 5 and TABLE.allows(4, bus)
    fused = fuse(by_rules, bus, [0.02, 0.98], (5, 4), False, TABLE, ClassificationConfig())
    assert (fused.fhwa_class, fused.method) == (4, 'dnn')
    assert not TABLE.allows(4, measures([5.4], 10.0, 3.8, width=2.5))


def test_a_length_far_short_of_a_class_rules_it_out() -> None:
    # A 10.6 m car and trailer with seven axles misread (heavy occlusion, seed 1): with no
    # lower ends the DNN's faint Class 13 score made it a multi-trailer, which starts at 20 m.
    misread = measures([0.7, 1.6, 0.9, 1.5, 2.4, 1.4], 10.6, 1.4, width=2.1)
    assert not TABLE.allows(13, misread)
    # A roof or a far side unseen: any height or width short of a rule still allows it.
    assert TABLE.allows(4, measures([7.8, 1.5], 13.9, 3.0))
    assert TABLE.allows(2, measures([], 4.5, 1.4, width=0.9))


def test_with_no_rule_matched_the_dnn_picks_among_the_classes_that_allow_the_vehicle() -> None:
    # A truncated 17 m truck, four axles read in no pattern a rule knows: the DNN's Class 2
    # allows no such vehicle, its second choice (Class 8) does; where none allows it, the
    # DNN's best however unsure.
    truck = measures([3.7, 6.0, 3.6], 17.0, 4.0)
    unmatched = VehicleClass(CLASS_UNKNOWN, (0.0,) * 14, 'rules', '', truck.axles)
    assert TABLE.classify(truck) is None and TABLE.allows(8, truck)
    fused = fuse(unmatched, truck, [0.6, 0.3, 0.1], (2, 8, 9), False, TABLE,
                 ClassificationConfig())
    assert (fused.fhwa_class, fused.method) == (8, 'dnn')
    assert fused.class_scores[1] == 0.6 and fused.class_scores[7] == 0.3
    wide = measures([3.7, 6.0, 3.6], 50.0, 4.0, width=9.0)
    assert fuse(unmatched, wide, [0.6, 0.4], (2, 9), False, TABLE,
                ClassificationConfig()).fhwa_class == 2


def test_a_model_without_a_lower_profile_is_classified_by_the_rules_alone() -> None:
    from lidar_fhwa.core.bagging import BaggingConfig, train_bagging
    from lidar_fhwa.core.classification import classify
    from lidar_fhwa.core.features import EXTENDED_FEATURES

    rng = np.random.default_rng(0)
    bag = train_bagging(rng.normal(size=(20, 212)), [3] * 10 + [4] * 10,
                        feature_set=EXTENDED_FEATURES,
                        config=BaggingConfig(members=1, hidden_units=8, epochs=2), seed=0)
    model = box_truck_model(box_side())
    for profile in (None, []):
        result = classify(model, profile, TABLE, bag)
        assert (result.method, result.fhwa_class) == ('rules', CLASS_UNKNOWN)
    with_profile = classify(model, np.zeros(200), TABLE, bag)
    assert with_profile.method == 'dnn' and with_profile.fhwa_class in (3, 4)
