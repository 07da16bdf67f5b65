"""Ingest: frames from one or more sensors into the road frame, paced, counted, merged.

Frames here are structured point arrays with at least float x, y, z and a float `time` field
(s, offset from the frame stamp), as `lidar_fhwa.io` produces them.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from lidar_fhwa.core.errors import ConfigError
from lidar_fhwa.core.road_frame import transform_points


@dataclass(frozen=True)
class PacingConfig:
    """How fast a recorded source is replayed.

    rate: 1.0 is the recorded rate, 2.0 twice as fast; 0.0 as fast as the graph keeps up
    (the consumer's acknowledgements pace it, at most `max_in_flight` frames ahead).
    """

    rate: float = 1.0
    max_in_flight: int = 2

    def __post_init__(self) -> None:
        if not np.isfinite(self.rate) or self.rate < 0:
            msg = f'rate must be >= 0 (0 = as fast as the graph keeps up), got {self.rate!r}'
            raise ConfigError(msg)
        if self.max_in_flight < 1:
            msg = f'max_in_flight must be >= 1, got {self.max_in_flight!r}'
            raise ConfigError(msg)


class ReplayClock:
    """When each recorded frame is due on the wall clock, at `rate` times the recorded rate."""

    def __init__(self, rate: float) -> None:
        self._rate = rate
        self._origin: tuple[int, float] | None = None

    def delay_s(self, stamp_ns: int, now_s: float) -> float:
        """Seconds to wait from `now_s` (monotonic) before the frame stamped `stamp_ns` is due."""
        if self._rate == 0.0:
            return 0.0
        if self._origin is None:
            self._origin = (stamp_ns, now_s)
            return 0.0
        first_ns, start_s = self._origin
        due_s = start_s + (stamp_ns - first_ns) * 1e-9 / self._rate
        return max(due_s - now_s, 0.0)


@dataclass
class DropCounter:
    """Dropped frames by reason, for diagnostics, the stream status and the report."""

    counts: collections.Counter[str] = field(default_factory=collections.Counter)

    def add(self, reason: str, count: int = 1) -> None:
        self.counts[reason] += count

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def lines(self) -> list[str]:
        return [f'{count} x {reason}' for reason, count in sorted(self.counts.items())]


def points_to_road_in_place(
    points: npt.NDArray[np.void], T_road_sensor: npt.NDArray[np.float64]
) -> None:
    """Move x, y, z of `points` into the road frame; in place, as a frame is 1.3 MB a copy."""
    xyz = np.stack([points['x'], points['y'], points['z']], axis=1)
    road = transform_points(T_road_sensor, xyz)
    points['x'], points['y'], points['z'] = road[:, 0], road[:, 1], road[:, 2]


@dataclass(frozen=True)
class MergedFrame:
    """Several sensors' frames as one.

    Attributes:
        stamp_ns: The earliest of the frames' stamps [ns].
        points: Their points in sensor order, times re-based to ``stamp_ns``.
        sensors: How many sensors' frames it holds.
        sensor: (N,) uint8 index of the sensor each point came from.

    """

    stamp_ns: int
    points: npt.NDArray[np.void]
    sensors: int
    sensor: npt.NDArray[np.uint8]


class FrameMerger:
    """Merges the frames of several time-aligned sensors (already in the road frame) into one.

    A merged frame is emitted once every sensor has a frame within `window_s` of the others;
    its stamp is the earliest of theirs and per-point times are re-based to it. A frame that
    finds no partner before a newer one of the same sensor arrives is dropped and counted.
    """

    def __init__(self, sensors: int, window_s: float) -> None:
        if not 1 <= sensors <= 255:
            msg = f'need 1 to 255 sensors (a uint8 numbers them), got {sensors!r}'
            raise ConfigError(msg)
        if not window_s > 0:
            msg = f'merge window must be > 0 s, got {window_s!r}'
            raise ConfigError(msg)
        self._pending: list[tuple[int, npt.NDArray[np.void]] | None] = [None] * sensors
        self._window_ns = int(window_s * 1e9)
        self.unmatched = 0

    def add(self, sensor: int, stamp_ns: int, points: npt.NDArray[np.void]) -> MergedFrame | None:
        if self._pending[sensor] is not None:
            self.unmatched += 1
        self._pending[sensor] = (stamp_ns, points)
        ready = [p for p in self._pending if p is not None]
        if len(ready) < len(self._pending):
            return None
        stamps = [stamp for stamp, _ in ready]
        if max(stamps) - min(stamps) > self._window_ns:
            # Keep the newest; the older frames can no longer find partners.
            newest = max(stamps)
            for index, pending in enumerate(self._pending):
                if pending is not None and newest - pending[0] > self._window_ns:
                    self._pending[index] = None
                    self.unmatched += 1
            return None
        first_ns = min(stamps)
        parts = []
        for stamp, pts in ready:
            part = pts.copy()
            # float64 before adding: a float32 offset cannot hold epoch-scale sums.
            part['time'] = (part['time'].astype(np.float64) + (stamp - first_ns) * 1e-9)
            parts.append(part)
        self._pending = [None] * len(self._pending)
        sensor = np.repeat(np.arange(len(parts), dtype=np.uint8), [len(p) for p in parts])
        return MergedFrame(stamp_ns=first_ns, points=np.concatenate(parts), sensors=len(parts),
                           sensor=sensor)
