"""The inspection station end to end: a simulated two-Livox bag with one open-top trailer
replayed with `replay --station`; the sensors' poses come from the bag's /tf_static, the
carriage is measured and lands in the report, the printed table and a picture beside the
report."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lidar_fhwa.core.background import BackgroundModel
from lidar_fhwa.eval.score import load_report, score_report
from lidar_fhwa.eval.truth import read_ground_truth
from lidar_fhwa.io import VelodyneConfig
from lidar_fhwa.io.sources import iter_recorded_sources, parse_source
from lidar_fhwa.sim.scenario import scenario_from_dict
from lidar_fhwa.sim.simulate import write_simulation_bag

ONE_TRUCK = {
    'description': 'one tractor and open-top trailer at 20 km/h, after the background warm-up',
    'duration_s': 14.0,
    'site': {'layout': 'station', 'options': {}},
    'sensors': [
        {'name': 'upper', 'model': 'HAP', 'topic': '/livox/upper', 'frame_id': 'livox_upper',
         'mount': {'station': 'upper'}},
        {'name': 'lower', 'model': 'HAP', 'topic': '/livox/lower', 'frame_id': 'livox_lower',
         'mount': {'station': 'lower'}}],
    'weather': {'spurious_return_rate': 0.002},
    'traffic': {'scripted': [
        {'template': 'tractor_open_top_trailer', 'lane': 0, 'x0_m': -50.0,
         'speed_mps': 5.5}]},
}


@pytest.fixture(scope='module')
def station_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp('station') / 'one_truck'
    write_simulation_bag(scenario_from_dict('one_truck', ONE_TRUCK), path, seed=1)
    return path


def test_the_two_sensors_of_one_bag_are_read_in_turn(station_bag: Path) -> None:
    specs = [parse_source(f'bag:{station_bag}#/livox/upper'),
             parse_source(f'bag:{station_bag}#/livox/lower')]
    items = list(iter_recorded_sources(specs, VelodyneConfig()))
    sensors = np.array([index for index, _ in items])
    assert len(items) == 280 and np.array_equal(sensors, np.tile([0, 1], 140))


def test_replay_station_measures_the_carriage_from_the_bags_tf_static(
        run_cli, station_bag: Path, tmp_path: Path) -> None:
    report = tmp_path / 'station.json'
    background = tmp_path / 'station_background.npz'
    done = run_cli('replay', str(station_bag), '--station', '--report', str(report),
                   '-p', f'segmentation.save_background_path={background}', timeout=300)
    out = done.stdout + done.stderr
    assert done.returncode == 0, out[-4000:]
    assert '(/tf_static, root frame road)' in out
    assert 'carriages:' in done.stdout
    score = score_report(load_report(report), read_ground_truth(station_bag))
    assert (score['detection']['hits'], score['detection']['false_positives']) == (1, 0), (
        out[-4000:])
    carriage = score['carriage']
    assert carriage['length_m']['n'] == 1, carriage
    assert carriage['length_m']['max_abs'] < 0.3, carriage
    assert carriage['height_m']['max_abs'] < 0.1, carriage
    (vehicle,) = json.loads(report.read_text())['vehicles']
    measured = vehicle['carriage']
    # A width off by more than 10 cm, or not measured at all, must be flagged for review.
    if carriage['width_m']['n'] == 0 or carriage['width_m']['max_abs'] > 0.1:
        assert measured['needs_review'], (measured, carriage)
    assert measured['oversize'] == []  # 2.6 m wide, 13 m long: within the limits
    pictures = tmp_path / 'station.carriages'
    assert [p.name for p in pictures.iterdir()] == [f'track_{vehicle["id"]}.png']
    assert (pictures / f'track_{vehicle["id"]}.png').read_bytes()[:4] == b'\x89PNG'
    assert f'carriage pictures: {pictures} (1)' in done.stdout
    # One background model per sensor, each learnt on its own scan surface.
    upper, lower = BackgroundModel.load_site(background)
    assert (background.parent / 'station_background.sensor1.npz').exists()
    assert upper.frames_learned == lower.frames_learned > 100


def test_replay_station_wants_one_point_topic_per_sensor(run_cli, tmp_path: Path) -> None:
    done = run_cli('replay', str(Path(__file__).resolve().parents[2] / 'bags' /
                                 'sample_roadside'), '--station', '--report',
                   str(tmp_path / 'r.json'))
    assert done.returncode == 1
    assert 'one point topic per sensor' in done.stdout + done.stderr
