"""Livox SDK2 point-data UDP packets (HAP, Mid-360) and ``livox_ros_driver2`` messages.

No maintained Python decoder for the SDK2 point-data protocol exists, so this module
implements it with NumPy from the published layout (Livox-SDK2 ``livox_lidar_def.h``,
``LivoxLidarEthernetPacket``), all little-endian:

==========  ======  ==============================================================
offset      type    field
==========  ======  ==============================================================
0           u8      version (0)
1           u16     length: whole UDP payload [bytes]
3           u16     time_interval: first to last point of the packet [0.1 us]
5           u16     dot_num: number of points
7           u16     udp_cnt
9           u8      frame_cnt
10          u8      data_type: 1 Cartesian high (int32 mm), 2 Cartesian low (int16 cm)
11          u8      time_type
12          u8[12]  reserved
24          u32     crc32 (not checked here)
28          u64     timestamp [ns]
36          ...     points: x, y, z, reflectivity u8, tag u8 (14 or 8 bytes each)
==========  ======  ==============================================================

Point ``i`` was measured at ``timestamp + i * time_interval * 100 / dot_num`` ns, as
``livox_ros_driver2`` computes it. The packet carries no line number; like the driver,
``line = i % line_count`` (Mid-360: 4, HAP: 6).
"""

from __future__ import annotations

import struct
import zlib
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from .errors import PacketError
from .frame import POINT_DTYPE, Frame
from .udp import UdpPacketReceiver

HEADER_SIZE = 36
"""Size of the SDK2 point-data packet header [bytes]."""
PROTOCOL_VERSION = 0
CARTESIAN_HIGH = 1
"""data_type of int32 x, y, z in millimetres (14 bytes a point)."""
CARTESIAN_LOW = 2
"""data_type of int16 x, y, z in centimetres (8 bytes a point)."""

_HEADER = struct.Struct('<BHHHHBBB12sIQ')
_POINT_DTYPES: dict[int, tuple[np.dtype[np.void], float]] = {
    CARTESIAN_HIGH: (
        np.dtype([('x', '<i4'), ('y', '<i4'), ('z', '<i4'), ('reflectivity', 'u1'),
                  ('tag', 'u1')]),
        1e-3,
    ),
    CARTESIAN_LOW: (
        np.dtype([('x', '<i2'), ('y', '<i2'), ('z', '<i2'), ('reflectivity', 'u1'),
                  ('tag', 'u1')]),
        1e-2,
    ),
}

DROP_SHORT = 'short'
DROP_BAD_LENGTH = 'bad_length'
DROP_UNKNOWN_DATA_TYPE = 'unknown_data_type'
DROP_VERSION = 'version_mismatch'
DROP_LATE = 'late_packet'

LIVOX_CUSTOM_MSG = """\
std_msgs/Header header
uint64 timebase
uint32 point_num
uint8 lidar_id
uint8[3] rsvd
CustomPoint[] points
"""
"""Definition of ``livox_ros_driver2/msg/CustomMsg``."""

LIVOX_CUSTOM_POINT = """\
uint32 offset_time
float32 x
float32 y
float32 z
uint8 reflectivity
uint8 tag
uint8 line
"""
"""Definition of ``livox_ros_driver2/msg/CustomPoint`` (offset_time in ns from timebase)."""


@dataclass(frozen=True)
class LivoxPacket:
    """One decoded point-data packet.

    Attributes:
        timestamp_ns: Time of the first point [ns, sensor clock].
        time_interval_ns: First to last point of the packet [ns].
        data_type: 1 (Cartesian high) or 2 (Cartesian low).
        time_type: Clock source (0 none, 1 PTP/gPTP, 2 GPS).
        udp_cnt: Packet counter.
        frame_cnt: Frame counter.
        points: ``POINT_DTYPE`` array: x, y, z [m], reflectivity as intensity, line as
            ring, time [s] from ``timestamp_ns``.
        tag: Per-point Livox tag byte.

    """

    timestamp_ns: int
    time_interval_ns: int
    data_type: int
    time_type: int
    udp_cnt: int
    frame_cnt: int
    points: npt.NDArray[np.void]
    tag: npt.NDArray[np.uint8]


def _packet_problem(payload: bytes) -> str | None:
    if len(payload) < HEADER_SIZE:
        return DROP_SHORT
    version, length, _, dot_num, _, _, data_type, *_ = _HEADER.unpack_from(payload)
    if version != PROTOCOL_VERSION:
        return DROP_VERSION
    if data_type not in _POINT_DTYPES:
        return DROP_UNKNOWN_DATA_TYPE
    size = HEADER_SIZE + dot_num * _POINT_DTYPES[data_type][0].itemsize
    if length != len(payload) or length != size:
        return DROP_BAD_LENGTH
    return None


def decode_livox_packet(payload: bytes, *, line_count: int = 1) -> LivoxPacket:
    """Decode one SDK2 point-data UDP payload.

    Args:
        payload: The UDP payload.
        line_count: Scan lines of the sensor, for the ``ring`` field (Mid-360 4, HAP 6).

    Raises:
        PacketError: If the payload is short, its length field disagrees with its size
            or point count, its version is not 0, or its data_type is not 1 or 2.

    """
    payload = bytes(payload)
    if (problem := _packet_problem(payload)) is not None:
        head = payload[:HEADER_SIZE].hex()
        msg = f'Livox packet rejected ({problem}): {len(payload)} bytes, header {head!r}'
        raise PacketError(msg)
    (_, _, interval, dot_num, udp_cnt, frame_cnt, data_type, time_type, _, _,
     stamp) = _HEADER.unpack_from(payload)
    raw_dtype, scale = _POINT_DTYPES[data_type]
    raw = np.frombuffer(payload, dtype=raw_dtype, count=dot_num, offset=HEADER_SIZE)
    points = np.zeros(dot_num, dtype=POINT_DTYPE)
    for axis in ('x', 'y', 'z'):
        points[axis] = raw[axis].astype(np.float64) * scale
    points['intensity'] = raw['reflectivity']
    index = np.arange(dot_num)
    points['ring'] = index % max(line_count, 1)
    interval_ns = interval * 100
    if dot_num:
        points['time'] = index * (interval_ns * 1e-9 / dot_num)
    return LivoxPacket(stamp, interval_ns, data_type, time_type, udp_cnt, frame_cnt, points,
                       raw['tag'].copy())


def encode_livox_packet(
    xyz_m: npt.ArrayLike,
    *,
    timestamp_ns: int,
    time_interval_ns: int = 0,
    reflectivity: npt.ArrayLike | None = None,
    tag: npt.ArrayLike | None = None,
    data_type: int = CARTESIAN_HIGH,
    udp_cnt: int = 0,
    frame_cnt: int = 0,
    time_type: int = 0,
) -> bytes:
    """Encode points [m] as one SDK2 point-data UDP payload (for tests and simulation).

    Coordinates are rounded to mm (high) or cm (low). The crc32 field holds zlib's CRC-32
    of the timestamp and point bytes; this module does not check it on decoding.

    Raises:
        PacketError: On an unknown data_type, a wrong shape, or values out of range.

    """
    if data_type not in _POINT_DTYPES:
        msg = f'data_type must be 1 or 2, got {data_type!r}'
        raise PacketError(msg)
    xyz = np.asarray(xyz_m, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        msg = f'xyz_m must have shape (N, 3), got {xyz.shape!r}'
        raise PacketError(msg)
    raw_dtype, scale = _POINT_DTYPES[data_type]
    limit = np.iinfo(raw_dtype['x']).max
    counts = np.rint(xyz / scale)
    if counts.size and np.abs(counts).max() > limit:
        msg = f'Coordinates up to {np.abs(xyz).max()!r} m do not fit data_type {data_type!r}'
        raise PacketError(msg)
    raw = np.zeros(xyz.shape[0], dtype=raw_dtype)
    for column, axis in enumerate(('x', 'y', 'z')):
        raw[axis] = counts[:, column]
    raw['reflectivity'] = 0 if reflectivity is None else reflectivity
    raw['tag'] = 0 if tag is None else tag
    body = struct.pack('<Q', timestamp_ns) + raw.tobytes()
    length = HEADER_SIZE + raw.nbytes
    head = struct.pack('<BHHHHBBB12sI', PROTOCOL_VERSION, length, time_interval_ns // 100,
                       xyz.shape[0], udp_cnt & 0xFFFF, frame_cnt & 0xFF, data_type, time_type,
                       bytes(12), zlib.crc32(body))
    return head + body


class LivoxFrameAssembler:
    """Group Livox packets into frames of ``frame_period_s`` by packet timestamp.

    A frame holds the packets whose timestamps fall in one period
    ``[k * period, (k + 1) * period)``; its stamp is its first packet's timestamp. It is
    emitted when a packet of a later period arrives (or on :meth:`finish`). Malformed
    packets and packets older than the current frame are counted in :attr:`dropped`.
    """

    def __init__(
        self,
        frame_period_s: float = 0.1,
        *,
        frame_id: str = 'livox',
        line_count: int = 1,
    ) -> None:
        """Create an empty assembler.

        Raises:
            PacketError: If ``frame_period_s`` is not positive.

        """
        if not frame_period_s > 0:
            msg = f'frame_period_s must be positive, got {frame_period_s!r}'
            raise PacketError(msg)
        self.period_ns = round(frame_period_s * 1e9)
        self.frame_id = frame_id
        self.line_count = line_count
        self._packets: list[LivoxPacket] = []
        self._bin: int | None = None
        self._dropped: Counter[str] = Counter()

    @property
    def dropped(self) -> Mapping[str, int]:
        """Packets dropped so far, by reason (a copy)."""
        return dict(self._dropped)

    def feed(self, payload: bytes) -> list[Frame]:
        """Add one UDP payload; return the frames (zero or one) it completed."""
        if (problem := _packet_problem(bytes(payload))) is not None:
            self._dropped[problem] += 1
            return []
        packet = decode_livox_packet(payload, line_count=self.line_count)
        index = packet.timestamp_ns // self.period_ns
        if self._bin is not None and index < self._bin:
            self._dropped[DROP_LATE] += 1
            return []
        frames = self.finish() if self._bin is not None and index > self._bin else []
        self._bin = index
        self._packets.append(packet)
        return frames

    def finish(self) -> list[Frame]:
        """Emit the frame being assembled, if any."""
        if not self._packets:
            return []
        packets, self._packets, self._bin = self._packets, [], None
        stamp_ns = min(packet.timestamp_ns for packet in packets)
        parts = []
        for packet in packets:
            part = packet.points.copy()
            part['time'] = (packet.timestamp_ns - stamp_ns) * 1e-9 + part['time'].astype(
                np.float64)
            parts.append(part)
        return [Frame(stamp_ns, np.concatenate(parts), self.frame_id)]


def custom_msg_to_frame(msg: Any) -> Frame:
    """Convert a ``livox_ros_driver2/msg/CustomMsg`` (rclpy or rosbags) into a Frame.

    The stamp is ``timebase`` [ns] (the header stamp where timebase is 0); per-point
    ``offset_time`` [ns from timebase] becomes ``time`` [s]; ``line`` becomes ``ring``.
    """
    stamp_ns = int(msg.timebase)
    if stamp_ns == 0:
        stamp_ns = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
    points_in = msg.points
    points = np.zeros(len(points_in), dtype=POINT_DTYPE)
    if len(points_in):
        table = np.array(
            [(p.x, p.y, p.z, p.reflectivity, p.line, p.offset_time) for p in points_in],
            dtype=np.float64,
        )
        for column, name in enumerate(('x', 'y', 'z', 'intensity', 'ring')):
            points[name] = table[:, column]
        points['time'] = table[:, 5] * 1e-9
    finite = np.isfinite(points['x']) & np.isfinite(points['y']) & np.isfinite(points['z'])
    return Frame(stamp_ns, points[finite], str(msg.header.frame_id))


def frame_to_custom_msg(frame: Frame, typestore: Any, *, lidar_id: int = 0) -> Any:
    """Build a rosbags ``livox_ros_driver2/msg/CustomMsg`` from a Frame.

    ``typestore`` must have the Livox types registered (see
    :func:`lidar_fhwa.io.bags.ingest_typestore`). Negative or sub-nanosecond times are
    clipped and rounded to whole ns.
    """
    types = typestore.types
    point_type = types['livox_ros_driver2/msg/CustomPoint']
    offsets = np.clip(np.rint(frame.points['time'].astype(np.float64) * 1e9), 0, 2**32 - 1)
    intensity = np.clip(np.rint(frame.points['intensity']), 0, 255).astype(int)
    points = [
        point_type(offset_time=int(offset), x=float(p['x']), y=float(p['y']), z=float(p['z']),
                   reflectivity=int(refl), tag=0, line=int(p['ring']) & 0xFF)
        for p, offset, refl in zip(frame.points, offsets, intensity, strict=True)
    ]
    sec, nanosec = divmod(frame.stamp_ns, 1_000_000_000)
    header = types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec),
        frame_id=frame.frame_id,
    )
    return types['livox_ros_driver2/msg/CustomMsg'](
        header=header, timebase=frame.stamp_ns, point_num=len(points), lidar_id=lidar_id,
        rsvd=np.zeros(3, dtype=np.uint8), points=points,
    )


class LivoxUdpReceiver(UdpPacketReceiver):
    """Livox SDK2 point-data packets from a non-blocking UDP socket, assembled into frames."""

    def __init__(
        self,
        host: str,
        port: int,
        *,
        frame_period_s: float = 0.1,
        receive_buffer_bytes: int = 4 * 1024 * 1024,
    ) -> None:
        """Bind the socket. Raises PacketError if it cannot be bound."""
        self.assembler = LivoxFrameAssembler(frame_period_s=frame_period_s)
        super().__init__(host, port, receive_buffer_bytes=receive_buffer_bytes)

    def _feed(self, stamp_s: float, payload: bytes) -> list[Frame]:
        del stamp_s  # Livox packets carry their own timestamp
        return self.assembler.feed(payload)

    @property
    def dropped(self) -> Mapping[str, int]:
        """Payloads dropped so far, by reason."""
        return self.assembler.dropped
