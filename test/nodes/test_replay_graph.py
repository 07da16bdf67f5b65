"""The replay graph end to end: separate processes over Fast DDS, as `lidar-fhwa replay` runs."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest

from lidar_fhwa.io.model_points import read_model_pcd

if TYPE_CHECKING:
    from conftest import DemoRun  # test/conftest.py

REAL = Path(__file__).resolve().parents[3] / 'shared' / 'data' / 'real'
ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / 'bags' / 'sample_roadside'
VEHICLE_KEYS = {'id', 't_first', 't_last', 't_pass', 'direction', 'lateral_m', 'speed_mps',
                'length_m', 'width_m', 'height_m', 'fhwa_class', 'class_scores', 'axle_count',
                'axle_spacings_m', 'frames_used', 'reconstruction_rmse_m', 'carriage'}


def check_schema(report: dict) -> None:
    assert set(report) == {'source', 'frames', 'frames_dropped', 'duration_s', 'errors',
                           'vehicles'}
    assert isinstance(report['errors'], list)
    for vehicle in report['vehicles']:
        assert set(vehicle) == VEHICLE_KEYS


def test_two_replays_side_by_side_each_report_their_own_bag(
        graph_env: dict[str, str], make_ground_bag, tmp_path: Path) -> None:
    # Both started on one domain, as two operators' shells (or a live graph's) would be.
    # On one domain the ground bag's report said it had replayed the real bag's 5 scans.
    env = dict(graph_env, ROS_DOMAIN_ID='0')
    bags = {REAL / 'vlp32c_nebula_bag': 5, make_ground_bag(tmp_path / 'ground', 30): 30}
    runs = {bag: subprocess.Popen(
        [sys.executable, '-m', 'lidar_fhwa.cli', 'replay', str(bag),
         '--report', str(tmp_path / f'{bag.name}.json')],
        cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for bag in bags}
    outputs = {bag: run.communicate(timeout=180)[0] for bag, run in runs.items()}
    domains = set()
    for bag, frames in bags.items():
        out = outputs[bag]
        assert runs[bag].returncode == 0, out
        report = json.loads((tmp_path / f'{bag.name}.json').read_text())
        check_schema(report)
        assert report['source'] == f'bag:{bag.resolve()}'
        assert (report['frames'], report['frames_dropped']) == (frames, 0)
        assert f'{bag.name}: {frames} frames, 0 dropped' in out
        assert 'graph ok' in out
        (domain,) = re.findall(r'^replay graph on ROS domain (\d+) \(localhost discovery\)',
                               out, re.MULTILINE)
        domains.add(domain)
    assert len(domains) == 2


def test_a_replay_on_a_domain_out_of_range_is_one_clear_error(run_cli, tmp_path: Path) -> None:
    done = run_cli('replay', str(REAL / 'vlp32c_nebula_bag'), '--domain', '150',
                   '--report', str(tmp_path / 'report.json'))
    assert done.returncode == 1
    assert 'a ROS 2 domain id is within 0..101 (portable on Linux), got 150' in done.stderr
    assert not (tmp_path / 'report.json').exists()


@pytest.mark.parametrize('in_process', [False, True], ids=['processes', 'one-process'])
def test_replay_as_fast_as_the_consumer_loses_no_frame(
    run_cli, ground_bag: Path, tmp_path: Path, in_process: bool
) -> None:
    script = tmp_path / 'with_listener.yaml'
    script.write_text(
        'description: replay with a consumer that acknowledges frames\n'
        'nodes:\n'
        '  - {name: ingest, entry: lidar_fhwa.nodes.ingest, params: [config/ingest.yaml],'
        ' source: true}\n'
        '  - {name: points_listener, entry: nodes.points_listener}\n'
        '  - {name: recorder, entry: lidar_fhwa.nodes.recorder, params: [config/recorder.yaml]}\n')
    report = tmp_path / 'report.json'
    # The ingest waits for the listener's points and the recorder's status, as the replay
    # graph's does: 30 frames at rate 0 are out in well under a second, and a recorder that
    # matched after the ingest had finished reported 0 frames (once, in a loaded CI run).
    args = ['launch', str(script), '-p', f'ingest.sources=["bag:{ground_bag}"]',
            '-p', 'ingest.rate=0.0', '-p', 'ingest.required_subscribers=1',
            '-p', 'ingest.required_status_subscribers=1',
            '-p', f'recorder.report_path={report}',
            '-p', f'recorder.records_path={tmp_path / "records.jsonl"}']
    done = run_cli(*args, *(['--in-process'] if in_process else []))
    assert done.returncode == 0, done.stdout + done.stderr
    got = [line for line in done.stdout.splitlines() if 'got ' in line]
    assert len(got) == 30, done.stdout
    assert all(line.split()[-2] == 'road' for line in got), got[:3]
    assert json.loads(report.read_text())['frames'] == 30


def test_replay_of_a_missing_bag_is_one_clear_error(run_cli, tmp_path: Path) -> None:
    done = run_cli('replay', str(tmp_path / 'nowhere'))
    assert done.returncode == 1
    expected = f'lidar-fhwa: no such bag or pcap: {tmp_path}/nowhere'
    assert done.stderr.strip().splitlines() == [expected]


def test_replay_of_a_truncated_bag_reports_the_error_without_a_crash(
    run_cli, make_ground_bag, tmp_path: Path
) -> None:
    bag = make_ground_bag(tmp_path / 'cut', 10, storage='sqlite3')
    db3 = next(bag.glob('*.db3'))
    db3.write_bytes(db3.read_bytes()[: db3.stat().st_size // 2])
    report_path = tmp_path / 'report.json'
    done = run_cli('replay', str(bag), '--report', str(report_path))
    report = json.loads(report_path.read_text())
    check_schema(report)
    assert report['frames'] == 0
    assert any('source failed' in e for e in report['errors']), done.stdout[-4000:]
    assert 'Traceback' not in done.stdout + done.stderr
    assert done.returncode == 1


def test_demo_prints_its_table_and_writes_a_report_of_the_schema(demo_run: DemoRun) -> None:
    report_path, done = demo_run.report, demo_run.done
    assert done.returncode == 0, done.stdout + done.stderr
    report = json.loads(report_path.read_text())
    check_schema(report)
    assert report['frames'] == 20 and report['frames_dropped'] == 0
    assert 'sample_roadside: 20 frames, 0 dropped' in done.stdout
    assert 'auto-calibrated: sensor 2.00 m above the ground' in done.stdout
    # Each vehicle was reconstructed: its model's record in the report, its points beside it.
    assert len(report['vehicles']) == 2
    for vehicle in report['vehicles']:
        assert vehicle['frames_used'] >= 5 and vehicle['reconstruction_rmse_m'] < 0.2, vehicle
        xyz, frames = read_model_pcd(report_path.parent / 'demo.models'
                                     / f'track_{vehicle["id"]}.pcd')
        assert len(xyz) > 1000 and frames.max() == vehicle['frames_used'] - 1
        # The length is measured on the strictly cleaned points, a subset of the model's.
        assert vehicle['length_m'] - 0.01 <= np.ptp(xyz[:, 0]) <= vehicle['length_m'] + 0.5
    # Each vehicle was classified. The car (Class 2, 2.77 m wheelbase) shows both wheels and
    # the rules decide; the box truck, 2 s in view at the far side, shows its wheels only as
    # floors above the road, read as wheels (core/axles.py), its wheelbase 5.52 m: rules and
    # DNN agree on Class 5 (README).
    car = next(v for v in report['vehicles'] if v['direction'] == 1)
    truck = next(v for v in report['vehicles'] if v['direction'] == -1)
    assert (car['fhwa_class'], car['axle_count']) == (2, 2), car
    assert abs(car['axle_spacings_m'][0] - 2.77) < 0.3, car
    assert car['class_scores']['2'] == 1.0
    assert (truck['fhwa_class'], truck['axle_count']) == (5, 2), truck
    assert abs(truck['axle_spacings_m'][0] - 5.52) < 0.3, truck
    assert f"track {truck['id']}: class 5 by fused" in done.stdout + done.stderr
    header = next(line for line in done.stdout.splitlines() if line.lstrip().startswith('id '))
    assert header.split()[-3:] == ['fhwa_class', 'axle_count', 'axle_spacings_m']


def test_two_reconstruction_workers_build_each_vehicle_once(run_cli, tmp_path: Path) -> None:
    report_path = tmp_path / 'report.json'
    done = run_cli('replay', str(SAMPLE), '--report', str(report_path),
                   '--reconstruction-workers', '2')
    out = done.stdout + done.stderr
    assert done.returncode == 0, out
    vehicles = json.loads(report_path.read_text())['vehicles']
    assert len(vehicles) == 2 and all(v['frames_used'] >= 5 for v in vehicles), vehicles
    # Each worker built the tracks whose id modulo 2 is its index, and no other.
    for k in (0, 1):
        mine = sum(v['id'] % 2 == k for v in vehicles)
        assert f'[reconstruction_{k}]: {mine} models of {mine} observations (0 dropped)' in out
    assert 'reconstruction_1  stopped' in out, out
