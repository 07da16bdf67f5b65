"""Point sources named by one string, as the ingest node's `sources` parameter holds them.

    bag:PATH[#TOPIC]          ROS 2 (sqlite3, mcap) or ROS 1 bag; point topic auto-detected
    pcap:PATH                 Velodyne packets in a pcap file
    velodyne_udp:HOST:PORT    live Velodyne packets
    livox_udp:HOST:PORT       live Livox SDK2 point-data packets
    topic:NAME                a live sensor_msgs/PointCloud2 topic (the node subscribes)

Finite sources (bag, pcap) yield `SourceItem`s in recorded order; live UDP sources are polled.
A live topic is no object here: the node subscribes to it and converts each message.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from .bags import open_point_source
from .errors import IngestConfigError
from .frame import Frame
from .livox import LivoxUdpReceiver
from .velodyne import VelodyneConfig, VelodyneUdpReceiver, read_velodyne_pcap

SOURCE_KINDS = ('bag', 'pcap', 'velodyne_udp', 'livox_udp', 'topic')


@dataclass(frozen=True)
class SourceSpec:
    kind: str
    location: str  # path, host, or topic name
    port: int = 0
    topic: str | None = None  # the bag topic to read, when a bag has several

    @property
    def finite(self) -> bool:
        return self.kind in ('bag', 'pcap')


def parse_source(text: str) -> SourceSpec:
    """Parse `KIND:LOCATION`; raises IngestConfigError naming the text."""
    kind, sep, rest = text.partition(':')
    if not sep or kind not in SOURCE_KINDS or not rest:
        msg = f'source must be KIND:LOCATION with KIND one of {SOURCE_KINDS!r}, got {text!r}'
        raise IngestConfigError(msg)
    if kind == 'bag':
        path, _, topic = rest.partition('#')
        return SourceSpec(kind, path, topic=topic or None)
    if kind in ('velodyne_udp', 'livox_udp'):
        host, _, port = rest.rpartition(':')
        if not host or not port.isdigit() or not 0 <= int(port) <= 65535:
            msg = f'{kind} source must be {kind}:HOST:PORT, got {text!r}'
            raise IngestConfigError(msg)
        return SourceSpec(kind, host, port=int(port))
    return SourceSpec(kind, rest)


@dataclass(frozen=True)
class SourceItem:
    """One frame of a source, or why one was lost; `recv_ns` paces a replay."""

    recv_ns: int
    frame: Frame | None
    error: str | None = None


def iter_finite_source(spec: SourceSpec, velodyne: VelodyneConfig) -> Iterator[SourceItem]:
    """Items of a bag or pcap source. Raises BagError or PacketError when it cannot be opened."""
    if spec.kind == 'bag':
        with open_point_source(Path(spec.location), topic=spec.topic, velodyne=velodyne) as bag:
            for item in bag.frames():
                yield SourceItem(item.recv_ns, item.frame, item.error)
    elif spec.kind == 'pcap':
        for frame in read_velodyne_pcap(spec.location, velodyne):
            yield SourceItem(frame.stamp_ns, frame)
    else:
        msg = f'{spec.kind!r} is a live source, not a finite one'
        raise IngestConfigError(msg)


def iter_recorded_sources(
    specs: Sequence[SourceSpec], velodyne: VelodyneConfig
) -> Iterator[tuple[int, SourceItem]]:
    """Items of several recorded sensors in receive-time order, each with its sensor index."""
    def stream(index: int, spec: SourceSpec) -> Iterator[tuple[int, int, SourceItem]]:
        # A function, not a nested generator expression: that would read `index` late,
        # when every stream's index is the last one.
        return ((item.recv_ns, index, item) for item in iter_finite_source(spec, velodyne))

    streams = [stream(index, spec) for index, spec in enumerate(specs)]
    for _, index, item in heapq.merge(*streams, key=lambda entry: entry[:2]):
        yield index, item


class LiveSource(Protocol):
    @property
    def dropped(self) -> Mapping[str, int]: ...

    def poll(self, timeout_s: float = 0.0) -> list[Frame]: ...

    def close(self) -> None: ...


def open_live_source(spec: SourceSpec, velodyne: VelodyneConfig) -> LiveSource:
    """Bind the socket of a live UDP source. Raises PacketError when it cannot."""
    if spec.kind == 'velodyne_udp':
        return VelodyneUdpReceiver(spec.location, spec.port, velodyne)
    if spec.kind == 'livox_udp':
        return LivoxUdpReceiver(spec.location, spec.port)
    msg = f'{spec.kind!r} is not a live UDP source'
    raise IngestConfigError(msg)
