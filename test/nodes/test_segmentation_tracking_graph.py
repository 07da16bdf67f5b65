"""Segmentation and tracking in the graph: simulated vehicles come out once each, on time."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from lidar_fhwa.eval.score import load_report, score_report
from lidar_fhwa.eval.truth import read_ground_truth
from lidar_fhwa.sim.scenario import scenario_from_dict
from lidar_fhwa.sim.simulate import write_simulation_bag

if TYPE_CHECKING:
    from conftest import DemoRun  # test/conftest.py

SAMPLE = Path(__file__).resolve().parents[2] / 'bags' / 'sample_roadside'
TWO_LANES = {
    'description': 'two cars side by side, a car tailgating a truck, a tractor-trailer',
    'duration_s': 4.0,
    'site': {'layout': 'highway', 'options': {'lanes_each_way': 2, 'median_barrier': False}},
    'sensors': [{'name': 'velodyne', 'model': 'VLP-32C', 'topic': '/points',
                 'mount': {'height_m': 2.0}, 'options': {'start_azimuth_deg': -90.0}}],
    'traffic': {'scripted': [
        {'template': 'sedan', 'lane': 0, 'x0_m': -24.0, 'speed_mps': 12.0},
        {'template': 'suv', 'lane': 1, 'x0_m': -24.0, 'speed_mps': 12.0},
        {'template': 'box_truck', 'lane': 0, 'x0_m': -6.0, 'speed_mps': 12.0},
        {'template': 'tractor_53ft_van', 'lane': 2, 'x0_m': 30.0, 'speed_mps': 14.0},
    ]},
}


def _score(report: Path, truth_bag: Path) -> dict:
    return score_report(load_report(report), read_ground_truth(truth_bag))


def test_the_demo_reports_the_car_and_the_truck_once_each_at_their_speeds(
        demo_run: DemoRun) -> None:
    report, done = demo_run.report, demo_run.done
    assert done.returncode == 0, done.stdout + done.stderr
    score = _score(report, SAMPLE)
    assert (score['detection']['hits'], score['detection']['false_positives']) == (2, 0), (
        done.stdout[-4000:])
    assert score['dimensions']['speed_mps']['max_abs'] < 0.5
    vehicles = json.loads(report.read_text())['vehicles']
    assert sorted(v['direction'] for v in vehicles) == [-1, 1]


@pytest.fixture(scope='module')
def two_lanes_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp('graph') / 'two_lanes'
    write_simulation_bag(scenario_from_dict('two_lanes', TWO_LANES), path, seed=1)
    return path


def test_close_vehicles_are_neither_merged_nor_split_and_the_truck_is_one(
        run_cli, two_lanes_bag: Path, tmp_path: Path) -> None:
    report = tmp_path / 'report.json'
    done = run_cli('replay', str(two_lanes_bag), '--report', str(report), '--in-process')
    assert done.returncode == 0, done.stdout + done.stderr
    score = _score(report, two_lanes_bag)
    hits = {h['template'] for h in score['matches']['hits']}
    assert hits == {'sedan', 'suv', 'box_truck', 'tractor_53ft_van'}, score['matches']
    assert score['detection']['false_positives'] == 0, score['matches']
    assert score['dimensions']['speed_mps']['max_abs'] < 0.5
    truck = next(v for v in json.loads(report.read_text())['vehicles']
                 if v['length_m'] and v['length_m'] > 15)
    assert truck['direction'] == -1


def test_an_empty_road_reports_no_vehicle(run_cli, tmp_path: Path) -> None:
    empty = dict(TWO_LANES, duration_s=2.0, traffic={'scripted': []})
    bag = tmp_path / 'empty'
    write_simulation_bag(scenario_from_dict('empty', empty), bag, seed=0)
    report = tmp_path / 'report.json'
    done = run_cli('replay', str(bag), '--report', str(report), '--in-process')
    assert done.returncode == 0, done.stdout + done.stderr
    data = json.loads(report.read_text())
    assert data['frames'] == 20 and data['vehicles'] == []
