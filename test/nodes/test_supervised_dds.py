"""Nodes in separate processes over Fast DDS under the supervisor: a killed node comes back and
the flow resumes; a node written outside the project hears the graph through `lidar-fhwa env`."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LISTENER_SCRIPT = '''
import sys
import rclpy
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import PointCloud2

rclpy.init()
node = rclpy.create_node('outside_listener')
got = []
node.create_subscription(PointCloud2, '/lidar_fhwa/points', got.append, qos_profile_sensor_data)
while len(got) < 3:
    rclpy.spin_once(node, timeout_sec=1.0)
print('outside got', len(got), got[0].header.frame_id, got[0].width, flush=True)
'''


def start_graph(graph_env, script: Path, *params: str) -> subprocess.Popen[str]:
    args = [sys.executable, '-m', 'lidar_fhwa.cli', 'launch', str(script)]
    for item in params:
        args += ['-p', item]
    return subprocess.Popen(args, cwd=ROOT, env=graph_env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)


def read_until(proc: subprocess.Popen[str], needle: str, timeout: float, seen: list[str]) -> str:
    deadline = time.monotonic() + timeout
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        seen.append(line)
        if needle in line:
            return line
    raise AssertionError(f'{needle!r} not seen in time; output:\n' + ''.join(seen))


def test_a_listener_killed_with_sigkill_is_restarted_and_frames_flow_again(
    graph_env, make_ground_bag, tmp_path: Path
) -> None:
    bag = make_ground_bag(tmp_path / 'long', 200)  # 20 s at the recorded rate
    script = tmp_path / 'graph.yaml'
    script.write_text(
        'description: ingest and a listener\n'
        'nodes:\n'
        '  - {name: ingest, entry: lidar_fhwa.nodes.ingest, params: [config/ingest.yaml],'
        ' source: true}\n'
        '  - {name: points_listener, entry: nodes.points_listener}\n')
    proc = start_graph(graph_env, script, f'ingest.sources=["bag:{bag}"]', 'ingest.rate=1.0',
                       'ingest.required_subscribers=1')
    seen: list[str] = []
    try:
        started = read_until(proc, 'started points_listener (pid ', 30, seen)
        pid = int(started.split('(pid ')[1].split(')')[0])
        read_until(proc, '[points_listener] got ', 30, seen)
        os.kill(pid, signal.SIGKILL)
        read_until(proc, 'restarting in', 10, seen)
        restarted = read_until(proc, 'started points_listener (pid ', 15, seen)
        assert int(restarted.split('(pid ')[1].split(')')[0]) != pid
        before = len(seen)
        read_until(proc, '[points_listener] got ', 15, seen)
        assert len(seen) > before
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        out, _ = proc.communicate(timeout=40)
    summary = ''.join(seen) + out
    assert 'points_listener' in summary
    assert proc.returncode == 0, summary
    # the summary table: the listener was restarted once
    row = next(line for line in out.splitlines() if line.startswith('points_listener'))
    assert row.split()[2] == '1', out


def test_an_rclpy_node_written_outside_the_project_receives_the_points(
    graph_env, make_ground_bag, tmp_path: Path
) -> None:
    bag = make_ground_bag(tmp_path / 'long', 200)
    outside = tmp_path / 'outside_listener.py'
    outside.write_text(LISTENER_SCRIPT)
    proc = start_graph(graph_env, Path('replay'), f'ingest.sources=["bag:{bag}"]',
                       'ingest.rate=1.0', f'recorder.report_path={tmp_path / "r.json"}',
                       f'recorder.records_path={tmp_path / "r.jsonl"}')
    try:
        done = subprocess.run([str(ROOT / 'lidar-fhwa'), 'env', '--', 'python', str(outside)],
                              cwd=tmp_path, capture_output=True, text=True, timeout=60,
                              env=graph_env)
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        proc.communicate(timeout=40)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ['outside', 'got', '3', 'road', '20000']
