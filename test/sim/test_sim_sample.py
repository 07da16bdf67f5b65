"""The sample roadside bag: determinism, contents, round trip through the project's reader."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lidar_fhwa.io import POINT_DTYPE, open_point_source
from lidar_fhwa.sim.errors import SimConfigError
from lidar_fhwa.sim.sample import (
    FRAME_PERIOD_NS,
    SAMPLE_START_NS,
    main,
    sample_frames,
    sample_vehicles,
    write_sample_bag,
)


def test_sample_frames_are_identical_for_a_seed_and_differ_between_seeds() -> None:
    first = [sim.frame.points.tobytes() for sim in sample_frames(seed=3, duration_s=0.2)]
    again = [sim.frame.points.tobytes() for sim in sample_frames(seed=3, duration_s=0.2)]
    other = [sim.frame.points.tobytes() for sim in sample_frames(seed=4, duration_s=0.2)]
    assert first == again
    assert first != other


def test_sample_stamps_start_at_noon_on_1_june_2026_and_step_100_ms() -> None:
    assert SAMPLE_START_NS == 1_780_315_200_000_000_000
    stamps = [sim.frame.stamp_ns for sim in sample_frames(duration_s=0.3)]
    assert stamps == [SAMPLE_START_NS + k * FRAME_PERIOD_NS for k in range(3)]


def test_sample_traffic_passes_within_20_m_of_the_sensor() -> None:
    for vehicle in sample_vehicles():
        x = vehicle.position_at(np.array([0.0, 2.0]))[:, 0]
        assert x.min() < 0 < x.max()
        assert np.all(np.abs(x) < 20.0)


def test_every_sample_frame_sees_both_vehicles() -> None:
    for sim in sample_frames(duration_s=2.0):
        assert set(np.unique(sim.label).tolist()) == {-1, 0, 1}
        assert sim.frame.frame_id == 'velodyne'


def test_the_sample_bag_round_trips_through_the_point_source(tmp_path: Path) -> None:
    path = tmp_path / 'sample'
    assert write_sample_bag(path, seed=1, duration_s=0.3) == 3
    expected = [sim.frame for sim in sample_frames(seed=1, duration_s=0.3)]
    with open_point_source(path) as source:
        assert source.topic == '/points'
        assert source.msgtype == 'sensor_msgs/msg/PointCloud2'
        frames = [entry.frame for entry in source.frames()]
    assert [f.stamp_ns for f in frames if f] == [f.stamp_ns for f in expected]
    for got, want in zip(frames, expected, strict=True):
        assert got is not None
        assert got.frame_id == 'velodyne'
        assert got.points.dtype == POINT_DTYPE
        assert got.points.tobytes() == want.points.tobytes()


def test_a_duration_that_is_not_positive_raises() -> None:
    with pytest.raises(SimConfigError, match='duration_s must be positive, got 0.0'):
        next(sample_frames(duration_s=0.0))


def test_the_command_line_fails_with_one_line_when_the_bag_exists(
    tmp_path: Path, capsys: pytest.CaptureFixture[str],
) -> None:
    assert main([str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.startswith('error: ') and err.count('\n') == 1
