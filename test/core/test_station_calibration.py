"""Station extrinsics from a calibration box: simulated sweeps of a 2.5 m box by both Livox
HAP, fitted from extrinsics 10 cm and 2 degrees off, come back within a centimetre and a
tenth of a degree; the command writes the fitted `extrinsics:` line from a bag."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from lidar_fhwa.core.errors import CalibrationError
from lidar_fhwa.core.road_frame import Extrinsics
from lidar_fhwa.core.station_calibration import BoxTarget, calibrate_sensor
from lidar_fhwa.io import Frame
from lidar_fhwa.io.bags import PointBagWriter
from lidar_fhwa.sim.backgrounds import station_sensor_poses
from lidar_fhwa.sim.inspection_passes import calibration_sweeps

TARGET = BoxTarget(1.2, 1.0, 2.5, center_x_m=1.5)
OFF = np.array([0.1, -0.1, 0.05, math.radians(1), math.radians(-1), math.radians(2)])


def _true(pose) -> np.ndarray:  # noqa: ANN001 (SensorPose)
    return np.array([pose.x_m, pose.y_m, pose.z_m, *np.radians(
        [pose.roll_deg, pose.pitch_deg, pose.yaw_deg])])


@pytest.fixture(scope='module')
def sweeps() -> dict[str, list[Frame]]:
    """Ten sweeps of each station sensor of the box on the lane, sensor frame."""
    return calibration_sweeps(TARGET)


def _xyz(frames: list[Frame]) -> np.ndarray:
    points = np.concatenate([f.points for f in frames])
    return np.stack([points['x'], points['y'], points['z']], axis=1).astype(np.float64)


def test_both_sensors_come_back_within_a_centimetre_and_a_tenth_of_a_degree(sweeps) -> None:
    for name, pose in station_sensor_poses()._asdict().items():
        true = _true(pose)
        fit = calibrate_sensor(_xyz(sweeps[name]), TARGET, Extrinsics(*(true + OFF)))
        error = np.array(fit.values) - true
        assert np.all(np.abs(error[:3]) < 0.01), (name, error)
        assert np.all(np.degrees(np.abs(error[3:])) < 0.1), (name, error)
        # The residual is the sensor's range noise, not the 10 cm it started from.
        assert fit.box_rms_m < 0.02 and fit.box_points > 10_000


def test_a_box_that_is_not_where_the_target_says_is_a_clear_error(sweeps) -> None:
    pose = station_sensor_poses().upper
    elsewhere = BoxTarget(1.2, 1.0, 2.5, center_x_m=8.0)
    with pytest.raises(CalibrationError, match='within 0.30 m of the calibration box'):
        calibrate_sensor(_xyz(sweeps['upper']), elsewhere, Extrinsics(*_true(pose)))
    with pytest.raises(CalibrationError, match=r'must be \(N, 3\)'):
        calibrate_sensor(np.zeros((4, 2)), TARGET, Extrinsics())


def test_calibrate_station_prints_the_fitted_extrinsics_line(sweeps, graph_env,
                                                               tmp_path: Path) -> None:
    import sys

    bag = tmp_path / 'calibration'
    with PointBagWriter(bag, storage='mcap') as writer:
        for name in ('upper', 'lower'):
            for frame in sweeps[name]:
                writer.write_frame(frame, topic=f'/livox/{name}')
    poses = station_sensor_poses()
    start = [float(v) for pose in (poses.upper, poses.lower) for v in _true(pose) + OFF]
    params = tmp_path / 'station_ingest.yaml'
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': {
        'sources': ['topic:/livox/upper', 'topic:/livox/lower'], 'extrinsics': start}}}))
    done = subprocess.run(
        [sys.executable, '-m', 'lidar_fhwa.cli', 'calibrate-station', str(bag), '--box', '1.2',
         '1.0', '2.5', '--at', '1.5', '0', '0', '--params', str(params)],
        env=graph_env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    line = done.stdout.strip().splitlines()[-1]
    fitted = np.array(yaml.safe_load(line)['extrinsics'])
    truth = np.concatenate([_true(poses.upper), _true(poses.lower)])
    assert np.abs(fitted - truth).max() < 0.01, done.stdout
    assert '/livox/upper: 10 sweeps' in done.stdout and 'residual: box' in done.stdout


def test_calibrate_station_refuses_a_params_file_without_sources(graph_env,
                                                                 tmp_path: Path) -> None:
    import sys

    params = tmp_path / 'empty.yaml'
    params.write_text('/**: {ros__parameters: {frame_id: station}}\n')
    done = subprocess.run(
        [sys.executable, '-m', 'lidar_fhwa.cli', 'calibrate-station', str(tmp_path / 'nope'),
         '--box', '1', '1', '2.5', '--params', str(params)],
        env=graph_env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 1
    assert 'no station sources and extrinsics' in done.stdout + done.stderr
    assert 'Traceback' not in done.stderr
