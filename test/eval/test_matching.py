"""Gated Hungarian matching of reported passes to true passes."""

from __future__ import annotations

import numpy as np
import pytest

from lidar_fhwa.eval.errors import EvalConfigError
from lidar_fhwa.eval.matching import MatchGates, PassSet, match_intervals, match_passes


def passes(times: list[float | None], direction: list[int | None] | None = None,
           lateral: list[float | None] | None = None) -> PassSet:
    n = len(times)
    return PassSet.of(times, direction or [1] * n, lateral or [4.0] * n)


def test_the_assignment_matches_as_many_as_it_can_before_the_nearest() -> None:
    # Nearest-first would give report 1 truth 0 and leave report 0 alone.
    pairs = match_passes(passes([0.0, 0.35]), passes([0.3, 0.8]))
    assert pairs.tolist() == [[0, 0], [1, 1]]


def test_among_equally_many_matches_the_smallest_time_differences_win() -> None:
    pairs = match_passes(passes([10.0, 10.3]), passes([10.32, 10.02]))
    assert pairs.tolist() == [[0, 1], [1, 0]]


def test_pairs_outside_any_gate_do_not_match() -> None:
    truth = passes([1.0], [1], [4.0])
    assert len(match_passes(passes([1.6]), truth)) == 0  # 0.6 s apart
    assert len(match_passes(passes([1.0], [-1]), truth)) == 0  # other direction
    assert len(match_passes(passes([1.0], [1], [6.5]), truth)) == 0  # 2.5 m apart
    assert len(match_passes(passes([1.6]), truth, MatchGates(max_dt_pass_s=0.7))) == 1
    assert len(match_passes(passes([1.0], [-1]), truth, MatchGates(same_direction=False))) == 1


def test_unknown_direction_or_lateral_is_not_gated_but_an_unknown_time_never_matches() -> None:
    truth = passes([1.0, 5.0])
    assert match_passes(passes([1.1], [None], [None]), truth).tolist() == [[0, 0]]
    assert len(match_passes(passes([None]), truth)) == 0


def test_separate_groups_of_a_long_run_are_matched_alike() -> None:
    rng = np.random.default_rng(1)
    truth_t = np.cumsum(rng.uniform(2.0, 4.0, 2000))
    reported_t = truth_t + rng.uniform(-0.3, 0.3, truth_t.shape)
    order = rng.permutation(len(reported_t))
    pairs = match_passes(passes(list(reported_t[order])), passes(list(truth_t)))
    assert len(pairs) == 2000 and (order[pairs[:, 0]] == pairs[:, 1]).all()


def test_gates_that_allow_nothing_are_refused() -> None:
    with pytest.raises(EvalConfigError, match=r'max_dt_pass_s must be > 0, got 0'):
        MatchGates(max_dt_pass_s=0)
    with pytest.raises(EvalConfigError, match=r'max_pass_offset_m must be > 0'):
        MatchGates(max_pass_offset_m=-1.0)
    with pytest.raises(EvalConfigError, match=r'min_time_overlap must be > 0'):
        MatchGates(min_time_overlap=0.0)


def test_vehicles_with_no_pass_match_on_the_times_they_were_seen() -> None:
    # Two cars standing in a queue as the bag ends, and a report of each, seen a little
    # later and shorter than the truth; a third report overlaps neither enough.
    truth = np.array([[10.0, 60.0], [30.0, 60.0]])
    reported = np.array([[32.0, 59.9], [11.0, 59.9], [0.0, 12.0]])
    pairs = match_intervals(reported, np.array([6.0, 6.1, 6.0]), truth, np.array([6.0, 6.0]))
    assert pairs.tolist() == [[0, 1], [1, 0]]
    # Another lane is not the same vehicle, however well the times agree.
    assert len(match_intervals(reported[:1], np.array([9.6]), truth[1:], np.array([6.0]))) == 0
    assert len(match_intervals(reported[:0], np.zeros(0), truth, np.zeros(2))) == 0


def test_extra_pairs_outside_the_time_gate_are_allowed_and_cost_their_time_difference() -> None:
    reported, truth = passes([10.0, 50.0]), passes([30.0, 50.2])
    assert match_passes(reported, truth).tolist() == [[1, 1]]
    extra = (np.array([0]), np.array([0]))
    assert match_passes(reported, truth, extra_pairs=extra).tolist() == [[0, 0], [1, 1]]
