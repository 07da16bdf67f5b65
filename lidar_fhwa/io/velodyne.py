"""Velodyne VLP-32C, VLP-16 and HDL-32E packets: scans, streams, pcap files and UDP.

Decoding is done by ``velodyne_decoder`` (Martin Valgur, BSD-3-Clause); this module
only validates raw payloads, counts the ones it drops, and turns the decoder's output
into :class:`~lidar_fhwa.io.frame.Frame` records. Frame stamps are host time [ns] of the
first point; per-point ``time`` is relative to it [s].
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import dpkt
import numpy as np
import numpy.typing as npt
import velodyne_decoder as vd

from .errors import IngestConfigError, PacketError
from .frame import POINT_DTYPE, Frame
from .udp import UdpPacketReceiver

PACKET_SIZE = 1206
"""Size of a Velodyne data packet's UDP payload [bytes]."""
DATA_PORT = 2368
"""Default UDP port of Velodyne data packets (position packets use 8308)."""

_BLOCK_FLAG = b'\xff\xee'
_UDP_HEADER_SIZE = 8
_BLOCK_STRIDE = 100
_RETURN_MODES = frozenset({0x37, 0x38, 0x39})  # strongest, last, dual
FACTORY_MODELS: dict[int, str] = {0x21: 'HDL-32E', 0x22: 'VLP-16', 0x28: 'VLP-32C'}
"""Factory byte (payload offset 1205) of each supported model."""
_MODELS: dict[str, Any] = {
    'HDL-32E': vd.Model.HDL32E,
    'VLP-16': vd.Model.VLP16,
    'VLP-32C': vd.Model.VLP32C,
}

DROP_WRONG_SIZE = 'wrong_size'
DROP_BAD_BLOCK_FLAG = 'bad_block_flag'
DROP_UNKNOWN_FACTORY = 'unknown_factory_byte'
DROP_BAD_RETURN_MODE = 'bad_return_mode'
DROP_MODEL_MISMATCH = 'model_mismatch'
DROP_DECODER_ERROR = 'decoder_error'


def _model_key(model: str) -> str:
    key = model.upper().replace('_', '-').replace(' ', '')
    return {'HDL32E': 'HDL-32E', 'VLP16': 'VLP-16', 'VLP32C': 'VLP-32C'}.get(key, key)


@dataclass(frozen=True)
class VelodyneConfig:
    """Decoder settings.

    Attributes:
        model: ``'VLP-32C'``, ``'VLP-16'`` or ``'HDL-32E'`` (``'VLP32C'`` etc. accepted);
            None detects the model from each stream's first packet's factory byte.
        min_range_m: Returns nearer than this are dropped [m].
        max_range_m: Returns farther than this are dropped [m].
        frame_id: TF frame of the decoded points.

    """

    model: str | None = None
    min_range_m: float = 0.1
    max_range_m: float = 200.0
    frame_id: str = 'velodyne'

    def __post_init__(self) -> None:
        """Check values once."""
        if self.model is not None and _model_key(self.model) not in _MODELS:
            msg = f'VelodyneConfig.model {self.model!r} is not one of {sorted(_MODELS)!r}'
            raise IngestConfigError(msg)
        if not 0.0 <= self.min_range_m < self.max_range_m:
            msg = (
                f'VelodyneConfig needs 0 <= min_range_m < max_range_m, got '
                f'{self.min_range_m!r} and {self.max_range_m!r}'
            )
            raise IngestConfigError(msg)

    @property
    def model_name(self) -> str | None:
        """Canonical model name, or None for auto-detection."""
        return None if self.model is None else _model_key(self.model)

    def decoder_config(self) -> Any:
        """Return the ``velodyne_decoder.Config`` these settings stand for."""
        config = vd.Config(min_range=self.min_range_m, max_range=self.max_range_m)
        if self.model_name is not None:
            config.model = _MODELS[self.model_name]
        return config


def check_packet(payload: bytes, model: str | None = None) -> str | None:
    """Return why ``payload`` is not a usable Velodyne data packet, or None if it is.

    Args:
        payload: UDP payload.
        model: Canonical model name the packet must come from, or None for any.

    """
    if len(payload) != PACKET_SIZE:
        return DROP_WRONG_SIZE
    if any(payload[i:i + 2] != _BLOCK_FLAG for i in range(0, 1200, _BLOCK_STRIDE)):
        return DROP_BAD_BLOCK_FLAG
    packet_model = FACTORY_MODELS.get(payload[1205])
    if packet_model is None:
        return DROP_UNKNOWN_FACTORY
    if payload[1204] not in _RETURN_MODES:
        return DROP_BAD_RETURN_MODE
    if model is not None and packet_model != model:
        return DROP_MODEL_MISMATCH
    return None


def _to_frame(stamp: Any, cloud: npt.NDArray[np.void], frame_id: str) -> Frame:
    """Turn the decoder's (TimePair, PCL-struct array) into a Frame."""
    host_ns = round(float(stamp.host) * 1e9)
    points = np.zeros(cloud.shape[0], dtype=POINT_DTYPE)
    if cloud.shape[0] == 0:
        return Frame(host_ns, points, frame_id)
    offsets_s = cloud['time'].astype(np.float64)  # relative to stamp.host, mostly negative
    first_s = float(offsets_s.min())
    for name in ('x', 'y', 'z', 'intensity', 'ring'):
        points[name] = cloud[name]
    points['time'] = offsets_s - first_s
    return Frame(host_ns + round(first_s * 1e9), points, frame_id)


def decode_scan_packets(
    packets: Sequence[tuple[float, bytes]],
    config: VelodyneConfig | None = None,
    *,
    frame_id: str | None = None,
) -> Frame:
    """Decode the packets of one ``velodyne_msgs/msg/VelodyneScan`` message.

    Args:
        packets: ``(stamp_s, payload)`` pairs: host stamp [s] and 1206-byte payload.
        config: Decoder settings (default: auto-detected model).
        frame_id: Frame id of the result (default: ``config.frame_id``).

    Raises:
        PacketError: If a packet is malformed or the decoder rejects the scan.

    """
    config = config or VelodyneConfig()
    vector = vd.PacketVector()
    for index, (stamp_s, payload) in enumerate(packets):
        data = bytes(payload)
        if (reason := check_packet(data, config.model_name)) is not None:
            factory = data[1205] if len(data) == PACKET_SIZE else None
            msg = (
                f'Scan packet {index} rejected ({reason}): {len(data)} bytes, '
                f'factory byte {factory!r}, configured model {config.model_name!r}'
            )
            raise PacketError(msg)
        vector.append(vd.VelodynePacket(float(stamp_s), data))
    try:
        stamp, cloud = vd.ScanDecoder(config.decoder_config()).decode(vector, as_pcl_structs=True)
    except (RuntimeError, ValueError) as err:
        msg = f'velodyne_decoder rejected a scan of {len(packets)} packets: {err}'
        raise PacketError(msg) from err
    return _to_frame(stamp, cloud, frame_id or config.frame_id)


class VelodynePacketStream:
    """Assemble frames from raw UDP payloads fed one at a time.

    Payloads that are not usable data packets (wrong size, such as 512- or 554-byte
    position packets, bad block flags, unknown factory byte, a model other than the
    stream's) are counted in :attr:`dropped` by reason, never raised.
    """

    def __init__(self, config: VelodyneConfig | None = None) -> None:
        """Create a stream; the model is locked by config or by the first good packet."""
        self.config = config or VelodyneConfig()
        self._model = self.config.model_name
        self._decoder = vd.StreamDecoder(self.config.decoder_config())
        self._dropped: Counter[str] = Counter()
        self.packets = 0
        """Number of payloads accepted into the decoder."""

    @property
    def dropped(self) -> Mapping[str, int]:
        """Payloads dropped so far, by reason (a copy)."""
        return dict(self._dropped)

    @property
    def dropped_total(self) -> int:
        """Total number of payloads dropped so far."""
        return sum(self._dropped.values())

    def feed(self, stamp_s: float, payload: bytes) -> list[Frame]:
        """Feed one UDP payload received at host time ``stamp_s`` [s].

        Returns:
            The frames (zero or one) this packet completed.

        """
        data = bytes(payload)
        if (reason := check_packet(data, self._model)) is not None:
            self._dropped[reason] += 1
            return []
        self._model = FACTORY_MODELS[data[1205]]
        try:
            result = self._decoder.decode(float(stamp_s), data, True)
        except (RuntimeError, ValueError):
            self._dropped[DROP_DECODER_ERROR] += 1
            return []
        self.packets += 1
        return [] if result is None else [_to_frame(*result, self.config.frame_id)]

    def finish(self) -> list[Frame]:
        """Flush the partial frame held by the decoder."""
        result = self._decoder.finish(True)
        if result is None or result[1].shape[0] == 0:
            return []
        return [_to_frame(*result, self.config.frame_id)]


def _pcap_reader(handle: Any, path: Path) -> Any:
    try:
        return dpkt.pcap.Reader(handle)
    except (ValueError, dpkt.dpkt.Error) as err:
        handle.seek(0)
        try:
            return dpkt.pcapng.Reader(handle)
        except (ValueError, dpkt.dpkt.Error):
            msg = f'{str(path)!r} is not a pcap or pcapng file: {err}'
            raise PacketError(msg) from err


def _udp_of(frame: bytes, datalink: int) -> Any:
    if datalink == dpkt.pcap.DLT_LINUX_SLL:
        packet: Any = dpkt.sll.SLL(frame)
    elif datalink in {dpkt.pcap.DLT_RAW, 101}:  # raw IP (101 is LINKTYPE_RAW)
        packet = dpkt.ip.IP(frame)
        return packet.data if isinstance(packet.data, dpkt.udp.UDP) else None
    else:
        packet = dpkt.ethernet.Ethernet(frame)
    ip = packet.data
    if not isinstance(ip, (dpkt.ip.IP, dpkt.ip6.IP6)):
        return None
    return ip.data if isinstance(ip.data, dpkt.udp.UDP) else None


def iter_pcap_udp(path: str | Path, port: int = DATA_PORT) -> Iterator[tuple[float, bytes]]:
    """Yield ``(capture_stamp_s, udp_payload)`` of the UDP packets to ``port`` in a pcap.

    Frames that do not parse and payloads shorter than their UDP length field (records
    cut short by the snap length or by a truncated file) are skipped; a truncated final
    record ends the iteration.

    Raises:
        PacketError: If the file is missing or is not a pcap/pcapng capture.

    """
    path = Path(path)
    try:
        handle = path.open('rb')
    except OSError as err:
        msg = f'Cannot open pcap file {str(path)!r}: {err}'
        raise PacketError(msg) from err
    with handle:
        reader = _pcap_reader(handle, path)
        datalink = reader.datalink()
        records = iter(reader)
        while True:
            try:
                stamp, frame = next(records)
            except StopIteration:
                return
            except (dpkt.dpkt.Error, ValueError, EOFError):
                return  # a record cut short: the capture ends here
            try:
                udp = _udp_of(frame, datalink)
            except (dpkt.dpkt.Error, ValueError):
                continue
            if udp is None or udp.dport != port:
                continue
            payload = bytes(udp.data)
            if len(payload) == udp.ulen - _UDP_HEADER_SIZE:  # else cut short by the capture
                yield float(stamp), payload


def read_velodyne_pcap(
    path: str | Path,
    config: VelodyneConfig | None = None,
    *,
    port: int = DATA_PORT,
) -> Iterator[Frame]:
    """Decode the Velodyne data packets of a pcap file into frames (host capture time).

    Position packets (port 8308) and other traffic are ignored; malformed data packets
    are skipped.

    Raises:
        PacketError: If the file is missing or is not a packet capture.

    """
    stream = VelodynePacketStream(config)
    for stamp_s, payload in iter_pcap_udp(path, port):
        yield from stream.feed(stamp_s, payload)
    yield from stream.finish()


class VelodyneUdpReceiver(UdpPacketReceiver):
    """Velodyne data packets from a non-blocking UDP socket, decoded into frames."""

    def __init__(
        self,
        host: str = '0.0.0.0',  # noqa: S104
        port: int = DATA_PORT,
        config: VelodyneConfig | None = None,
        *,
        receive_buffer_bytes: int = 4 * 1024 * 1024,
    ) -> None:
        """Bind the socket.

        Raises:
            PacketError: If the socket cannot be bound.

        """
        self.stream = VelodynePacketStream(config)
        super().__init__(host, port, receive_buffer_bytes=receive_buffer_bytes)

    def _feed(self, stamp_s: float, payload: bytes) -> list[Frame]:
        return self.stream.feed(stamp_s, payload)

    @property
    def dropped(self) -> Mapping[str, int]:
        """Payloads dropped so far, by reason."""
        return self.stream.dropped

    def finish(self) -> list[Frame]:
        """Flush the partial frame held by the decoder."""
        return self.stream.finish()
