"""Background subtraction over annular-sector cells of the sensor's scan surface (DESIGN.md,
method step 1).

A cell is a direction bin in the sensor frame: ring x azimuth for a spinning sensor (each
ring sweeps one cone), elevation band x azimuth for a sensor without elevation rings (a
Livox ``line`` is one laser of a scanning prism, not an elevation). Binning by direction
rather than by ground distance is what makes "in front of the background" a comparison of
two ranges along the same ray.

Each cell keeps a few *range modes* (range, spread, weight), a small mixture like
Stauffer-Grimson's for pixels, and the share of *empty* observations (no return at all: sky,
or open background past the end of the ground). The shares are a running mean over a cell's
first observations, then an exponential average with time constant ``adaptation_time_s``.
Cells under a live track are frozen, so a vehicle that stands in a queue never becomes
background however long it stays.

A point is foreground when it is

1. nearer than the cell's *far limit*, by a margin: the farthest mode with ``far_weight`` of
   the returns at or beyond it, empty observations counting as infinitely far. Traffic hides
   the background of a busy cell often but is never behind it, so a small share suffices.
   A cell that is empty in ``open_weight`` of its observations is open: its limit is
   infinite, so anything that appears there is foreground;
2. and not on a *backed* mode: one that returned in ``backed_weight`` of the observations
   together with a return from beyond the far limit. That is the near side of an edge (a
   pole in front of a wall, flickering between the two), which shares its cell with the
   background behind it; a vehicle hides the whole cell, so its modes are never backed
   for long, even a truck that crawled past for the whole of the learning;
3. and not isolated: rain and dust echoes are sparse and do not persist, so the last step
   drops foreground points with fewer than ``min_neighbours`` foreground neighbours near
   their own range on the cell grid. (The clustering's minimum point count drops lone
   echoes too, but lets one that hangs just in front of a vehicle join its cluster.)
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Iterable
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from lidar_fhwa.core.checks import check_ranges, is_whole
from lidar_fhwa.core.errors import ConfigError, CoreError

CELL_KINDS = ('ring', 'elevation')
"""How cells split the scan surface across azimuth: by the points' ring, or by elevation."""
FILE_FORMAT = 1
"""Version of the ``.npz`` layout :meth:`BackgroundModel.save` writes."""
OUTSIDE_BANDS_SHARE = 0.05
"""Share of a frame's points beyond the elevation bands from which the model warns."""
STATE = ('range_m', 'spread_m', 'weight', 'backed', 'empty_weight', 'observations')
"""The arrays of a model, as saved."""

BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float32]


@dataclass(frozen=True)
class BackgroundConfig:
    """Cells, learning and the foreground test of :class:`BackgroundModel`.

    The defaults suit a VLP-32C at 10 Hz; :meth:`for_sensor` gives other sensors' cells.
    """

    cells: str = 'ring'
    """'ring' (ring x azimuth) or 'elevation' (elevation band x azimuth)."""
    rings: int = 32
    """Rings of the sensor ('ring' cells): points must have ring 0 .. rings - 1."""
    azimuth_bin_deg: float = 0.4
    """Azimuth width of a cell: at least the sensor's azimuth step, so that every scan
    samples every cell (0.2 deg for a VLP-32C at 10 Hz: two points a ring and cell)."""
    elevation_bin_deg: float = 0.5
    """Height of an elevation band ('elevation' cells)."""
    elevation_min_deg: float = -15.0
    """Lowest elevation of the bands ('elevation' cells); points beyond the bands fall into
    the nearest edge band."""
    elevation_max_deg: float = 15.0
    """Highest elevation of the bands ('elevation' cells)."""
    min_range_m: float = 0.5
    """Returns nearer than this are neither learned nor foreground (the blind zone)."""
    modes: int = 4
    """Range modes kept per cell."""
    adaptation_time_s: float = 60.0
    """Time constant of the exponential average that keeps the background current."""
    frame_period_s: float = 0.1
    """Time between frames, for an update without a stamp."""
    max_frame_gap_s: float = 2.0
    """A longer gap between stamps counts as this long (a paused replay is no evidence)."""
    frames_per_observation: int = 1
    """Frames pooled into one observation of the cells: 1 for a sensor that samples every
    cell every frame; more where a frame covers only part of them (Livox)."""
    row_turns: int = 2
    """The rows learn in turns: each observation folds in every ``row_turns``-th row (the
    next turn's rows the next time), each over the time since its own last turn. At 10 Hz a
    cell still learns five times a second, far faster than ``adaptation_time_s`` moves, and a
    frame's learning costs half: it is most of the background's work, on every cell of the
    grid. The foreground test reads every cell every frame."""
    far_weight: float = 0.1
    """Share of the returns at or beyond the far limit, empty observations counting as
    infinitely far."""
    min_weight: float = 0.05
    """Least weight of the mode that sets the far limit: lighter ones are passing traffic or
    stray echoes (they still count towards the share beyond nearer modes)."""
    open_weight: float = 0.1
    """A cell empty in at least this share of observations is open: its far limit is
    infinite, and anything that returns there is foreground."""
    backed_weight: float = 0.3
    """A mode in front of the far limit is background where it returned together with a
    return from beyond the far limit in at least this share of observations."""
    margin_m: float = 0.3
    """Least range tolerance of a mode, and so the margin in front of the far limit."""
    margin_fraction: float = 0.02
    """The tolerance grows with range: at least this share of the mode's range."""
    spread_factor: float = 3.0
    """The tolerance is also at least this times the mode's spread (mean absolute
    deviation), for a surface whose range varies within the cell."""
    freeze_dilation_cells: int = 1
    """Frozen cells grow by this many cells each way, to cover a vehicle's edges."""
    min_neighbours: int = 2
    """Foreground points with fewer foreground neighbours are dropped as noise; 0 keeps all."""
    neighbour_radius_m: float = 0.5
    """Least range difference to a neighbour in an adjacent cell."""
    neighbour_angle_deg: float = 1.0
    """The neighbour radius also spans this angle at the point's range."""

    def __post_init__(self) -> None:
        """Check every value once.

        Raises:
            ConfigError: Naming the first field out of range, with its value.

        """
        positive = ('azimuth_bin_deg', 'elevation_bin_deg', 'adaptation_time_s',
                    'frame_period_s', 'max_frame_gap_s', 'margin_m', 'neighbour_radius_m')
        shares = ('far_weight', 'min_weight', 'open_weight', 'backed_weight')
        checks: dict[str, bool] = {
            'cells': self.cells in CELL_KINDS,
            'rings': is_whole(self.rings) and 0 < self.rings <= 1024,
            **{name: _finite(getattr(self, name)) and getattr(self, name) > 0
               for name in positive},
            'elevation_min_deg': _finite(self.elevation_min_deg)
            and -90.0 <= self.elevation_min_deg < self.elevation_max_deg,
            'elevation_max_deg': _finite(self.elevation_max_deg) and self.elevation_max_deg <= 90,
            'min_range_m': _finite(self.min_range_m) and self.min_range_m >= 0,
            'modes': is_whole(self.modes) and 1 <= self.modes <= 16,
            'frames_per_observation': is_whole(self.frames_per_observation)
            and 1 <= self.frames_per_observation <= 100,
            'row_turns': is_whole(self.row_turns) and 1 <= self.row_turns <= self.rows,
            **{name: _finite(getattr(self, name)) and 0 < getattr(self, name) <= 1
               for name in shares},
            'margin_fraction': _finite(self.margin_fraction) and 0 <= self.margin_fraction < 1,
            'spread_factor': _finite(self.spread_factor) and self.spread_factor >= 0,
            'freeze_dilation_cells': is_whole(self.freeze_dilation_cells)
            and 0 <= self.freeze_dilation_cells <= 16,
            'min_neighbours': is_whole(self.min_neighbours) and 0 <= self.min_neighbours <= 8,
            'neighbour_angle_deg': _finite(self.neighbour_angle_deg)
            and 0 <= self.neighbour_angle_deg < 45,
        }
        check_ranges(self, checks)
        if (cells := self.rows * self.azimuth_columns) > 2_000_000:
            msg = f'BackgroundConfig gives {cells!r} cells; widen the azimuth or elevation bins'
            raise ConfigError(msg)

    @classmethod
    def for_sensor(cls, model: str, **overrides: Any) -> BackgroundConfig:
        """Cells for a sensor model ('VLP-32C', 'VLP-16', 'HAP'), with ``overrides``.

        The HAP gets elevation bands over its 25 deg field of view and pools ten frames into
        an observation: its non-repetitive pattern hits a 0.5 deg cell in only about half of
        its 0.1 s frames, and in every second of them. A cell it leaves empty that often is
        not open sky, so its ``open_weight`` is higher. Its rows learn together: an
        observation comes once a second.

        Raises:
            ConfigError: On an unknown model or an override that names no field.

        """
        presets: dict[str, dict[str, Any]] = {
            'VLP-32C': {},
            'VLP-16': {'rings': 16},
            'HAP': {'cells': 'elevation', 'azimuth_bin_deg': 0.5, 'elevation_bin_deg': 0.5,
                    'elevation_min_deg': -12.5, 'elevation_max_deg': 12.5,
                    'frames_per_observation': 10, 'row_turns': 1, 'open_weight': 0.3,
                    'spread_factor': 5.0},
        }
        if model not in presets:
            msg = f'No background cells for sensor model {model!r}; known: {sorted(presets)!r}'
            raise ConfigError(msg)
        if unknown := sorted(set(overrides) - {f.name for f in fields(cls)}):
            msg = f'BackgroundConfig has no field(s) {unknown!r}'
            raise ConfigError(msg)
        return replace(cls(**presets[model]), **overrides)

    @property
    def rows(self) -> int:
        """Cells across elevation: rings, or elevation bands."""
        if self.cells == 'ring':
            return self.rings
        span = self.elevation_max_deg - self.elevation_min_deg
        return max(1, math.ceil(span / self.elevation_bin_deg - 1e-9))

    @property
    def azimuth_columns(self) -> int:
        """Cells around the full turn of azimuth."""
        return max(1, round(360.0 / self.azimuth_bin_deg))


def _finite(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


@dataclass(frozen=True)
class _Located:
    """The usable points of a frame: their index in it, cell, range and azimuth column."""

    index: npt.NDArray[np.int64]
    cell: npt.NDArray[np.int64]
    range_m: FloatArray
    column: npt.NDArray[np.int64]


class _PartOfGrid:
    """Some rows of the cell grid: views of a model's (..., C) arrays as (..., rows, columns)
    cut to those rows, and a cell's index among them. Learning in turns writes through the
    views."""

    def __init__(self, rows: slice, row_count: int, columns: int) -> None:
        self.rows, self.row_count, self.columns = rows, row_count, columns
        self.start, _, self.step = rows.indices(row_count)
        self.shape = (len(range(row_count)[rows]), columns)
        self.size = self.shape[0] * columns

    def of(self, array: npt.NDArray[Any]) -> npt.NDArray[Any]:
        return array.reshape(*array.shape[:-1], self.row_count, self.columns)[..., self.rows, :]

    def local(self, cell: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
        row, column = np.divmod(cell, self.columns)
        return (row - self.start) // self.step * self.columns + column


class BackgroundModel:
    """The background of one sensor's scan surface, learned and kept current (module doc).

    Each frame, in the sensor frame::

        mask = model.subtract(points, stamp_ns=stamp_ns, frozen=under_live_tracks)

    which is :meth:`foreground` and then :meth:`update` on the same points.

    Attributes (``K`` modes by ``C = rows x azimuth_columns`` cells, cell = row x columns +
    column):
        range_m: (K, C) range of each mode [m].
        spread_m: (K, C) mean absolute deviation of the ranges a mode matched [m].
        weight: (K, C) the mode's share of the returns: each observation of a cell shares 1
            among its returns (an empty observation gives its 1 to ``empty_weight``).
        backed: (K, C) share of observations in which the mode returned together with a
            return from at or beyond the cell's far limit.
        empty_weight: (C,) share of observations without any return.
        observations: (C,) observations the cell has learned (frozen ones do not count).
        frames_learned: Frames given to :meth:`update`.

    """

    _mode_tolerance_m: FloatArray
    _edge_tolerance_m: FloatArray
    _far_limit_m: FloatArray

    def __init__(self, config: BackgroundConfig | None = None) -> None:
        """An empty model: until it learns, every point in range is foreground."""
        self.config = config or BackgroundConfig()
        shape = (self.config.modes, self.cell_count)
        self.range_m = np.zeros(shape, np.float32)
        self.spread_m = np.zeros(shape, np.float32)
        self.weight = np.zeros(shape, np.float32)
        self.backed = np.zeros(shape, np.float32)
        self.empty_weight = np.zeros(self.cell_count, np.float32)
        self.observations = np.zeros(self.cell_count, np.int64)
        self.frames_learned = 0
        self._last_stamp_ns: int | None = None
        self._pending: list[tuple[_Located, BoolArray, BoolArray]] = []
        self._pending_s = 0.0
        self._turn = 0
        self._since_turn_s = np.zeros(self.config.row_turns)
        self._mode_tolerance_m = np.empty(shape, np.float32)
        self._edge_tolerance_m = np.empty(shape, np.float32)
        self._far_limit_m = np.empty(self.cell_count, np.float32)
        self._refresh()

    @property
    def cell_count(self) -> int:
        """Cells of the scan surface."""
        return self.config.rows * self.config.azimuth_columns

    @property
    def far_limit_m(self) -> FloatArray:
        """(C,) range in front of which a return is foreground, margin applied [m]; inf where
        the cell is open or has learned nothing."""
        return self._far_limit_m

    def subtract(
        self,
        points: npt.NDArray[np.void],
        *,
        stamp_ns: int | None = None,
        frozen: BoolArray | None = None,
    ) -> BoolArray:
        """The foreground of a frame, tested before the frame is learned.

        Args and errors as for :meth:`foreground` and :meth:`update`.

        Returns:
            (N,) True for foreground points.

        """
        at = self._locate(points)
        frozen = self._checked_frozen(frozen, len(points))
        mask = self._foreground(at, len(points))
        self._update(at, stamp_ns, frozen)
        return mask

    def foreground(self, points: npt.NDArray[np.void]) -> BoolArray:
        """Which points are clearly in front of their cell's background.

        Args:
            points: (N,) structured array with float x, y, z [m, sensor frame] and, for
                'ring' cells, an integer ring (``POINT_DTYPE``).

        Returns:
            (N,) True for foreground. Points with a non-finite coordinate or inside
            ``min_range_m`` are never foreground.

        Raises:
            CoreError: If the array is not 1-D, lacks a field, or a ring is out of range.

        """
        return self._foreground(self._locate(points), len(points))

    def update(
        self,
        points: npt.NDArray[np.void],
        *,
        stamp_ns: int | None = None,
        frozen: BoolArray | None = None,
    ) -> None:
        """Learn one frame.

        Args:
            points: The frame, as for :meth:`foreground`. A frame without a usable point is
                no evidence (a lost scan, not an empty world) and is skipped, as are the
                azimuth columns in which no ring returned (a partial scan).
            stamp_ns: The frame's stamp [ns]; the time since the last one sets how far the
                background follows. None: one ``frame_period_s`` after the last.
            frozen: (N,) True for points under a live track: their cells, grown by
                ``freeze_dilation_cells``, learn nothing from this observation.

        Raises:
            CoreError: On a bad point array, a ``frozen`` mask that is not (N,) bool, or a
                ring out of range.

        """
        at = self._locate(points)
        self._update(at, stamp_ns, self._checked_frozen(frozen, len(points)))

    def learn(self, frames: Iterable[npt.NDArray[np.void]]) -> int:
        """Learn frames one ``frame_period_s`` apart, nothing frozen; return how many.

        For the first frames of a run. Any may hold traffic: passing vehicles take a small
        share of a cell, and one that stood through all of them is not backed, so it turns
        foreground as soon as the cell has seen what is behind it in ``far_weight`` of its
        observations.
        """
        count = 0
        for points in frames:
            self.update(points)
            count += 1
        return count

    def save(self, path: str | Path) -> None:
        """Write the model and its config to ``path`` (``.npz``, no pickle).

        Raises:
            CoreError: If the file cannot be written.

        """
        arrays = {name: getattr(self, name) for name in STATE}
        try:
            with Path(path).open('wb') as out:
                np.savez_compressed(out, format=np.array(FILE_FORMAT),
                                    config=np.array(json.dumps(asdict(self.config))),
                                    frames_learned=np.array(self.frames_learned), **arrays)
        except OSError as error:
            msg = f'Cannot write the background model to {str(path)!r}: {error}'
            raise CoreError(msg) from error

    @classmethod
    def load(cls, path: str | Path) -> BackgroundModel:
        """Read a model that :meth:`save` wrote; it goes on learning from there.

        Raises:
            CoreError: If the file is missing, is not a model, or its arrays do not fit its
                config (a ConfigError if the config itself is out of range).

        """
        try:
            with np.load(Path(path), allow_pickle=False) as data:
                arrays = {name: data[name] for name in data.files}
        except (OSError, ValueError, EOFError) as error:
            msg = f'Cannot read a background model from {str(path)!r}: {error}'
            raise CoreError(msg) from error
        if missing := [n for n in ('format', 'config', 'frames_learned', *STATE)
                       if n not in arrays]:
            msg = f'{str(path)!r} is not a background model: it lacks {missing!r}'
            raise CoreError(msg)
        if (version := arrays['format'].item()) != FILE_FORMAT:
            msg = f'{str(path)!r} is background model format {version!r}; this reads {FILE_FORMAT}'
            raise CoreError(msg)
        try:
            settings = json.loads(str(arrays['config']))
        except ValueError as error:
            msg = f'{str(path)!r} holds an unreadable background config: {error}'
            raise CoreError(msg) from error
        if not isinstance(settings, dict):
            msg = f'{str(path)!r} holds a background config that is no mapping: {settings!r}'
            raise CoreError(msg)
        if unknown := sorted(set(settings) - {f.name for f in fields(BackgroundConfig)}):
            msg = f'{str(path)!r} holds a background config with unknown fields {unknown!r}'
            raise CoreError(msg)
        model = cls(BackgroundConfig(**settings))
        for name in STATE:
            current = getattr(model, name)
            if arrays[name].shape != current.shape:
                msg = (f'{str(path)!r}: {name} has shape {arrays[name].shape!r}, its config '
                       f'needs {current.shape!r}')
                raise CoreError(msg)
            setattr(model, name, arrays[name].astype(current.dtype))
        model.frames_learned = int(arrays['frames_learned'])
        model._refresh()
        return model

    @staticmethod
    def site_paths(path: str | Path, sensors: int) -> list[Path]:
        """The files of a site's ``sensors`` models: ``path`` itself holds the first
        sensor's (a one-sensor site's file is just that), ``NAME.sensorK.npz`` beside it
        sensor K's."""
        first = Path(path)
        return [first, *(first.with_name(f'{first.stem}.sensor{k}{first.suffix}')
                          for k in range(1, sensors))]

    @classmethod
    def load_site(cls, path: str | Path) -> list[BackgroundModel]:
        """The models :meth:`save_site` wrote, by sensor: ``path`` and the sensor files
        found beside it.

        Raises:
            CoreError: As :meth:`load`, for any of the files.

        """
        models = [cls.load(path)]
        while (more := cls.site_paths(path, len(models) + 1)[-1]).exists():
            models.append(cls.load(more))
        return models

    @classmethod
    def save_site(cls, models: list[BackgroundModel], path: str | Path) -> None:
        """Write each sensor's model to its file of :meth:`site_paths`.

        Raises:
            CoreError: If a file cannot be written.

        """
        for model, target in zip(models, cls.site_paths(path, len(models)), strict=True):
            model.save(target)

    # -- the steps ----------------------------------------------------------------------------

    def _locate(self, points: npt.NDArray[np.void]) -> _Located:
        """Cell and range of every usable point (finite, and beyond ``min_range_m``)."""
        cfg = self.config
        names = points.dtype.names or ()
        needed = ('x', 'y', 'z', 'ring') if cfg.cells == 'ring' else ('x', 'y', 'z')
        missing = [n for n in needed if n not in names]
        if points.ndim != 1 or missing:
            msg = (f'points must be a 1-D structured array with fields {list(needed)!r} (it '
                   f'lacks {missing!r}), got dtype {points.dtype!r} with shape {points.shape!r}')
            raise CoreError(msg)
        x, y, z = (np.asarray(points[n], np.float32) for n in ('x', 'y', 'z'))
        with np.errstate(invalid='ignore', over='ignore'):
            range_m = np.sqrt(x * x + y * y + z * z)
            usable = np.isfinite(range_m) & (range_m >= cfg.min_range_m)
        index = np.flatnonzero(usable)
        if index.size < usable.size:  # most frames: every point usable, nothing to gather
            x, y, z, range_m = x[index], y[index], z[index], range_m[index]
        column = (np.floor((np.arctan2(y, x) + np.pi) / math.radians(cfg.azimuth_bin_deg))
                  .astype(np.int64) % cfg.azimuth_columns)
        if cfg.cells == 'ring':
            row = np.asarray(points['ring'])[index].astype(np.int64)
            if row.size and ((low := int(row.min())) < 0 or (high := int(row.max())) >= cfg.rings):
                bad = low if low < 0 else high
                msg = f'ring {bad!r} is out of range for a model of {cfg.rings!r} rings'
                raise CoreError(msg)
        else:
            elevation = np.degrees(np.arctan2(z, np.hypot(x, y)))
            band = np.floor((elevation - cfg.elevation_min_deg) / cfg.elevation_bin_deg)
            outside = np.count_nonzero((band < -1) | (band > cfg.rows))
            if outside > OUTSIDE_BANDS_SHARE * max(band.size, 1):
                msg = (f'{outside} of {band.size} points lie beyond the elevation bands '
                       f'{cfg.elevation_min_deg!r}..{cfg.elevation_max_deg!r} deg: are they in the '
                       f'sensor frame (rotation included)?')
                warnings.warn(msg, RuntimeWarning, stacklevel=3)
            row = np.clip(band.astype(np.int64), 0, cfg.rows - 1)
        return _Located(index, row * cfg.azimuth_columns + column, range_m, column)

    @staticmethod
    def _checked_frozen(frozen: BoolArray | None, count: int) -> BoolArray | None:
        if frozen is None:
            return None
        frozen = np.asarray(frozen)
        if frozen.shape != (count,) or frozen.dtype != np.bool_:
            msg = (f'frozen must be a ({count},) bool mask, got dtype {frozen.dtype!r} with '
                   f'shape {frozen.shape!r}')
            raise CoreError(msg)
        return frozen

    def _tolerance_m(self, range_m: FloatArray, spread_m: FloatArray) -> FloatArray:
        cfg = self.config
        return np.maximum(np.maximum(np.float32(cfg.margin_m),
                                     np.float32(cfg.margin_fraction) * range_m),
                          np.float32(cfg.spread_factor) * spread_m)

    def _foreground(self, at: _Located, count: int) -> BoolArray:
        cfg = self.config
        mask = np.zeros(count, bool)
        # 1. In front of the far limit.
        ahead = np.flatnonzero(at.range_m < self._far_limit_m.take(at.cell))
        cell, range_m = at.cell[ahead], at.range_m[ahead]
        # 2. Not on a mode that shares its cell with the background behind (an edge).
        on_edge = (np.abs(range_m - np.take(self.range_m, cell, axis=1))
                   <= np.take(self._edge_tolerance_m, cell, axis=1)).any(axis=0)
        ahead, cell, range_m = ahead[~on_edge], cell[~on_edge], range_m[~on_edge]
        # 3. Not an isolated echo.
        if cfg.min_neighbours > 0:
            ahead = ahead[self._has_neighbours(cell, range_m)]
        mask[at.index[ahead]] = True
        return mask

    def _update(self, at: _Located, stamp_ns: int | None, frozen: BoolArray | None) -> None:
        cfg = self.config
        if at.index.size == 0:
            return
        if stamp_ns is None or self._last_stamp_ns is None:
            elapsed_s = cfg.frame_period_s
        else:
            elapsed_s = min(max((int(stamp_ns) - self._last_stamp_ns) * 1e-9, 0.0),
                            cfg.max_frame_gap_s)
        if stamp_ns is not None:
            self._last_stamp_ns = int(stamp_ns)
        frozen_cells = np.zeros(self.cell_count, bool)
        if frozen is not None:
            frozen_cells[at.cell[frozen[at.index]]] = True
            frozen_cells = self._dilate(frozen_cells)
        scanned = np.bincount(at.column, minlength=cfg.azimuth_columns) > 0
        self._pending.append((at, frozen_cells, scanned))
        self._pending_s += elapsed_s
        self.frames_learned += 1
        if len(self._pending) >= cfg.frames_per_observation:
            self._learn_observation()

    def _dilate(self, cells: BoolArray) -> BoolArray:
        """Grow a cell mask by ``freeze_dilation_cells`` along azimuth (wrapping) and rows."""
        grid = cells.reshape(self.config.rows, self.config.azimuth_columns)
        for _ in range(self.config.freeze_dilation_cells):
            grown = grid | np.roll(grid, 1, axis=1) | np.roll(grid, -1, axis=1)
            grown[1:] |= grid[:-1]
            grown[:-1] |= grid[1:]
            grid = grown
        return grid.reshape(-1)

    def _learn_observation(self) -> None:
        """Fold the pending frames into the modes of this turn's rows (``row_turns``), in
        every cell that is neither frozen nor in an azimuth column none of the frames
        scanned."""
        cfg = self.config
        pending = self._pending
        self._since_turn_s += self._pending_s
        self._pending, self._pending_s = [], 0.0
        turn, self._turn = self._turn, (self._turn + 1) % cfg.row_turns
        elapsed_s, self._since_turn_s[turn] = float(self._since_turn_s[turn]), 0.0
        rows, columns = slice(turn, None, cfg.row_turns), cfg.azimuth_columns
        part = _PartOfGrid(rows, cfg.rows, columns)
        scanned = np.logical_or.reduce([scanned for *_, scanned in pending])
        still = part.of(np.logical_or.reduce([cells for _, cells, _ in pending])) | ~scanned
        cell = np.concatenate([at.cell for at, *_ in pending])
        range_m = np.concatenate([at.range_m for at, *_ in pending])
        in_turn = np.flatnonzero(cell // columns % cfg.row_turns == turn)
        cell, range_m = cell[in_turn], range_m[in_turn]
        local = part.local(cell)
        keep = ~still.reshape(-1)[local]
        cell, range_m, local = cell[keep], range_m[keep], local[keep]
        # 1. Each return is a share of its cell's observation (a cell's shares sum to 1).
        returns = np.bincount(local, minlength=part.size)
        share = 1.0 / returns.take(local)
        farthest = np.zeros(part.size, np.float32)
        np.maximum.at(farthest, local, range_m)
        # 2. Match returns to modes, opening modes in the weakest slots for the others.
        slot = self._assign_modes(cell, range_m)
        matched = slot >= 0
        cell, slot, range_m, share, local = (cell[matched], slot[matched], range_m[matched],
                                             share[matched], local[matched])
        flat, size = slot * part.size + local, cfg.modes * part.size
        shape = (cfg.modes, *part.shape)
        # A return in front of the far limit is backed where its cell also returned from
        # beyond it (returns at the limit back nothing: a truck alone is not its own wall).
        limit_m = self._far_limit_m.take(cell)
        backed = (range_m < limit_m) & (farthest.take(local) >= limit_m)
        returned_backed = np.bincount(flat[backed], minlength=size).reshape(shape) > 0
        seen, seen_m, deviation_m = (
            np.bincount(flat, weights, size).reshape(shape).astype(np.float32)
            for weights in (share, share * range_m,
                            share * np.abs(range_m - self.range_m.take(
                                slot * self.cell_count + cell))))
        # 3. A running mean at first, then an exponential average; still cells stay as they are.
        observations = part.of(self.observations)
        rate = np.maximum(1.0 / (observations + 1.0),
                          -math.expm1(-elapsed_s / cfg.adaptation_time_s)).astype(np.float32)
        rate[still] = 0.0
        returned = seen > 0
        weight, backed_share = part.of(self.weight), part.of(self.backed)
        weight += rate * (seen - weight)
        backed_share += rate * (returned_backed - backed_share)
        empty_weight = part.of(self.empty_weight)
        empty_weight += rate * ((returns.reshape(part.shape) == 0) - empty_weight)
        follow, mean_m, spread_m = (
            np.divide(numerator, denominator, out=np.zeros(shape, np.float32), where=returned)
            for numerator, denominator in ((rate * seen, weight), (seen_m, seen),
                                           (deviation_m, seen)))
        range_now, spread_now = part.of(self.range_m), part.of(self.spread_m)
        range_now += follow * (mean_m - range_now)
        spread_now += follow * (spread_m - spread_now)
        observations += ~still
        # 4. The tolerances and far limits for the next foreground test.
        self._refresh(rows)

    def _assign_modes(self, cell: npt.NDArray[np.int64], range_m: FloatArray,
                      ) -> npt.NDArray[np.int64]:
        """The mode slot each return matches (-1: its cell had no slot left).

        A return matches the nearest mode within tolerance. In each cell the first return
        that matches none opens a mode in the weakest slot this observation has not used,
        unless every such slot holds ``min_weight`` (an established surface is not pushed out
        by a truck passing with more ranges than there are slots), and the cell's other
        unmatched returns try again: once per slot at most. A slot holds its place only with
        two observations' worth of weight too: while the running mean gives each of a cell's
        first observations a large share, a vehicle passing as a model starts fills every
        slot with ranges seen once, and what it hid would get none when it shows.
        """
        slot = self._nearest_mode(cell, range_m)
        used = np.zeros(self.range_m.shape, bool)
        used[slot[slot >= 0], cell[slot >= 0]] = True
        waiting = slot < 0
        for _ in range(self.config.modes):
            open_points = np.flatnonzero(waiting)
            if open_points.size == 0:
                break
            cells, first = np.unique(cell[open_points], return_index=True)
            weight = self.weight[:, cells]
            established = weight >= np.maximum(self.config.min_weight,
                                               2.0 / (self.observations[cells] + 1.0))
            free = np.where(used[:, cells] | established, np.inf, weight)
            weakest = np.argmin(free, axis=0)
            room = np.isfinite(free[weakest, np.arange(cells.size)])
            cells, weakest, first = cells[room], weakest[room], first[room]
            for state in (self.spread_m, self.weight, self.backed):
                state[weakest, cells] = 0.0
            self.range_m[weakest, cells] = range_m[open_points[first]]
            self._mode_tolerance_m[weakest, cells] = self._tolerance_m(
                self.range_m[weakest, cells], self.spread_m[weakest, cells])
            used[weakest, cells] = True
            has_room = np.zeros(self.cell_count, bool)
            has_room[cells] = True
            retry = open_points[has_room[cell[open_points]]]
            waiting[open_points] = False
            slot[retry] = self._nearest_mode(cell[retry], range_m[retry], used[:, cell[retry]])
            waiting[retry] = slot[retry] < 0
        return slot

    def _nearest_mode(self, cell: npt.NDArray[np.int64], range_m: FloatArray,
                      allowed: BoolArray | None = None) -> npt.NDArray[np.int64]:
        slot = np.full(cell.size, -1, np.int64)
        best_m = np.full(cell.size, np.inf, np.float32)
        for mode in range(self.config.modes):  # a loop over K beats argmin across axis 0
            distance = np.abs(range_m - self.range_m[mode].take(cell))
            better = (distance <= self._mode_tolerance_m[mode].take(cell)) & (distance < best_m)
            if allowed is not None:
                better &= allowed[mode]
            np.copyto(best_m, distance, where=better)
            np.copyto(slot, mode, where=better)
        return slot

    def _refresh(self, rows: slice = slice(None)) -> None:
        """Derive what the tests read from the modes, in ``rows`` (the rest are as they
        were): each mode's range tolerance (-1 for an unused slot), the same for backed modes
        only, and the far limits."""
        cfg = self.config
        part = _PartOfGrid(rows, cfg.rows, cfg.azimuth_columns)
        range_m, spread_m, weight = (part.of(a) for a in (self.range_m, self.spread_m,
                                                          self.weight))
        tolerance = self._tolerance_m(range_m, spread_m)
        part.of(self._mode_tolerance_m)[...] = np.where(weight > 0, tolerance, np.float32(-1))
        part.of(self._edge_tolerance_m)[...] = np.where(
            part.of(self.backed) >= cfg.backed_weight, tolerance, np.float32(-1))
        part.of(self._far_limit_m)[...] = self._far_limits(part, tolerance)

    def _far_limits(self, part: _PartOfGrid, tolerance: FloatArray) -> FloatArray:
        """The farthest mode of ``min_weight`` with ``far_weight`` of the returns at or
        beyond it, less its tolerance, in the cells of ``part``; inf where the cell is open,
        has no such mode, or has learned nothing yet."""
        cfg = self.config
        ranges, weights = part.of(self.range_m), part.of(self.weight)
        empty_weight = part.of(self.empty_weight)
        beyond = np.repeat(empty_weight[None], cfg.modes, axis=0)
        for mode in range(cfg.modes):  # in place where it counts: no (K, C) temporaries
            np.add(beyond, weights[mode], out=beyond, where=ranges[mode] >= ranges)
        # The limit of the farthest such mode (the larger limit where a nearer mode is wider).
        limit = np.where((beyond >= cfg.far_weight) & (weights >= cfg.min_weight),
                         ranges - tolerance, -np.inf).max(axis=0)
        is_open = ((empty_weight >= cfg.open_weight) | ~np.isfinite(limit)
                   | (part.of(self.observations) == 0))
        return np.where(is_open, np.inf, limit).astype(np.float32)

    def _has_neighbours(self, cell: npt.NDArray[np.int64], range_m: FloatArray) -> BoolArray:
        """Whether each candidate has ``min_neighbours`` other candidates near it.

        Counted on the cell grid rather than in 3-D: all candidates of an adjacent cell count
        when their range interval comes within the radius of the point's range, and the
        other candidates of its own cell when they all lie within the radius. A dust echo
        hangs in front of whatever it hides; a vehicle's points have neighbours at about their
        own range. Cheap next to a k-d tree over the 20,000 points of a truck close by.
        """
        cfg = self.config
        rows, columns = cfg.rows, cfg.azimuth_columns
        radius = np.maximum(np.float32(cfg.neighbour_radius_m),
                            range_m * np.float32(math.tan(math.radians(cfg.neighbour_angle_deg))))
        count = np.bincount(cell, minlength=self.cell_count)
        nearest = np.full(self.cell_count, np.inf, np.float32)
        farthest = np.full(self.cell_count, -np.inf, np.float32)
        np.minimum.at(nearest, cell, range_m)
        np.maximum.at(farthest, cell, range_m)
        row, column = np.divmod(cell, columns)
        neighbours = np.where(farthest[cell] - nearest[cell] <= radius, count[cell] - 1, 0)
        # Along the ring first: most points are done after two cells and leave the loop.
        short = np.flatnonzero(neighbours < cfg.min_neighbours)
        for d_row, d_column in ((0, -1), (0, 1), (-1, 0), (1, 0), (-1, -1), (-1, 1), (1, -1),
                                (1, 1)):
            short = short[neighbours[short] < cfg.min_neighbours]
            if short.size == 0:
                break
            other_row = row[short] + d_row
            inside = (other_row >= 0) & (other_row < rows)
            other = (np.clip(other_row, 0, rows - 1) * columns
                     + (column[short] + d_column) % columns)
            r, rad = range_m[short], radius[short]
            close = inside & (nearest[other] <= r + rad) & (farthest[other] >= r - rad)
            neighbours[short] += np.where(close, count[other], 0)
        return neighbours >= cfg.min_neighbours
