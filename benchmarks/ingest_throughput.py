"""Ingest throughput for VLP-32C-sized frames (57,600 points), from a bag and over UDP.

    ./lidar-fhwa env -- python benchmarks/ingest_throughput.py [--frames 50]

Prints one table. Each row is our path beside its peer, measured in the same run:
- bag -> road-frame PointCloud2 (read, decode, NaN filter, transform, message build), against
  rosbags reading the same messages alone;
- Velodyne UDP on loopback -> road-frame PointCloud2 (CPU time of the receiving thread:
  packet checks, decode, transform, message build), against velodyne_decoder's StreamDecoder
  decoding the same packets alone;
- the ingest node over Fast DDS, bag at rate 0 into an acknowledging consumer process: the
  whole path a replay takes, per frame, wall clock.
The real-time budget is 100 ms a frame (10 Hz); headroom = 100 ms / our time.
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / 'shared' / 'data' / 'real'
POINTS_PER_FRAME = 57_600
T_ROAD_SENSOR = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 2.0], [0, 0, 0, 1]], float)


def synthetic_frames(count: int):
    from lidar_fhwa.io import POINT_DTYPE, Frame

    rng = np.random.default_rng(0)
    for index in range(count):
        points = np.zeros(POINTS_PER_FRAME, dtype=POINT_DTYPE)
        azimuth = np.repeat(np.linspace(-np.pi, np.pi, 1800, endpoint=False), 32)
        elevation = np.radians(np.tile(np.linspace(-25, 15, 32), 1800))
        radius = rng.uniform(2, 80, POINTS_PER_FRAME)
        points['x'] = radius * np.cos(elevation) * np.cos(azimuth)
        points['y'] = radius * np.cos(elevation) * np.sin(azimuth)
        points['z'] = radius * np.sin(elevation)
        points['ring'] = np.tile(np.arange(32), 1800)
        points['time'] = np.repeat(np.linspace(0, 0.0995, 1800), 32)
        points['x'][rng.random(POINTS_PER_FRAME) < 0.05] = np.nan  # no-return slots
        yield Frame(1_780_000_000_000_000_000 + index * 100_000_000, points, 'velodyne')


def to_road_message(frame, types):
    from lidar_fhwa.core.ingest import points_to_road_in_place
    from lidar_fhwa.io import array_to_pointcloud2, to_point_frame

    points, _ = to_point_frame(frame.points)
    points_to_road_in_place(points, T_ROAD_SENSOR)
    return array_to_pointcloud2(points, stamp_ns=frame.stamp_ns, frame_id='road', types=types)


def bench_bag(bag: Path, frames: int) -> tuple[float, float]:
    from rosbags.highlevel import AnyReader

    from lidar_fhwa.io import open_point_source, rclpy_message_types

    types = rclpy_message_types()
    start = time.perf_counter()
    with open_point_source(bag) as source:
        count = sum(1 for item in source.frames() if to_road_message(item.frame, types))
    ours = (time.perf_counter() - start) / count
    start = time.perf_counter()
    with AnyReader([bag]) as reader:
        count = sum(1 for conn, _, raw in reader.messages()
                    if reader.deserialize(raw, conn.msgtype))
    peer = (time.perf_counter() - start) / count
    return ours, peer


def full_rotation_packets() -> list[bytes]:
    """150 VLP-32C-style packets (57,600 returns) from the real pcap, azimuths rewritten to
    cover one rotation in 0.2 deg blocks, so every frame is a full 10 Hz sweep."""
    from lidar_fhwa.io.velodyne import iter_pcap_udp

    real = [payload for _, payload in iter_pcap_udp(REAL / 'vlp32_outdoor_rust_lidar_utils.pcap')]
    packets = []
    for index in range(150):
        data = bytearray(real[index % len(real)])
        for block in range(12):
            azimuth = ((index * 12 + block) * 20) % 36000
            data[block * 100 + 2:block * 100 + 4] = azimuth.to_bytes(2, 'little')
        packets.append(bytes(data))
    return packets


def bench_udp(rotations: int) -> tuple[float, float]:
    import velodyne_decoder as vd

    from lidar_fhwa.io import VelodyneUdpReceiver, rclpy_message_types

    packets = full_rotation_packets() * rotations
    types = rclpy_message_types()
    with VelodyneUdpReceiver('127.0.0.1', 0) as receiver:
        sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        done = threading.Event()

        def send() -> None:
            for payload in packets:
                sender.sendto(payload, ('127.0.0.1', receiver.port))
                time.sleep(0.0001)  # a sensor's packets come 0.55 ms apart; stay gentler
            done.set()

        thread = threading.Thread(target=send)
        # CPU time of this (receiving) thread: the sender's pacing is not ingest's cost.
        start = time.thread_time()
        thread.start()
        count = 0
        while not (done.is_set() and count >= rotations - 1):
            frames = receiver.poll(timeout_s=0.5)
            count += sum(1 for frame in frames if to_road_message(frame, types))
            if done.is_set() and not frames:
                break
        ours = (time.thread_time() - start) / max(count, 1)
        thread.join()
    decoder = vd.StreamDecoder(vd.Config())
    start = time.perf_counter()
    decoded = sum(1 for p in packets if decoder.decode(time.time(), p, True) is not None)
    peer = (time.perf_counter() - start) / max(decoded, 1)
    return ours, peer


def bench_node(bag: Path, frames: int) -> float:
    """Wall time per frame of a replay at rate 0 through the ingest node into a consumer."""
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / 'bench.yaml'
        script.write_text(
            'nodes:\n'
            '  - {name: ingest, entry: lidar_fhwa.nodes.ingest, params: [config/ingest.yaml],'
            ' source: true}\n'
            '  - {name: points_listener, entry: nodes.points_listener}\n')
        env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                   PYTHONPATH=os.pathsep.join([str(ROOT / 'test' / 'fixtures'),
                                               os.environ.get('PYTHONPATH', '')]))
        done = subprocess.run(
            [sys.executable, '-m', 'lidar_fhwa.cli', 'launch', str(script),
             '-p', f'ingest.sources=["bag:{bag}"]', '-p', 'ingest.rate=0.0',
             '-p', 'ingest.required_subscribers=1',
             '-p', 'ingest.extrinsics=[0.0,0.0,2.0,0.0,0.0,0.0]'],
            cwd=ROOT, env=env, capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f'the replay failed:\n{done.stdout}{done.stderr}')
    out = done.stdout
    # The listener prints its wall clock with each frame: first to last is the flow, without
    # the processes' start-up.
    times = [float(line.split()[-1]) for line in out.splitlines()
             if '[points_listener] got ' in line]
    if len(times) != frames:
        raise SystemExit(f'consumer saw {len(times)} of {frames} frames')
    return (times[-1] - times[0]) / (frames - 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--frames', type=int, default=50)
    args = parser.parse_args()
    from tqdm import tqdm

    from lidar_fhwa.io import write_point_bag

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / 'vlp32c_sized'
        write_point_bag(bag, tqdm(synthetic_frames(args.frames), total=args.frames,
                                  desc='writing bag'))
        ours, peer = bench_bag(bag, args.frames)
        rows.append(('bag -> road PointCloud2', ours, 'rosbags read+deserialize', peer))
        ours, peer = bench_udp(rotations=max(args.frames // 2, 5))
        rows.append(('Velodyne UDP -> road PointCloud2', ours, 'velodyne_decoder decode', peer))
        node = bench_node(bag, args.frames)
        rows.append(('ingest node over DDS, rate 0', node, '-', float('nan')))
    print(f'\n{"path":34} {"ms/frame":>9} {"fps":>7} {"headroom":>9}  {"peer":26} {"ms/frame":>9}'
          f' {"ours/peer":>9}')
    for name, ours, peer_name, peer in rows:
        ratio = ours / peer if peer == peer else float('nan')
        print(f'{name:34} {1e3 * ours:9.2f} {1 / ours:7.1f} {0.1 / ours:8.1f}x  {peer_name:26} '
              f'{1e3 * peer:9.2f} {ratio:9.2f}')


if __name__ == '__main__':
    main()
