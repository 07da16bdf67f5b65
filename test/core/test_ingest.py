"""Replay pacing, drop counting and the merging of several sensors' frames."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from lidar_fhwa.core.errors import ConfigError
from lidar_fhwa.core.ingest import DropCounter, FrameMerger, PacingConfig, ReplayClock
from lidar_fhwa.io import POINT_DTYPE

CORE = Path(__file__).resolve().parents[2] / 'lidar_fhwa' / 'core'


def points(n: int, x: float) -> np.ndarray:
    out = np.zeros(n, dtype=POINT_DTYPE)
    out['x'] = x
    out['time'] = 0.01
    return out


def test_replay_clock_spaces_frames_by_their_stamps_over_the_rate() -> None:
    clock = ReplayClock(rate=2.0)
    assert clock.delay_s(1_000_000_000, now_s=10.0) == 0.0
    assert clock.delay_s(1_500_000_000, now_s=10.0) == pytest.approx(0.25)
    assert clock.delay_s(1_500_000_000, now_s=11.0) == 0.0  # late frames go at once


def test_rate_zero_never_waits_on_the_clock() -> None:
    clock = ReplayClock(rate=0.0)
    assert clock.delay_s(0, 0.0) == clock.delay_s(10**12, 0.0) == 0.0


@pytest.mark.parametrize('rate', [-1.0, float('nan'), float('inf')])
def test_pacing_refuses_a_negative_or_non_finite_rate(rate: float) -> None:
    with pytest.raises(ConfigError, match='rate must be >= 0'):
        PacingConfig(rate=rate)


def test_drop_counter_lines_name_each_reason_with_its_count() -> None:
    drops = DropCounter()
    drops.add('empty frame')
    drops.add('empty frame')
    drops.add('bad', 3)
    assert drops.total == 5
    assert drops.lines() == ['3 x bad', '2 x empty frame']


def test_two_sensors_merge_into_one_frame_with_times_rebased_to_the_first() -> None:
    merger = FrameMerger(sensors=2, window_s=0.05)
    assert merger.add(0, 1_000_000_000, points(3, 1.0)) is None
    merged = merger.add(1, 1_020_000_000, points(2, 2.0))
    assert merged is not None
    assert merged.stamp_ns == 1_000_000_000
    assert len(merged.points) == 5
    np.testing.assert_allclose(merged.points['time'], [0.01] * 3 + [0.03] * 2, atol=1e-6)
    np.testing.assert_array_equal(merged.sensor, [0, 0, 0, 1, 1])


def test_a_frame_without_a_partner_in_the_window_is_dropped_and_counted() -> None:
    merger = FrameMerger(sensors=2, window_s=0.05)
    merger.add(0, 1_000_000_000, points(3, 1.0))
    assert merger.add(1, 1_200_000_000, points(2, 2.0)) is None
    assert merger.unmatched == 1
    assert merger.add(0, 1_210_000_000, points(3, 1.0)) is not None


def test_core_never_imports_ros() -> None:
    for path in CORE.glob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ''] if isinstance(node, ast.ImportFrom) else [])
            for name in names:
                assert not name.startswith(('rclpy', 'sensor_msgs', 'lidar_fhwa_msgs',
                                            'std_msgs', 'lidar_fhwa.nodes')), (path, name)
