"""A vehicle model's FHWA-CA class, axle count and spacings.

The axles come from the model's wheels (`lidar_fhwa.core.axles`). The class comes from the
rule table (`lidar_fhwa.core.class_rules`), which needs no training and so works on day one
at a new site, and, where a trained bagging DNN is given, from both (`fuse`): the DNN sees
body shapes the axle rules cannot (a bus against a box truck, a car against a pickup), the
rules decide where the DNN is unsure or the vehicle lies outside what it was trained on.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from lidar_fhwa.core.axles import AxleConfig, Axles, detect_axles, near_side
from lidar_fhwa.core.bagging import BaggingClassifier
from lidar_fhwa.core.checks import check_ranges
from lidar_fhwa.core.class_rules import RuleTable, VehicleMeasures
from lidar_fhwa.core.features import vehicle_features
from lidar_fhwa.core.reconstruction import VehicleModel

CLASS_UNKNOWN = 0
CLASSES = 14


@dataclass(frozen=True)
class ClassificationConfig:
    """How a model is classified.

    Attributes:
        axles: How wheels are found.
        min_dnn_score: The DNN decides only when its best class scores at least this. Chosen
            on a third of the training passes held out (the bag trained on the rest): mean
            CCR 0.907 at 0.6, 0.936 at 0.8, 0.943 at 0.9 and at 0.95; the DNN is often
            sure and wrong between Classes 2, 3 and 4, where the rules are right.
        max_feature_z: ... and no size or axle feature lies further than this many training
            standard deviations from the training mean (out of its domain).

    """

    axles: AxleConfig = field(default_factory=AxleConfig)
    min_dnn_score: float = 0.9
    max_feature_z: float = 6.0

    def __post_init__(self) -> None:
        """Check the values once."""
        check_ranges(self, {'min_dnn_score': 0 <= self.min_dnn_score <= 1,
                            'max_feature_z': self.max_feature_z > 0})


@dataclass(frozen=True)
class VehicleClass:
    """One vehicle's class and axles.

    Attributes:
        fhwa_class: FHWA-CA class 1..14, or CLASS_UNKNOWN (0).
        class_scores: Score of class i + 1 at index i, summing to 1; all 0 when unknown.
        method: What decided the class: "rules", "dnn", or "fused" (both agreed).
        rule: The name of the rule that matched; "" when none did.
        axles: The axles the class was read from.

    """

    fhwa_class: int
    class_scores: tuple[float, ...]
    method: str
    rule: str
    axles: Axles


def measures_of(model: VehicleModel, axles: Axles) -> VehicleMeasures:
    """The model's size and axles, as the rules read them."""
    ahead = model.points[:, 0] > axles.positions_m[1] if axles.count >= 2 else slice(None)
    lead = model.points[ahead, 2]
    return VehicleMeasures(axles=axles, length_m=model.length_m, width_m=model.width_m,
                           height_m=model.height_m,
                           lead_height_m=float(lead.max()) if len(lead) else model.height_m)


def classify_by_rules(model: VehicleModel, table: RuleTable,
                      config: ClassificationConfig = ClassificationConfig()) -> VehicleClass:  # noqa: B008
    """The class the first matching rule gives, from the model's axles and size.

    Raises:
        AxleError: If the model's points are malformed.

    """
    axles = detect_axles(model.points, near=near_side(model.lateral_offset_m, model.direction),
                         config=config.axles)
    rule = table.classify(measures_of(model, axles))
    scores = np.zeros(CLASSES)
    if rule is not None:
        scores[rule.fhwa_class - 1] = 1.0
    return VehicleClass(fhwa_class=rule.fhwa_class if rule else CLASS_UNKNOWN,
                        class_scores=tuple(float(s) for s in scores), method='rules',
                        rule=rule.name if rule else '', axles=axles)


def fuse(by_rules: VehicleClass, measures: VehicleMeasures, dnn_scores: npt.ArrayLike,
         dnn_classes: Sequence[int], out_of_domain: bool, table: RuleTable,
         config: ClassificationConfig) -> VehicleClass:
    """The DNN's class where it is sure, in its domain and its class allows the vehicle
    measured; else the rules'.

    The classes are defined by their axles, and the axles are read from the wheels, which the
    DNN sees only through its features: where two or more were read and no rule of the DNN's
    class allows that many, the DNN is overruled (it called 5-axle tractors with their five
    axles read Class 10, 6 axles, at 0.91, on a truck-scale mix of simulated passes). So it
    is where no rule of its class allows the model's size (``ClassRule.allows``): on a sparse
    far-lane model it called an 8 m dump truck with its three axles read a motorcycle, at
    0.99, and the domain test, over the whole training set, let it; and it was sure of cars
    for SUVs taller than any car rule allows. Where the rules found no class,
    the DNN's best is taken however unsure: a class with a low score says more than none,
    and the scores go out with it. Its best, that is, among the classes that allow the
    vehicle, if it scores any of them: in four heavy-traffic replays it took four trucks,
    truncated by occlusion and their axles misread, for a car, a light truck, a bus and a
    motorcycle; the truck class they allow (Class 8) keeps them among the trucks a DOT
    counts.
    """
    scores = np.zeros(CLASSES)
    scores[np.asarray(dnn_classes, np.int64) - 1] = np.asarray(dnn_scores, np.float64)
    best = int(np.argmax(scores)) + 1
    trusted = (scores[best - 1] >= config.min_dnn_score and not out_of_domain
               and table.allows(best, measures))
    if not trusted and by_rules.fhwa_class != CLASS_UNKNOWN:
        return by_rules
    if not trusted:
        allowed = [c for c in range(1, CLASSES + 1) if scores[c - 1] > 0
                   and table.allows(c, measures)]
        best = max(allowed, key=lambda c: scores[c - 1], default=best)
    method = 'fused' if best == by_rules.fhwa_class else 'dnn'
    return VehicleClass(fhwa_class=best, class_scores=tuple(float(v) for v in scores),
                        method=method, rule=by_rules.rule, axles=by_rules.axles)


def classify(model: VehicleModel, profile: npt.ArrayLike | None, table: RuleTable,
             classifier: BaggingClassifier | None,
             config: ClassificationConfig = ClassificationConfig()) -> VehicleClass:  # noqa: B008
    """The rules' class, fused with the DNN's where a classifier is given and the model has
    a lower profile (empty or None: the rules alone).

    Raises:
        AxleError: If the model's points are malformed.
        ModelFileError: If the profile does not fit the classifier's features.

    """
    by_rules = classify_by_rules(model, table, config)
    values = None if profile is None else np.asarray(profile, np.float32)
    if classifier is None or values is None or not len(values):
        return by_rules
    axles = by_rules.axles
    features = vehicle_features(values, axles.spacings_m, axle_count=axles.count,
                                length_m=model.length_m, width_m=model.width_m,
                                height_m=model.height_m, feature_set=classifier.feature_set)
    scores = classifier.scores(features)[0]
    outside = bool(classifier.out_of_domain(features, config.max_feature_z)[0])
    return fuse(by_rules, measures_of(model, axles), scores, classifier.classes, outside,
                table, config)
