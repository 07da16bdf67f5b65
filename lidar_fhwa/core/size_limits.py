"""Oversize alarms: a measured carriage against the size limits of a jurisdiction.

The limits live in config (``config/size_limits.yaml``), one profile per jurisdiction, since
they are law, not method, and a site picks the ones it enforces. A limit may be absent: US
federal law sets no height, and some profiles limit only a whole vehicle's length, which a
carriage measurement cannot check.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from .errors import ConfigError

DIMENSIONS = ('length_m', 'width_m', 'height_m')
"""The dimensions a profile may limit."""
MEASURED_FIELD = {'length_m': 'length_m', 'width_m': 'width_m', 'height_m': 'overall_height_m'}
"""The measurement's field each limit applies to: a height limit to the load's top too."""


class Measured(Protocol):
    """What an alarm needs of a measurement (``CarriageMeasurement`` has it)."""

    length_m: float
    width_m: float
    overall_height_m: float


@dataclass(frozen=True)
class LimitProfile:
    """The size limits of one jurisdiction [m]; None: no limit on that dimension.

    Attributes:
        name: Profile name (``'us_federal'``).
        length_m: Longest carriage allowed.
        width_m: Widest.
        height_m: Tallest, above the ground.

    """

    name: str
    length_m: float | None = None
    width_m: float | None = None
    height_m: float | None = None

    def __post_init__(self) -> None:
        """Check the values once.

        Raises:
            ConfigError: Naming the profile and the field.

        """
        for dimension in DIMENSIONS:
            value = getattr(self, dimension)
            if value is not None and not (isinstance(value, int | float)
                                          and not isinstance(value, bool)
                                          and math.isfinite(value) and value > 0):
                msg = f'limit profile {self.name!r}: {dimension} must be a positive number, '
                msg += f'got {value!r}'
                raise ConfigError(msg)


@dataclass(frozen=True)
class OversizeAlarm:
    """One dimension over one profile's limit.

    Attributes:
        dimension: The limit: 'length_m', 'width_m' or 'height_m' (checked against the
            measurement's ``overall_height_m``, which includes a heaped load).
        profile: The profile's name.
        measured: The measured value [m].
        limit: The profile's limit [m].
        margin: The margin of error the alarm allowed for [m].

    """

    dimension: str
    profile: str
    measured: float
    limit: float
    margin: float

    @property
    def excess_m(self) -> float:
        """How far the measurement lies over the limit [m]."""
        return self.measured - self.limit


def oversize_alarms(measurement: Measured, profile: LimitProfile,
                    margin_m: float) -> list[OversizeAlarm]:
    """The dimensions of ``measurement`` over ``profile``'s limits, beyond the margin.

    An alarm only when ``measured - margin_m > limit``: the carriage is over the limit even
    if the measurement erred by the whole margin in its favour. An alarm stops a truck and
    a false one costs its driver and the station an inspection, so the doubt goes to the
    truck; a measurement within the margin of a limit is no evidence either way. A
    dimension that was not measured (NaN) raises no alarm.

    Raises:
        ConfigError: If ``margin_m`` is negative or not finite.

    """
    if not (math.isfinite(margin_m) and margin_m >= 0):
        msg = f'margin_m must be a finite number >= 0, got {margin_m!r}'
        raise ConfigError(msg)
    alarms = []
    for dimension in DIMENSIONS:
        limit = getattr(profile, dimension)
        measured = float(getattr(measurement, MEASURED_FIELD[dimension]))
        if limit is not None and math.isfinite(measured) and measured - margin_m > limit:
            alarms.append(OversizeAlarm(dimension, profile.name, measured, float(limit),
                                        margin_m))
    return alarms


def limit_profiles_from_dict(data: Mapping[str, Any]) -> dict[str, LimitProfile]:
    """Profiles from their parsed form: ``{name: {length_m: .., width_m: .., height_m: ..}}``.

    Raises:
        ConfigError: If a profile is not a mapping or names an unknown field.

    """
    if not isinstance(data, Mapping) or not data:
        msg = f'limit profiles must be a non-empty mapping, got {type(data).__name__}'
        raise ConfigError(msg)
    profiles = {}
    for name, fields in data.items():
        if not isinstance(fields, Mapping):
            msg = f'limit profile {name!r} must be a mapping, got {fields!r}'
            raise ConfigError(msg)
        if unknown := sorted(set(fields) - set(DIMENSIONS)):
            msg = f'limit profile {name!r}: unknown field(s) {unknown!r}; known: {DIMENSIONS!r}'
            raise ConfigError(msg)
        profiles[str(name)] = LimitProfile(str(name), **fields)
    return profiles


def load_limit_profiles(path: str | Path) -> dict[str, LimitProfile]:
    """The profiles of a YAML file (``config/size_limits.yaml``), by name.

    Raises:
        ConfigError: If the file cannot be read or a profile is malformed.

    """
    import yaml  # noqa: PLC0415 (only where profiles are loaded)

    try:
        data = yaml.safe_load(Path(path).read_text(encoding='utf-8'))
    except (OSError, yaml.YAMLError) as error:
        msg = f'cannot read limit profiles {str(path)!r}: {error}'
        raise ConfigError(msg) from error
    if not isinstance(data, Mapping) or 'profiles' not in data:
        msg = f'limit profiles {str(path)!r} must hold a "profiles" mapping'
        raise ConfigError(msg)
    return limit_profiles_from_dict(data['profiles'])


def select_profiles(profiles: Mapping[str, LimitProfile],
                    names: tuple[str, ...] | list[str]) -> list[LimitProfile]:
    """The profiles ``names`` asks for, in its order.

    Raises:
        ConfigError: If a name is not among the profiles.

    """
    if missing := [n for n in names if n not in profiles]:
        msg = f'unknown limit profile(s) {missing!r}; known: {sorted(profiles)!r}'
        raise ConfigError(msg)
    return [profiles[n] for n in names]
