"""The object-type training samples: each type looks like what it is (sizes of real people,
bicycles and clutter), a seed gives the same samples, and a sample is what segmentation
would cut (nothing within 0.1 m of the ground)."""

from __future__ import annotations

import numpy as np
import pytest

from lidar_fhwa.sim.errors import SimConfigError
from lidar_fhwa.sim.road_users import (
    GROUND_CUT_M,
    ObjectSampleConfig,
    object_sample,
    object_samples,
)

NEAR = ObjectSampleConfig(lateral_m=(5.0, 6.0), along_m=(-1.0, 1.0), partial_fraction=0.0,
                          heading_jitter_deg=0.0)


def _extent(kind: str, seeds: range) -> np.ndarray:
    """(len(seeds), 3) length along the road, width across it and the top, near the sensor."""
    out = []
    for seed in seeds:
        points = object_sample(kind, np.random.default_rng(seed), NEAR)
        out.append([np.ptp(points[:, 0]), np.ptp(points[:, 1]), points[:, 2].max()])
    return np.array(out)


def test_each_type_has_the_size_of_what_it_is() -> None:
    # The top is the highest ring that reaches it: up to ~0.3 m under the head at 5 m.
    seeds = range(12)
    cyclists = _extent('cyclist', seeds)
    assert np.all((cyclists[:, 2] > 1.1) & (cyclists[:, 2] < 2.2))
    # A bicycle is long along the road where the rings reach its wheels; from a pole
    # close by, only the rider shows.
    assert np.mean(cyclists[:, 0] > 1.2) >= 1 / 3
    pedestrians = _extent('pedestrian', seeds)
    assert np.all((pedestrians[:, 2] > 1.1) & (pedestrians[:, 2] < 2.1))
    cars = _extent('car', seeds)
    assert np.median(cars[:, 0]) > 3.0
    assert np.all(_extent('other', seeds)[:, 2] < 2.5)


def test_samples_follow_the_seed_and_leave_the_ground_out() -> None:
    first = list(object_samples(2, seed=4))
    again = list(object_samples(2, seed=4))
    assert [k for k, _ in first] == ['car', 'cyclist', 'pedestrian', 'other'] * 2
    for (k1, p1), (k2, p2) in zip(first, again, strict=True):
        assert k1 == k2 and np.array_equal(p1, p2)
        assert p1.shape[0] >= 20 and p1[:, 2].min() > GROUND_CUT_M
    other = list(object_samples(2, seed=5))
    assert not np.array_equal(first[0][1], other[0][1])


def test_an_unknown_kind_and_bad_ranges_are_refused() -> None:
    with pytest.raises(SimConfigError, match='object kind'):
        object_sample('horse', np.random.default_rng(0))
    with pytest.raises(SimConfigError, match='out of range'):
        ObjectSampleConfig(lateral_m=(5.0, 2.0))
