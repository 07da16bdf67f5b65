"""Oversize alarms against the limit profiles of config/size_limits.yaml."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import pytest

from lidar_fhwa.core.errors import ConfigError
from lidar_fhwa.core.size_limits import (
    LimitProfile,
    limit_profiles_from_dict,
    load_limit_profiles,
    oversize_alarms,
    select_profiles,
)

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'size_limits.yaml'


@dataclass(frozen=True)
class Measured:
    length_m: float
    width_m: float
    overall_height_m: float


def test_the_shipped_profiles_hold_the_limits_of_fhwa_md() -> None:
    profiles = load_limit_profiles(CONFIG)
    assert sorted(profiles) == ['california', 'china_gb1589_2016', 'eu', 'us_federal']
    assert profiles['us_federal'].width_m == 2.59
    assert profiles['us_federal'].height_m is None  # left to the states
    assert profiles['us_federal'].length_m is None  # 48 ft is a floor states must allow
    assert profiles['california'].height_m == 4.27
    assert profiles['china_gb1589_2016'].length_m == 13.75
    assert profiles['eu'].length_m is None  # only whole-vehicle lengths are known


def test_a_wide_truck_raises_one_alarm_with_value_limit_and_margin() -> None:
    eu = load_limit_profiles(CONFIG)['eu']
    alarms = oversize_alarms(Measured(12.0, 2.70, 3.5), eu, margin_m=0.05)
    assert len(alarms) == 1
    alarm = alarms[0]
    assert (alarm.dimension, alarm.profile, alarm.measured, alarm.limit, alarm.margin) == (
        'width_m', 'eu', 2.70, 2.55, 0.05)
    assert math.isclose(alarm.excess_m, 0.15)


def test_a_measurement_within_the_margin_of_a_limit_raises_no_alarm() -> None:
    profile = LimitProfile('test', length_m=13.75, width_m=2.55, height_m=4.0)
    assert oversize_alarms(Measured(13.79, 2.59, 4.04), profile, margin_m=0.05) == []
    over = oversize_alarms(Measured(13.81, 2.61, 4.06), profile, margin_m=0.05)
    assert [a.dimension for a in over] == ['length_m', 'width_m', 'height_m']


def test_a_load_heaped_over_the_walls_counts_against_the_height_limit() -> None:
    profile = LimitProfile('test', height_m=4.0)
    (alarm,) = oversize_alarms(Measured(10.0, 2.5, 4.3), profile, margin_m=0.05)
    assert alarm.dimension == 'height_m'
    assert alarm.measured == 4.3


def test_an_unmeasured_dimension_raises_no_alarm() -> None:
    profile = LimitProfile('test', width_m=2.55)
    assert oversize_alarms(Measured(10.0, math.nan, 3.0), profile, margin_m=0.05) == []


def test_a_negative_margin_is_refused() -> None:
    with pytest.raises(ConfigError, match='margin_m'):
        oversize_alarms(Measured(10.0, 2.5, 3.0), LimitProfile('test'), margin_m=-0.01)


@pytest.mark.parametrize(('data', 'match'), [
    ({'eu': {'width_m': -2.55}}, r"'eu': width_m must be a positive number, got -2.55"),
    ({'eu': {'width_m': 'wide'}}, r"'eu': width_m"),
    ({'eu': {'weight_kg': 40000}}, r"'eu': unknown field\(s\) \['weight_kg'\]"),
    ({'eu': 2.55}, r"'eu' must be a mapping"),
    ({}, 'non-empty mapping'),
])
def test_malformed_profiles_name_the_profile_and_the_field(data: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        limit_profiles_from_dict(data)


def test_a_file_without_profiles_or_a_missing_file_is_refused(tmp_path: Path) -> None:
    bad = tmp_path / 'limits.yaml'
    bad.write_text('eu: {width_m: 2.55}\n')
    with pytest.raises(ConfigError, match='"profiles"'):
        load_limit_profiles(bad)
    with pytest.raises(ConfigError, match='cannot read'):
        load_limit_profiles(tmp_path / 'none.yaml')


def test_profiles_are_selected_by_name_and_an_unknown_one_is_refused() -> None:
    profiles = load_limit_profiles(CONFIG)
    assert [p.name for p in select_profiles(profiles, ['eu', 'california'])] == [
        'eu', 'california']
    with pytest.raises(ConfigError, match=r"unknown limit profile\(s\) \['texas'\]"):
        select_profiles(profiles, ['texas'])
