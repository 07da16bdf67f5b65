"""Tests of Velodyne decoding against the real recordings."""

from __future__ import annotations

import socket
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from lidar_fhwa.io import (
    Frame,
    IngestConfigError,
    PacketError,
    VelodyneConfig,
    VelodynePacketStream,
    VelodyneUdpReceiver,
    decode_scan_packets,
    ingest_typestore,
    iter_pcap_udp,
    read_pcd,
    read_velodyne_pcap,
)
from lidar_fhwa.io.velodyne import check_packet

PCAP_POINTS = 30_596


def nebula_first_scan(bag: Path) -> list[tuple[float, bytes]]:
    from rosbags.highlevel import AnyReader

    with AnyReader([bag], default_typestore=ingest_typestore()) as reader:
        connection, _, raw = next(reader.messages())
        msg = reader.deserialize(raw, connection.msgtype)
    return [(p.stamp.sec + p.stamp.nanosec * 1e-9, p.data.tobytes()) for p in msg.packets]


def compare_to_reference(frame: Frame, reference_pcd: Path) -> tuple[float, float, float]:
    """Return (relative count difference, median, p90 nearest distance ref -> ours [m])."""
    reference = read_pcd(reference_pcd)
    ref_xyz = np.stack([reference[a] for a in ('x', 'y', 'z')], axis=1).astype(np.float64)
    distances, _ = cKDTree(frame.xyz()).query(ref_xyz)
    count = abs(len(frame) - len(reference)) / len(reference)
    return count, float(np.median(distances)), float(np.percentile(distances, 90))


def test_nebula_scan_matches_the_nebula_reference_decode(nebula_bag: Path) -> None:
    frame = decode_scan_packets(nebula_first_scan(nebula_bag), VelodyneConfig(model='VLP-32C'))
    count, median, p90 = compare_to_reference(frame, nebula_bag / 'reference_decode.pcd')
    assert count <= 0.01
    assert median <= 0.01
    assert p90 <= 0.03
    assert np.unique(frame.points['ring']).size == 32


def test_nebula_scan_stamp_is_the_first_point_and_times_are_relative(nebula_bag: Path) -> None:
    packets = nebula_first_scan(nebula_bag)
    frame = decode_scan_packets(packets)
    times = frame.points['time']
    assert times.min() == 0.0
    assert 0.04 < times.max() < 0.11
    # velodyne_decoder anchors the scan on the last packet's host stamp and dates the
    # points back from it by the sensor's own firing times.
    last_point_s = frame.stamp_s + float(times.max())
    assert packets[0][0] <= frame.stamp_s <= packets[-1][0]
    assert last_point_s == pytest.approx(packets[-1][0], abs=2e-3)


def test_scan_with_a_foreign_model_is_rejected(nebula_bag: Path) -> None:
    with pytest.raises(PacketError, match='model_mismatch.*40.*HDL-32E'):
        decode_scan_packets(nebula_first_scan(nebula_bag), VelodyneConfig(model='HDL32E'))


def test_config_rejects_unknown_models_and_ranges() -> None:
    with pytest.raises(IngestConfigError, match="'VLS-128'"):
        VelodyneConfig(model='VLS-128')
    with pytest.raises(IngestConfigError, match='5.0'):
        VelodyneConfig(min_range_m=5.0, max_range_m=1.0)


def block_azimuth_span_deg(payloads: list[bytes]) -> float:
    azimuths = np.array([int.from_bytes(p[2 + 100 * k:4 + 100 * k], 'little') / 100.0
                         for p in payloads for k in range(12)])
    return float(np.sum(np.diff(azimuths) % 360.0))


def circular_span_deg(angles_deg: np.ndarray) -> float:
    ordered = np.sort(angles_deg % 360.0)
    gaps = np.diff(np.concatenate([ordered, [ordered[0] + 360.0]]))
    return float(360.0 - gaps.max())


def test_pcap_decodes_to_one_partial_scan_as_its_packets_hold(velodyne_pcap: Path) -> None:
    payloads = [p for _, p in iter_pcap_udp(velodyne_pcap)]
    assert len(payloads) == 91
    assert {p[1205] for p in payloads} == {0x21}
    frames = list(read_velodyne_pcap(velodyne_pcap))
    assert len(frames) == 1
    points = frames[0].points
    assert len(points) == PCAP_POINTS
    assert np.unique(points['ring']).size == 32
    ranges = np.linalg.norm(frames[0].xyz(), axis=1)
    assert 0.5 <= ranges.min()
    assert ranges.max() <= 200.0
    packet_span = block_azimuth_span_deg(payloads)
    assert 210 < packet_span < 225
    point_span = circular_span_deg(np.degrees(np.arctan2(points['y'], points['x'])))
    assert point_span == pytest.approx(packet_span, abs=1.0)
    times = points['time']
    assert np.all(np.diff(times) >= 0)
    assert times[0] == 0.0
    assert times[-1] <= 0.1


def test_position_packets_are_ignored_by_the_pcap_reader(velodyne_pcap: Path) -> None:
    positions = list(iter_pcap_udp(velodyne_pcap, port=8308))
    assert len(positions) == 9
    assert all(len(p) != 1206 for _, p in positions)


def test_stream_decoder_gives_the_points_of_the_pcap_reader(velodyne_pcap: Path) -> None:
    stream = VelodynePacketStream()
    frames = []
    for stamp, payload in iter_pcap_udp(velodyne_pcap):
        frames += stream.feed(stamp, payload)
    frames += stream.finish()
    (expected,) = read_velodyne_pcap(velodyne_pcap)
    assert len(frames) == 1
    assert frames[0].stamp_ns == expected.stamp_ns
    np.testing.assert_array_equal(frames[0].points, expected.points)
    assert stream.dropped == {}
    assert stream.packets == 91


def test_non_velodyne_payloads_are_counted_as_drops(velodyne_pcap: Path) -> None:
    payloads = [p for _, p in iter_pcap_udp(velodyne_pcap)]
    good = payloads[0]
    flagless = bytearray(good)
    flagless[0:2] = b'\xff\xdd'
    unknown = bytearray(good)
    unknown[1205] = 0x99
    stream = VelodynePacketStream(VelodyneConfig(model='HDL-32E'))
    garbage = [bytes(554), bytes(512), b'hello', bytes(1206), bytes(flagless), bytes(unknown)]
    for index, payload in enumerate(garbage):
        assert stream.feed(float(index), payload) == []
    vlp32c = bytearray(good)
    vlp32c[1205] = 0x28
    stream.feed(10.0, bytes(vlp32c))
    assert stream.dropped == {'wrong_size': 3, 'bad_block_flag': 2, 'unknown_factory_byte': 1,
                              'model_mismatch': 1}
    assert stream.dropped_total == 7
    assert check_packet(good) is None


def test_truncated_pcap_yields_the_complete_packets(velodyne_pcap: Path, tmp_path: Path) -> None:
    raw = velodyne_pcap.read_bytes()
    cut = tmp_path / 'cut.pcap'
    cut.write_bytes(raw[: len(raw) // 2 + 333])
    payloads = [p for _, p in iter_pcap_udp(cut)]
    assert 30 < len(payloads) < 91
    frames = list(read_velodyne_pcap(cut))
    stream = VelodynePacketStream()
    for stamp, payload in list(iter_pcap_udp(velodyne_pcap))[: len(payloads)]:
        stream.feed(stamp, payload)
    (expected,) = stream.finish()
    assert sum(len(f) for f in frames) == len(expected)
    assert 0 < len(expected) < PCAP_POINTS


def test_pcap_reader_raises_on_missing_and_non_pcap_files(tmp_path: Path) -> None:
    with pytest.raises(PacketError, match='nothere.pcap'):
        list(read_velodyne_pcap(tmp_path / 'nothere.pcap'))
    text = tmp_path / 'notes.pcap'
    text.write_text('not a capture at all, just some text')
    with pytest.raises(PacketError, match='is not a pcap'):
        list(read_velodyne_pcap(text))


def test_udp_receiver_decodes_a_replayed_pcap_on_loopback(velodyne_pcap: Path) -> None:
    payloads = [p for _, p in iter_pcap_udp(velodyne_pcap)]
    frames: list[Frame] = []
    with VelodyneUdpReceiver('127.0.0.1', 0) as receiver, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
        target = ('127.0.0.1', receiver.port)
        sender.sendto(bytes(512), target)  # a position packet
        sender.sendto(b'garbage', target)
        for payload in payloads:
            sender.sendto(payload, target)
            frames += receiver.poll(0.05)
        frames += receiver.poll(0.2)
        frames += receiver.finish()
        dropped = receiver.dropped
    assert dropped == {'wrong_size': 2}
    assert receiver.stream.packets == len(payloads)
    (expected,) = read_velodyne_pcap(velodyne_pcap)
    assert sum(len(f) for f in frames) == len(expected)
    got = np.concatenate([f.points for f in frames])
    np.testing.assert_array_equal(np.sort(got['x']), np.sort(expected.points['x']))
