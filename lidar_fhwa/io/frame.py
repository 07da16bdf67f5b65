"""The frame record shared by every ingest path, and its point layout.

``POINT_DTYPE`` is the ``velodyne_pointcloud`` layout: x, y, z and intensity as
float32, ring as uint16, and time as float32 seconds *relative to the frame stamp*.
Absolute point times are ``stamp_ns * 1e-9 + time.astype(np.float64)``: convert the
float32 offsets to float64 before adding the stamp (NumPy 2 would otherwise compute
the sum in float32, whose resolution at today's epoch seconds is 128 s).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .errors import PointCloudError

POINT_DTYPE = np.dtype(
    {
        'names': ['x', 'y', 'z', 'intensity', 'ring', 'time'],
        'formats': ['<f4', '<f4', '<f4', '<f4', '<u2', '<f4'],
        'offsets': [0, 4, 8, 12, 16, 18],
        'itemsize': 22,
    },
)
"""Point layout: x, y, z [m], intensity, ring (laser/line index), time [s from stamp]."""

SENSOR_FIELD = 'sensor'
"""A merged cloud's extra uint8 field: the index of the sensor each point came from, so that
each sensor's points meet their own background model."""
MERGED_POINT_DTYPE = np.dtype(
    {
        'names': [*POINT_DTYPE.names, SENSOR_FIELD],
        'formats': [*(POINT_DTYPE.fields[name][0] for name in POINT_DTYPE.names), '<u1'],
        'offsets': [*(POINT_DTYPE.fields[name][1] for name in POINT_DTYPE.names),
                    POINT_DTYPE.itemsize],
        'itemsize': POINT_DTYPE.itemsize + 1,
    },
)
"""Point layout of a merged cloud of several sensors: ``POINT_DTYPE`` and the sensor index."""

INTENSITY_FIELDS = ('intensity', 'reflectivity', 'i')
RING_FIELDS = ('ring', 'line', 'channel')
TIME_FIELDS = ('time', 't', 'timestamp', 'offset_time')
ABSOLUTE_NS_MIN = 1e15
"""Point times from here up are absolute nanoseconds (1e15 ns is 11.6 days past the epoch;
no relative offset in ns comes near it)."""
ABSOLUTE_S_MIN = 1e8
"""Floating point times from here up are absolute seconds (1e8 s is March 1973)."""


@dataclass(frozen=True)
class Frame:
    """One sensor frame (scan).

    Attributes:
        stamp_ns: Time of the first point [ns since the epoch, sensor or host clock].
        points: 1-D array of ``POINT_DTYPE``; ``time`` is relative to ``stamp_ns`` [s].
        frame_id: TF frame the coordinates are expressed in.

    """

    stamp_ns: int
    points: npt.NDArray[np.void]
    frame_id: str

    def __post_init__(self) -> None:
        """Check the point array once, at the boundary."""
        if self.points.dtype != POINT_DTYPE or self.points.ndim != 1:
            msg = (
                f'Frame points must be a 1-D POINT_DTYPE array, got dtype {self.points.dtype!r} '
                f'with shape {self.points.shape!r}'
            )
            raise PointCloudError(msg)

    def __len__(self) -> int:
        """Return the number of points."""
        return int(self.points.shape[0])

    @property
    def stamp_s(self) -> float:
        """Frame stamp [s since the epoch] as float64."""
        return self.stamp_ns * 1e-9

    def xyz(self) -> npt.NDArray[np.float64]:
        """Return the coordinates as an (N, 3) float64 array [m]."""
        return np.stack(
            [self.points['x'], self.points['y'], self.points['z']], axis=1,
        ).astype(np.float64)

    def point_times_s(self) -> npt.NDArray[np.float64]:
        """Return absolute per-point times [s since the epoch] as float64."""
        return self.stamp_s + self.points['time'].astype(np.float64)


def _first_field(points: npt.NDArray[np.void], candidates: tuple[str, ...]) -> str | None:
    names = points.dtype.names or ()
    return next((name for name in candidates if name in names), None)


def _scalar_field(points: npt.NDArray[np.void], name: str) -> npt.NDArray[np.generic]:
    values = points[name]
    if values.ndim > 1:
        # A sub-array field (PointField count > 1): use its first element.
        values = values.reshape(values.shape[0], -1)[:, 0]
    return values


def _relative_time_s(
    times: npt.NDArray[np.generic], stamp_ns: int | None,
) -> npt.NDArray[np.float64]:
    """Point times [s] relative to the stamp (see :func:`to_point_frame` for the rules)."""
    integer = np.issubdtype(times.dtype, np.integer)
    values = times.astype(np.int64 if integer else np.float64)
    finite = np.isfinite(values)
    peak = float(np.abs(values[finite]).max()) if finite.any() else 0.0
    if peak < (ABSOLUTE_NS_MIN if integer else ABSOLUTE_S_MIN):
        return values * 1e-9 if integer else values
    first = values[np.argmax(finite)]
    if peak < ABSOLUTE_NS_MIN:  # floating absolute seconds
        if stamp_ns is None:
            return values - first
        seconds, nanoseconds = divmod(int(stamp_ns), 1_000_000_000)
        return (values - seconds) - nanoseconds * 1e-9
    # Absolute nanoseconds: subtract in integers, so the only error left in a float64
    # field is the driver's own rounding (256 ns steps at today's epoch).
    reference = int(first) if stamp_ns is None else int(stamp_ns)
    ns = np.where(finite, values, 0).astype(np.int64) - reference
    return np.where(finite, ns * 1e-9, np.nan)


def _finite_rows(points: npt.NDArray[np.void]) -> npt.NDArray[np.bool_]:
    """Rows whose x, y and z are finite as float32 (the dtype they are kept in)."""
    finite = np.ones(points.shape[0], dtype=bool)
    for axis in ('x', 'y', 'z'):
        with np.errstate(over='ignore'):
            finite &= np.isfinite(_scalar_field(points, axis).astype(np.float32, copy=False))
    return finite


def to_point_frame(
    points: npt.NDArray[np.void],
    *,
    stamp_ns: int | None = None,
) -> tuple[npt.NDArray[np.void], int]:
    """Convert any structured point array into a 1-D ``POINT_DTYPE`` array.

    Fields are taken by name: x, y, z (required); intensity from ``intensity``,
    ``reflectivity`` or ``i``; ring from ``ring``, ``line`` or ``channel``; time from
    ``time``, ``t``, ``timestamp`` or ``offset_time``. Integer time fields are taken as
    nanoseconds (Ouster ``t``, Livox ``offset_time``), floating ones as seconds, both
    relative to the frame stamp; except that values no relative time can reach are
    absolute times since the epoch: from :data:`ABSOLUTE_NS_MIN` up they are
    nanoseconds (livox_ros_driver2's float64 ``timestamp``), floating ones from
    :data:`ABSOLUTE_S_MIN` up seconds (Hesai, RoboSense ``timestamp``). Absolute times are
    made relative to ``stamp_ns``, or without it to the first point's time (which is
    livox_ros_driver2's header stamp). Missing fields are filled with 0. Organised (2-D)
    arrays are flattened row by row. Rows with a non-finite x, y or z are dropped.

    Args:
        points: Structured array with at least x, y and z fields.
        stamp_ns: The frame's header stamp [ns since the epoch]; used only for absolute
            point times.

    Returns:
        The converted points and the number of rows dropped for non-finite coordinates.

    Raises:
        PointCloudError: If the array is not structured or lacks x, y or z.

    """
    names = points.dtype.names
    if names is None:
        msg = f'Expected a structured point array, got dtype {points.dtype!r}'
        raise PointCloudError(msg)
    if missing := [axis for axis in ('x', 'y', 'z') if axis not in names]:
        msg = f'Point array lacks field(s) {missing!r}; it has {list(names)!r}'
        raise PointCloudError(msg)
    flat = points.reshape(-1)
    out = np.zeros(flat.shape[0], dtype=POINT_DTYPE)
    for axis in ('x', 'y', 'z'):
        out[axis] = _scalar_field(flat, axis)
    if (name := _first_field(flat, INTENSITY_FIELDS)) is not None:
        out['intensity'] = _scalar_field(flat, name)
    if (name := _first_field(flat, RING_FIELDS)) is not None:
        out['ring'] = _scalar_field(flat, name)
    if (name := _first_field(flat, TIME_FIELDS)) is not None:
        out['time'] = _relative_time_s(_scalar_field(flat, name), stamp_ns)
    finite = _finite_rows(out)
    dropped = int(finite.size - np.count_nonzero(finite))
    if dropped:
        out = out[finite]
    return out, dropped


def sensor_indices(points: npt.NDArray[np.void]) -> npt.NDArray[np.uint8] | None:
    """The ``sensor`` field of a merged cloud, for the rows :func:`to_point_frame` keeps.

    Call it on an array :func:`to_point_frame` accepted.

    Returns:
        (N,) sensor index of each kept row, or None where the cloud has no such field.

    """
    if SENSOR_FIELD not in (points.dtype.names or ()):
        return None
    flat = points.reshape(-1)
    return _scalar_field(flat, SENSOR_FIELD).astype(np.uint8)[_finite_rows(flat)]


def with_sensor_field(points: npt.NDArray[np.void],
                      sensor: npt.NDArray[np.uint8]) -> npt.NDArray[np.void]:
    """``POINT_DTYPE`` points as ``MERGED_POINT_DTYPE``, from sensor ``sensor`` (per point)."""
    out = np.empty(len(points), dtype=MERGED_POINT_DTYPE)
    for name in POINT_DTYPE.names:
        out[name] = points[name]
    out[SENSOR_FIELD] = sensor
    return out
