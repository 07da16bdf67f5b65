"""Matching reported vehicles to truth vehicles on their pass times (Hungarian, gated).

The cost of a pair is |t_pass difference|; a pair is allowed only inside the gates (same
direction, pass times and lateral positions close). Among allowed pairs the assignment
first maximises the number of matches, then minimises the summed cost. The problem splits
into independent groups of reports and truths linked by allowed pairs, so hours of traffic
cost a few small assignments rather than one huge matrix.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .errors import EvalConfigError


@dataclass(frozen=True)
class MatchGates:
    """When a reported vehicle may match a truth vehicle.

    Attributes:
        max_dt_pass_s: Largest |t_pass difference| [s].
        max_pass_offset_m: A pair outside the time gate is still allowed where the truth
            vehicle's centre was this near x = 0 at the reported pass time: a vehicle
            crawling in a queue across the line has a pass time only to seconds, its
            position to centimetres [m].
        max_lateral_m: Largest |lateral difference| [m]; not checked where either is unknown.
        same_direction: Directions must agree; not checked where either is unknown (0).
        min_time_overlap: For vehicles with no pass to match on (one standing in a queue
            when the bag ends): the smallest intersection over union of the times seen.

    """

    max_dt_pass_s: float = 0.5
    max_pass_offset_m: float = 1.0
    max_lateral_m: float = 2.0
    same_direction: bool = True
    min_time_overlap: float = 0.3

    def __post_init__(self) -> None:
        for name in ('max_dt_pass_s', 'max_pass_offset_m', 'max_lateral_m',
                     'min_time_overlap'):
            value = getattr(self, name)
            if not value > 0:
                msg = f'MatchGates.{name} must be > 0, got {value!r}'
                raise EvalConfigError(msg)


@dataclass(frozen=True)
class PassSet:
    """Pass events as arrays: NaN (times, lateral) and 0 (direction) mean unknown.

    Attributes:
        t_pass_s: (N,) pass times [s].
        direction: (N,) +1, -1, or 0.
        lateral_m: (N,) road y at the pass [m].

    """

    t_pass_s: npt.NDArray[np.float64]
    direction: npt.NDArray[np.int64]
    lateral_m: npt.NDArray[np.float64]

    def __post_init__(self) -> None:
        shapes = {a.shape for a in (self.t_pass_s, self.direction, self.lateral_m)}
        if len(shapes) != 1 or len(next(iter(shapes))) != 1:
            msg = f'PassSet arrays must be 1-D of one length, got shapes {sorted(shapes)!r}'
            raise ValueError(msg)

    @classmethod
    def of(cls, t_pass_s: list[float | None], direction: list[int | None],
           lateral_m: list[float | None]) -> PassSet:
        """From lists with None for unknown values."""
        return cls(
            np.array([np.nan if t is None else t for t in t_pass_s], dtype=np.float64),
            np.array([0 if d is None else int(np.sign(d)) for d in direction], dtype=np.int64),
            np.array([np.nan if y is None else y for y in lateral_m], dtype=np.float64),
        )

    def __len__(self) -> int:
        return len(self.t_pass_s)


def candidate_pairs(reported: PassSet, truth: PassSet, gates: MatchGates
                    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64],
                               npt.NDArray[np.float64]]:
    """Allowed (report index, truth index, |dt| [s]) pairs."""
    order = np.argsort(truth.t_pass_s, kind='stable')  # NaN sorts last and never matches
    sorted_t = truth.t_pass_s[order]
    rows: list[int] = []
    cols: list[int] = []
    costs: list[float] = []
    for r in range(len(reported)):
        t = reported.t_pass_s[r]
        if not np.isfinite(t):
            continue
        lo = np.searchsorted(sorted_t, t - gates.max_dt_pass_s, side='left')
        hi = np.searchsorted(sorted_t, t + gates.max_dt_pass_s, side='right')
        for k in order[lo:hi]:
            if gates.same_direction and reported.direction[r] * truth.direction[k] < 0:
                continue
            lateral = abs(reported.lateral_m[r] - truth.lateral_m[k])
            if lateral > gates.max_lateral_m:  # False for NaN: unknown is not checked
                continue
            rows.append(r)
            cols.append(int(k))
            costs.append(abs(float(t - truth.t_pass_s[k])))
    return (np.array(rows, dtype=np.int64), np.array(cols, dtype=np.int64),
            np.array(costs, dtype=np.float64))


def match_passes(reported: PassSet, truth: PassSet, gates: MatchGates | None = None,
                 extra_pairs: tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]] | None = None,
                 ) -> npt.NDArray[np.int64]:
    """Match reports to truth one-to-one: (M, 2) rows of (report index, truth index).

    ``extra_pairs`` (report indices, truth indices) are allowed besides those inside the
    gates, at the cost of their |t_pass difference|. Sorted by report index.
    """
    gates = gates or MatchGates()
    rows, cols, costs = candidate_pairs(reported, truth, gates)
    if extra_pairs is not None and len(extra_pairs[0]):
        known = set(zip(rows.tolist(), cols.tolist(), strict=True))
        new = [(r, k) for r, k in zip(*(a.tolist() for a in extra_pairs), strict=True)
               if (r, k) not in known]
        if new:
            extra_r, extra_k = (np.array(a, dtype=np.int64) for a in zip(*new, strict=True))
            rows, cols = np.concatenate([rows, extra_r]), np.concatenate([cols, extra_k])
            costs = np.concatenate(
                [costs, np.abs(reported.t_pass_s[extra_r] - truth.t_pass_s[extra_k])])
    if len(rows) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    n_rep, n_truth = len(reported), len(truth)
    graph = coo_matrix((np.ones(len(rows)), (rows, n_rep + cols)),
                       shape=(n_rep + n_truth, n_rep + n_truth))
    _, component = connected_components(graph, directed=False)
    pairs: list[tuple[int, int]] = []
    edge_component = component[rows]
    for c in np.unique(edge_component):
        sel = edge_component == c
        r_ids, r_local = np.unique(rows[sel], return_inverse=True)
        t_ids, t_local = np.unique(cols[sel], return_inverse=True)
        # A forbidden pair costs more than all allowed ones together, so the optimum first
        # takes as many allowed pairs as it can, then the cheapest of them.
        forbidden = 1.0 + float(costs[sel].sum()) * 2.0 + 1.0
        cost = np.full((len(r_ids), len(t_ids)), forbidden)
        cost[r_local, t_local] = costs[sel]
        allowed = np.zeros(cost.shape, dtype=bool)
        allowed[r_local, t_local] = True
        for i, j in zip(*linear_sum_assignment(cost), strict=True):
            if allowed[i, j]:
                pairs.append((int(r_ids[i]), int(t_ids[j])))
    pairs.sort()
    return np.array(pairs, dtype=np.int64).reshape(-1, 2)


def match_intervals(reported: npt.NDArray[np.float64], reported_lateral: npt.NDArray[np.float64],
                    truth: npt.NDArray[np.float64], truth_lateral: npt.NDArray[np.float64],
                    gates: MatchGates | None = None) -> npt.NDArray[np.int64]:
    """Match on the times seen, (N, 2) and (M, 2) rows of (first, last) [s]: one-to-one
    pairs of (report index, truth index) with intersection over union of at least
    ``gates.min_time_overlap`` and lateral positions within the gate, the largest total
    overlap first. For vehicles that never pass x = 0 while recorded."""
    gates = gates or MatchGates()
    if len(reported) == 0 or len(truth) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    a, b = reported[:, None, :], truth[None, :, :]
    inter = np.clip(np.minimum(a[..., 1], b[..., 1]) - np.maximum(a[..., 0], b[..., 0]), 0, None)
    union = np.maximum(a[..., 1], b[..., 1]) - np.minimum(a[..., 0], b[..., 0])
    iou = np.divide(inter, union, out=np.zeros_like(inter), where=union > 0)
    lateral = np.abs(reported_lateral[:, None] - truth_lateral[None, :])
    allowed = (iou >= gates.min_time_overlap) & ~(lateral > gates.max_lateral_m)
    allowed &= np.isfinite(iou)
    rows, cols = linear_sum_assignment(np.where(allowed, 1.0 - iou, 2.0))
    keep = allowed[rows, cols]
    return np.stack([rows[keep], cols[keep]], axis=1).astype(np.int64).reshape(-1, 2)
