"""Score a replay report against simulator ground truth: detection, FHWA-CA classes, axles,
dimensions, speed and carriage, beside the source paper's figures.

The result is one plain dict, the content of ``score.json`` (schema ``SCHEMA``): every
figure a person reads, and the matched pairs behind them. A null field of a report is
"missing" and counted as such; it is never an error of zero. Figures that cannot be
computed (nothing to compare) are null.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .errors import ScoreInputError
from .matching import MatchGates, PassSet, match_intervals, match_passes
from .metrics import column_normalised, confusion_matrix, error_stats, row_normalised
from .stages import RecordedStages, StageScoring, score_stages
from .truth import GroundTruth, TruthCriteria, TruthVehicle

SCHEMA = 'lidar_fhwa.score/1'
FHWA_CLASSES = tuple(range(1, 15))
PAPER_CCR = {5: 0.97, 6: 0.95, 7: 0.76, 8: 0.84, 9: 0.99, 10: 0.33, 11: 0.85, 12: 0.50,
             14: 1.00}
"""Per-class CCR of the source paper (bagged DNNs on reconstructed models), as issue 6
quotes them; it merged Classes 2 and 3 and saw no Class 4 or 13."""
PAPER_MEAN_CCR = 0.79
PAPER_SINGLE_FRAME_RF_MEAN_CCR = 0.76
"""The paper's single-frame random forest baseline."""


@dataclass(frozen=True)
class ScoreConfig:
    """Everything scoring can be told.

    Attributes:
        criteria: Which truth vehicles must be detected.
        gates: When a reported vehicle may match a truth vehicle.
        merge_classes_2_3: Score Classes 2 and 3 as one ("2+3"), as the paper did.
        stages: How a recorded tracks bag is scored.

    """

    criteria: TruthCriteria = field(default_factory=TruthCriteria)
    gates: MatchGates = field(default_factory=MatchGates)
    merge_classes_2_3: bool = False
    stages: StageScoring = field(default_factory=StageScoring)


# --- the report -------------------------------------------------------------------------------

def check_report(report: Any, *, source: str = 'report') -> dict[str, Any]:  # noqa: ANN401
    """Return ``report`` if it has the replay report's shape.

    Raises:
        ScoreInputError: Naming what is wrong.

    """
    if not isinstance(report, dict):
        msg = (f'{source} is not a replay report: a JSON object expected, '
               f'got {type(report).__name__}')
        raise ScoreInputError(msg)
    vehicles = report.get('vehicles')
    if not isinstance(vehicles, list):
        msg = f'{source} is not a replay report: no "vehicles" list'
        raise ScoreInputError(msg)
    for i, vehicle in enumerate(vehicles):
        if not isinstance(vehicle, dict) or 'id' not in vehicle:
            msg = f'{source}: vehicle {i} is not an object with an "id": {str(vehicle)[:80]!r}'
            raise ScoreInputError(msg)
    return report


def load_report(path: str | Path) -> dict[str, Any]:
    """Read and check a replay report file.

    Raises:
        ScoreInputError: If it is missing, not JSON, or not a report.

    """
    path = Path(path)
    if not path.is_file():
        msg = f'no such report: {str(path)!r}'
        raise ScoreInputError(msg)
    try:
        report = json.loads(path.read_text(encoding='utf-8'))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        msg = f'report {str(path)!r} is not readable JSON: {err}'
        raise ScoreInputError(msg) from err
    return check_report(report, source=f'report {str(path)!r}')


def _number(value: Any) -> float | None:  # noqa: ANN401
    """A finite float, or None for null, NaN, or anything not a number."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) else None


def _numbers(value: Any) -> list[float] | None:  # noqa: ANN401
    """A list of finite floats, or None where it is null, empty or holds a non-number."""
    if not isinstance(value, list) or not value:
        return None
    numbers = [_number(v) for v in value]
    return None if any(n is None for n in numbers) else [n for n in numbers if n is not None]


# --- matching ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class VehicleMatches:
    """Reported vehicles (by index into the report's list) against truth (by id).

    Attributes:
        hits: (report index, truth id) of matches with expected vehicles.
        dont_care: (report index, truth id) of matches with don't-care vehicles.
        false_positives: Reports that matched nothing, those without a pass time included.
        unmatchable: The false positives that have no pass time to match on.
        missed: Expected truth vehicles no report matched.

    """

    hits: tuple[tuple[int, int], ...]
    dont_care: tuple[tuple[int, int], ...]
    false_positives: tuple[int, ...]
    unmatchable: tuple[int, ...]
    missed: tuple[int, ...]


def _report_passes(vehicles: Sequence[Mapping[str, Any]]) -> PassSet:
    def direction(v: Mapping[str, Any]) -> int | None:
        d = _number(v.get('direction'))
        return None if d is None else int(np.sign(d))

    return PassSet.of([_number(v.get('t_pass')) for v in vehicles],
                      [direction(v) for v in vehicles],
                      [_number(v.get('lateral_m')) for v in vehicles])


def _truth_passes(vehicles: Sequence[TruthVehicle], *, extrapolated: bool) -> PassSet:
    return PassSet.of([v.t_pass_extrapolated if extrapolated else v.t_pass for v in vehicles],
                      [v.direction for v in vehicles], [v.lateral_m for v in vehicles])


def _crawling_pairs(reported: PassSet, expected: Sequence[TruthVehicle], gates: MatchGates,
                    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """(report, truth) index pairs where the truth vehicle was within
    ``gates.max_pass_offset_m`` of x = 0 at the reported pass, in its lane and direction."""
    rows, cols = [], []
    for k, v in enumerate(expected):
        if v.t_first is None or v.t_last is None:
            continue
        t = reported.t_pass_s
        near = np.flatnonzero((t >= v.t_first) & (t <= v.t_last))
        for r in near:
            x, y, _ = v.pose_at(float(t[r]))
            if (abs(x) <= gates.max_pass_offset_m
                    and not abs(y - reported.lateral_m[r]) > gates.max_lateral_m
                    and not (gates.same_direction and reported.direction[r] * v.direction < 0)):
                rows.append(int(r))
                cols.append(k)
    return np.array(rows, dtype=np.int64), np.array(cols, dtype=np.int64)


def match_report(report: Mapping[str, Any], truth: GroundTruth,
                 config: ScoreConfig | None = None) -> VehicleMatches:
    """Match the report's vehicles to the truth's (:func:`matching.match_passes`).

    Expected vehicles are matched first and don't-care ones only with the reports left, so
    a don't-care vehicle near an expected one cannot take its report. A don't-care vehicle
    the bag cut off before it crossed x = 0 is matched on its extrapolated crossing, and one
    with none (standing) on the times it was seen.
    """
    config = config or ScoreConfig()
    vehicles = report['vehicles']
    expected = [v for v in truth.vehicles if v.is_expected(config.criteria)]
    others = [v for v in truth.vehicles if not v.is_expected(config.criteria)]
    reported = _report_passes(vehicles)

    first = match_passes(reported, _truth_passes(expected, extrapolated=False), config.gates,
                         _crawling_pairs(reported, expected, config.gates))
    hits = tuple((int(r), expected[k].id) for r, k in first)
    left = np.setdiff1d(np.arange(len(vehicles)), first[:, 0])
    rest = PassSet(reported.t_pass_s[left], reported.direction[left], reported.lateral_m[left])
    second = match_passes(rest, _truth_passes(others, extrapolated=True), config.gates)
    dont_care = tuple((int(left[r]), others[k].id) for r, k in second)
    # What is left of both may be vehicles with no pass at all (standing in a queue as the
    # bag ends): matched on the times they were seen.
    left = np.setdiff1d(left, [left[r] for r, _ in second]).astype(np.int64)
    unpaired = [v for v in others if v.id not in {t for _, t in dont_care}
                and v.t_first is not None and v.t_last is not None]
    third = match_intervals(
        np.array([[_number(vehicles[r].get('t_first')) or np.nan,
                   _number(vehicles[r].get('t_last')) or np.nan] for r in left],
                 dtype=np.float64).reshape(-1, 2),
        reported.lateral_m[left],
        np.array([[v.t_first, v.t_last] for v in unpaired], dtype=np.float64).reshape(-1, 2),
        np.array([v.lateral_m for v in unpaired], dtype=np.float64), config.gates)
    dont_care += tuple((int(left[r]), unpaired[k].id) for r, k in third)

    matched = {r for r, _ in hits} | {r for r, _ in dont_care}
    false_positives = tuple(i for i in range(len(vehicles)) if i not in matched)
    unmatchable = tuple(i for i in false_positives if not np.isfinite(reported.t_pass_s[i]))
    hit_ids = {t for _, t in hits}
    missed = tuple(v.id for v in expected if v.id not in hit_ids)
    return VehicleMatches(hits, dont_care, false_positives, unmatchable, missed)


# --- the figures ------------------------------------------------------------------------------

def class_labels(merge_classes_2_3: bool) -> tuple[str, ...]:
    """Axis labels of the confusion matrix, classes in order ("2+3" when merged)."""
    if merge_classes_2_3:
        return ('1', '2+3', *(str(c) for c in FHWA_CLASSES[3:]))
    return tuple(str(c) for c in FHWA_CLASSES)


def class_index(fhwa_class: Any, merge_classes_2_3: bool) -> int | None:  # noqa: ANN401
    """Row/column of an FHWA-CA class, or None for null or anything not 1..14."""
    number = _number(fhwa_class)
    if number is None or number != int(number) or int(number) not in FHWA_CLASSES:
        return None
    c = int(number)
    if merge_classes_2_3:
        return c - 1 if c < 3 else c - 2
    return c - 1


def _json_matrix(matrix: np.ndarray) -> list[list[float | None]]:
    return [[None if not np.isfinite(x) else float(x) for x in row] for row in matrix]


def _classification(pairs: list[tuple[Mapping[str, Any], TruthVehicle]],
                    merge: bool) -> dict[str, Any]:
    return classification_summary([(r.get('fhwa_class'), t.fhwa_class) for r, t in pairs],
                                  merge)


def classification_summary(pairs: Sequence[tuple[Any, Any]], merge: bool) -> dict[str, Any]:
    """Confusion counts, both normalisations and per-class CCR beside the paper's, from
    (reported class, true class) pairs; a reported None is counted unclassified."""
    labels = class_labels(merge)
    truth_idx, reported_idx = [], []
    unclassified = np.zeros(len(labels), dtype=np.int64)
    for reported, truth in pairs:
        t = class_index(truth, merge)
        p = class_index(reported, merge)
        if t is None:  # a simulator bug, not the system's: leave it out, visibly
            continue
        if p is None:
            unclassified[t] += 1
            continue
        truth_idx.append(t)
        reported_idx.append(p)
    counts = confusion_matrix(truth_idx, reported_idx, len(labels))
    rows, cols = row_normalised(counts), column_normalised(counts)
    per_class = []
    for i, label in enumerate(labels):
        paper = PAPER_CCR.get(int(label)) if label.isdigit() else None
        per_class.append({
            'class': label, 'truth': int(counts[i].sum()), 'reported': int(counts[:, i].sum()),
            'correct': int(counts[i, i]), 'unclassified': int(unclassified[i]),
            'ccr': None if not np.isfinite(rows[i, i]) else float(rows[i, i]),
            'precision': None if not np.isfinite(cols[i, i]) else float(cols[i, i]),
            'paper_ccr': paper,
        })
    ccrs = [c['ccr'] for c in per_class if c['ccr'] is not None]
    total = int(counts.sum())
    return {
        'labels': list(labels), 'merged_2_3': merge, 'classified': total,
        'missing': int(unclassified.sum()),
        'accuracy': float(np.trace(counts)) / total if total else None,
        'mean_ccr': float(np.mean(ccrs)) if ccrs else None,
        'paper': {'mean_ccr': PAPER_MEAN_CCR,
                  'single_frame_rf_mean_ccr': PAPER_SINGLE_FRAME_RF_MEAN_CCR,
                  'ccr': {str(k): v for k, v in PAPER_CCR.items()}},
        'per_class': per_class,
        'counts': counts.tolist(),
        'row_normalised': _json_matrix(rows),
        'column_normalised': _json_matrix(cols),
    }


def _differences(pairs: list[tuple[float | None, float]]) -> dict[str, Any]:
    """ErrorStats of (reported, truth) pairs; a null reported value is missing."""
    errors = [r - t for r, t in pairs if r is not None]
    return error_stats(errors, missing=sum(r is None for r, _ in pairs)).as_dict()


def _list_errors(pairs: list[tuple[list[float] | None, Sequence[float]]]
                 ) -> tuple[dict[str, Any], int]:
    """ErrorStats over the elements of equal-length lists, and how many differ in length."""
    errors: list[float] = []
    missing = mismatched = 0
    for reported, truth in pairs:
        if not truth:
            continue
        if reported is None:
            missing += 1
        elif len(reported) != len(truth):
            mismatched += 1
        else:
            errors += [r - t for r, t in zip(reported, truth, strict=True)]
    return error_stats(errors, missing=missing).as_dict(), mismatched


def _axles(pairs: list[tuple[Mapping[str, Any], TruthVehicle]]) -> dict[str, Any]:
    compared = correct = 0
    for reported, truth in pairs:
        count = _number(reported.get('axle_count'))
        if count is not None:
            compared += 1
            correct += int(count) == truth.axle_count
    spacing, mismatched = _list_errors([(_numbers(r.get('axle_spacings_m')), t.axle_spacings_m)
                                        for r, t in pairs])
    return {'compared': compared, 'missing': len(pairs) - compared, 'correct': correct,
            'count_accuracy': correct / compared if compared else None,
            'spacing_error_m': spacing, 'spacing_count_mismatch': mismatched}


REVIEW_PROMISE_M = 0.10
"""A carriage dimension this far off must have been flagged ``needs_review`` [m]."""


def _carriage(pairs: list[tuple[Mapping[str, Any], TruthVehicle]]) -> dict[str, Any]:
    trucks = [(r, t) for r, t in pairs if t.carriage is not None]
    if not trucks:
        return {'available': False, 'reason': 'no matched vehicle has carriage truth'}

    def part(reported: Mapping[str, Any]) -> Mapping[str, Any]:
        carriage = reported.get('carriage')
        return carriage if isinstance(carriage, dict) else {}

    section: dict[str, Any] = {
        'available': True, 'vehicles': len(trucks),
        'measured': sum(isinstance(r.get('carriage'), dict) for r, _ in trucks)}
    for name in ('length_m', 'width_m', 'height_m', 'floor_height_m'):
        section[name] = _differences([(_number(part(r).get(name)),
                                       getattr(t.carriage, name)) for r, t in trucks])
    bars = [(_numbers(part(r).get('tie_bars_x_m')), t.carriage.tie_bars_x_m if t.carriage else ())
            for r, t in trucks]
    section['tie_bars_x_m'], section['tie_bar_count_mismatch'] = _list_errors(bars)
    # The report's rear corner is "at the pass time" it reports; comparing with the truth at
    # that same time scores the corner itself, not the pass-time error (scored above).
    distances: list[float] = []
    missing = 0
    for reported, truth in trucks:
        corner = _numbers(part(reported).get('rear_corner_m'))
        t_pass = _number(reported.get('t_pass'))
        if corner is None or len(corner) != 3 or t_pass is None:
            missing += 1
            continue
        distances.append(float(np.linalg.norm(np.array(corner) - truth.rear_corner_at(t_pass))))
    section['rear_corner_m'] = error_stats(distances, missing=missing).as_dict()
    # Issue 7's promise: every carriage with a length, width or height over 10 cm off (or
    # not measured) is flagged for review.
    off = [(r, t) for r, t in trucks
           if any((value := _number(part(r).get(name))) is None
                  or abs(value - getattr(t.carriage, name)) > REVIEW_PROMISE_M
                  for name in ('length_m', 'width_m', 'height_m'))]
    section['over_10cm'] = len(off)
    section['over_10cm_unflagged'] = sum(not part(r).get('needs_review') for r, _ in off)
    return section


def score_report(report: Mapping[str, Any], truth: GroundTruth,
                 config: ScoreConfig | None = None, *,
                 stages: RecordedStages | None = None) -> dict[str, Any]:
    """Every figure of a report against the truth: the content of ``score.json``.

    Args:
        report: A replay report (:func:`load_report`, or ``report.build_report``).
        truth: The ground truth of the bag the report was made from.
        config: Scoring settings.
        stages: Recorded tracks/objects/models to score too; without them the tracking
            section says it is not available.

    Raises:
        ScoreInputError: If ``report`` is not a replay report.

    """
    config = config or ScoreConfig()
    check_report(report)
    vehicles = report['vehicles']
    matches = match_report(report, truth, config)
    expected = truth.expected(config.criteria)
    pairs = [(vehicles[r], truth.vehicle(t)) for r, t in matches.hits]

    tp, fp = len(matches.hits), len(matches.false_positives)
    counted = tp + fp
    detection = {
        'expected': len(expected), 'reported': len(vehicles), 'counted': counted,
        'hits': tp, 'missed': len(matches.missed), 'false_positives': fp,
        'unmatchable': len(matches.unmatchable), 'dont_care_matched': len(matches.dont_care),
        'recall': tp / len(expected) if expected else None,
        'precision': tp / counted if counted else None,
        'count_error': counted - len(expected),
        'pass_time_error_s': _differences([(_number(r.get('t_pass')), _pass_time(t))
                                           for r, t in pairs]),
        'lateral_error_m': _differences([(_number(r.get('lateral_m')), t.lateral_m)
                                         for r, t in pairs]),
    }
    dimensions = {
        name: _differences([(_number(r.get(name)), getattr(t, name)) for r, t in pairs])
        for name in ('length_m', 'width_m', 'height_m', 'speed_mps')
    }
    # Report ids are the tracks' ids (report.py), which is how stage outputs find their truth.
    track_to_truth = {vehicles[r]['id']: t for r, t in (*matches.hits, *matches.dont_care)
                      if isinstance(vehicles[r]['id'], int)}
    if stages is None:
        tracking: dict[str, Any] = {'available': False, 'reason': 'no --tracks bag given'}
    else:
        tracking = score_stages(stages, truth, min_points=config.criteria.min_points,
                                track_to_truth=track_to_truth, config=config.stages)
    return {
        'schema': SCHEMA,
        'inputs': {'report_source': report.get('source'), 'truth': truth.source,
                   'tracks': None if stages is None else stages.source},
        'config': asdict(config),
        'truth': {'frames': len(truth.frame_stamps_ns), 'vehicles': len(truth.vehicles),
                  'expected': len(expected), 'dont_care': len(truth.vehicles) - len(expected)},
        'detection': detection,
        'classification': _classification(pairs, config.merge_classes_2_3),
        'axles': _axles(pairs),
        'dimensions': dimensions,
        'carriage': _carriage(pairs),
        'tracking': tracking,
        'matches': {
            'hits': [_pair_row(vehicles[r], truth.vehicle(t)) for r, t in matches.hits],
            'dont_care': [_pair_row(vehicles[r], truth.vehicle(t))
                          for r, t in matches.dont_care],
            'false_positives': [vehicles[r]['id'] for r in matches.false_positives],
            'missed': list(matches.missed),
        },
    }


def _pass_time(truth: TruthVehicle) -> float:
    """The crossing time of a vehicle that crosses, else the extrapolated one (or NaN)."""
    for t in (truth.t_pass, truth.t_pass_extrapolated):
        if t is not None:
            return t
    return math.nan


def _pair_row(reported: Mapping[str, Any], truth: TruthVehicle) -> dict[str, Any]:
    t_pass = _number(reported.get('t_pass'))
    dt = None if t_pass is None else _number(t_pass - _pass_time(truth))
    return {'report_id': reported['id'], 'truth_id': truth.id, 'dt_pass_s': dt,
            'truth_class': truth.fhwa_class, 'reported_class': reported.get('fhwa_class'),
            'template': truth.template_name}
