"""Tests of the Livox SDK2 point-data protocol and CustomMsg conversion."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from lidar_fhwa.io import (
    LivoxFrameAssembler,
    PacketError,
    custom_msg_to_frame,
    decode_livox_packet,
    encode_livox_packet,
    frame_to_custom_msg,
    ingest_typestore,
)
from lidar_fhwa.io.livox import CARTESIAN_HIGH, CARTESIAN_LOW, HEADER_SIZE

STAMP_NS = 1_713_492_677_000_000_000


def cloud(count: int = 96, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-60.0, 60.0, (count, 3))


def test_high_resolution_packet_round_trips_to_the_millimetre() -> None:
    xyz = cloud()
    payload = encode_livox_packet(xyz, timestamp_ns=STAMP_NS, time_interval_ns=9_600,
                                  reflectivity=np.arange(96), tag=3, udp_cnt=7, frame_cnt=2)
    assert len(payload) == HEADER_SIZE + 96 * 14
    assert struct.unpack_from('<H', payload, 1)[0] == len(payload)
    packet = decode_livox_packet(payload, line_count=4)
    assert packet.timestamp_ns == STAMP_NS
    assert (packet.data_type, packet.udp_cnt, packet.frame_cnt) == (CARTESIAN_HIGH, 7, 2)
    got = np.stack([packet.points[a] for a in ('x', 'y', 'z')], axis=1)
    np.testing.assert_allclose(got, xyz, atol=5e-4 + 1e-5)
    np.testing.assert_array_equal(packet.points['intensity'], np.arange(96))
    np.testing.assert_array_equal(packet.points['ring'][:5], [0, 1, 2, 3, 0])
    np.testing.assert_array_equal(packet.tag, 3)
    np.testing.assert_allclose(packet.points['time'][[0, 1, 95]], [0.0, 1e-7, 95e-7])


def test_low_resolution_packet_round_trips_to_the_centimetre() -> None:
    xyz = cloud(50)
    packet = decode_livox_packet(encode_livox_packet(xyz, timestamp_ns=1,
                                                     data_type=CARTESIAN_LOW))
    assert len(packet.points) == 50
    got = np.stack([packet.points[a] for a in ('x', 'y', 'z')], axis=1)
    np.testing.assert_allclose(got, xyz, atol=5e-3 + 1e-5)


def test_hand_built_header_decodes_per_the_sdk2_layout() -> None:
    point = struct.pack('<iiiBB', 1000, -2000, 3000, 200, 1)
    header = struct.pack('<BHHHHBBB12sIQ', 0, 36 + 14, 10, 1, 5, 9, 1, 1, bytes(12), 0,
                         123_456_789)
    packet = decode_livox_packet(header + point)
    assert packet.timestamp_ns == 123_456_789
    assert packet.time_interval_ns == 1_000
    assert packet.time_type == 1
    assert tuple(packet.points[['x', 'y', 'z']][0]) == (1.0, -2.0, 3.0)
    assert packet.points['intensity'][0] == 200


def test_malformed_packets_raise_with_the_reason() -> None:
    good = encode_livox_packet(cloud(4), timestamp_ns=1)
    with pytest.raises(PacketError, match='short'):
        decode_livox_packet(good[:20])
    with pytest.raises(PacketError, match='bad_length'):
        decode_livox_packet(good[:-1])
    with pytest.raises(PacketError, match='unknown_data_type'):
        decode_livox_packet(good[:10] + b'\x03' + good[11:])
    with pytest.raises(PacketError, match='version_mismatch'):
        decode_livox_packet(b'\x05' + good[1:])
    with pytest.raises(PacketError, match='do not fit'):
        encode_livox_packet([[400.0, 0.0, 0.0]], timestamp_ns=0, data_type=CARTESIAN_LOW)


def test_assembler_groups_packets_by_period_and_counts_drops() -> None:
    assembler = LivoxFrameAssembler(0.1, frame_id='hap', line_count=6)
    frames = []
    period_ns = 100_000_000
    base = 17 * period_ns
    good = [encode_livox_packet(cloud(10, seed=i), timestamp_ns=base + i * 25_000_000,
                                time_interval_ns=1_000) for i in range(9)]
    bad = [b'\x00' * 10, good[0][:-3], b'\x07' + good[0][1:]]
    frames += assembler.feed(good[0])
    for payload in bad:
        frames += assembler.feed(payload)
    for payload in good[1:]:
        frames += assembler.feed(payload)
    frames += assembler.feed(good[0])  # from a frame already emitted
    frames += assembler.finish()
    assert [len(f) for f in frames] == [40, 40, 10]
    assert [f.stamp_ns for f in frames] == [base, base + period_ns, base + 2 * period_ns]
    times = frames[0].points['time']
    assert times.min() == 0.0
    assert times.max() == pytest.approx(0.075 + 9e-7, abs=1e-7)
    assert frames[0].frame_id == 'hap'
    assert assembler.dropped == {'short': 1, 'bad_length': 1, 'version_mismatch': 1,
                                 'late_packet': 1}


def test_custom_msg_round_trips_through_a_frame() -> None:
    typestore = ingest_typestore()
    assembler = LivoxFrameAssembler()
    assembler.feed(encode_livox_packet(cloud(30), timestamp_ns=STAMP_NS,
                                       time_interval_ns=30_000, reflectivity=5))
    (frame,) = assembler.finish()
    msg = frame_to_custom_msg(frame, typestore, lidar_id=2)
    raw = typestore.serialize_cdr(msg, 'livox_ros_driver2/msg/CustomMsg')
    back = custom_msg_to_frame(typestore.deserialize_cdr(raw, 'livox_ros_driver2/msg/CustomMsg'))
    assert back.stamp_ns == STAMP_NS
    assert back.frame_id == 'livox'
    for name in ('x', 'y', 'z', 'intensity', 'ring'):
        np.testing.assert_array_equal(back.points[name], frame.points[name])
    np.testing.assert_allclose(back.points['time'], frame.points['time'], atol=1e-9)


def test_udp_receiver_assembles_frames_and_counts_foreign_payloads() -> None:
    import socket
    import time

    from lidar_fhwa.io.livox import LivoxUdpReceiver

    period_ns = 100_000_000
    base = 17 * period_ns
    good = [encode_livox_packet(cloud(10, seed=i), timestamp_ns=base + i * 25_000_000)
            for i in range(9)]
    with LivoxUdpReceiver('127.0.0.1', 0) as receiver, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
        for payload in [good[0], b'not livox', *good[1:]]:
            sender.sendto(payload, ('127.0.0.1', receiver.port))
        frames = []
        deadline = time.monotonic() + 5.0
        while len(frames) < 2 and time.monotonic() < deadline:
            frames += receiver.poll(timeout_s=0.1)
    assert [len(f) for f in frames] == [40, 40]
    assert [f.stamp_ns for f in frames] == [base, base + period_ns]
    assert receiver.dropped == {'short': 1}
