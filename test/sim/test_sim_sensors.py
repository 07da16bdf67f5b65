"""The VLP-32C beam model: calibration, ray timing, mounting pose, measurement."""

from __future__ import annotations

import numpy as np
import pytest

from lidar_fhwa.sim.errors import SimConfigError
from lidar_fhwa.sim.frames import SimulatedFrame, simulate_frame
from lidar_fhwa.sim.scene import RoadScene, flat_ground
from lidar_fhwa.sim.sensors import (
    VLP32C_BLOCK_PERIOD_S,
    MountingPose,
    SpinningLidar,
    SpinningLidarConfig,
    load_velodyne_calibration,
)

NOISE_M = 0.02


def test_vlp32c_elevation_angles_span_minus_25_to_plus_15_degrees() -> None:
    calibration = load_velodyne_calibration('VLP-32C')
    elevation = np.degrees(calibration.elevation_rad)
    assert calibration.num_lasers == 32
    assert elevation.min() == pytest.approx(-25.0, abs=0.01)
    assert elevation.max() == pytest.approx(15.0, abs=0.01)


def test_rings_rank_lasers_by_elevation_with_ring_zero_lowest() -> None:
    calibration = load_velodyne_calibration('VLP-32C')
    rings = calibration.rings
    assert sorted(rings.tolist()) == list(range(32))
    order = np.argsort(rings)
    assert np.all(np.diff(calibration.elevation_rad[order]) >= 0)


def test_unknown_calibration_model_raises() -> None:
    with pytest.raises(SimConfigError, match='NoSuchLidar'):
        load_velodyne_calibration('NoSuchLidar')


def test_a_sweep_has_1800_blocks_of_32_rays_fired_55_296_us_apart() -> None:
    rays = SpinningLidar().rays
    assert len(rays) == 1800 * 32
    block_start = rays.time_s[::32]
    assert np.allclose(np.diff(block_start), VLP32C_BLOCK_PERIOD_S)
    assert rays.time_s.max() < 0.1
    assert np.all(np.diff(rays.time_s) >= 0)
    # Lasers fire in pairs, 2.304 us apart, within a block.
    assert np.allclose(np.diff(rays.time_s[:32:2]), 2.304e-6)
    assert np.all(rays.time_s[:32:2] == rays.time_s[1:32:2])
    assert np.allclose(np.linalg.norm(rays.directions, axis=1), 1.0)


def test_the_head_spins_clockwise_from_the_start_azimuth() -> None:
    rays = SpinningLidar(SpinningLidarConfig(start_azimuth_deg=-90.0)).rays
    # Laser 0 (fired first in each block) at blocks 0 and 450, a quarter turn later.
    offset_deg = np.degrees(load_velodyne_calibration().azimuth_offset_rad[0])
    first, quarter = rays.directions[0], rays.directions[450 * 32]
    assert np.degrees(np.arctan2(first[1], first[0])) == pytest.approx(-90.0 + offset_deg)
    quarter_deg = np.degrees(np.arctan2(quarter[1], quarter[0])) % 360.0
    assert quarter_deg == pytest.approx(180.0 + offset_deg, abs=1e-6)


def _ground_frame(mount: MountingPose, seed: int = 0) -> tuple[SpinningLidar, SimulatedFrame]:
    lidar = SpinningLidar(SpinningLidarConfig(range_noise_m=NOISE_M, dropout=0.0))
    scene = RoadScene([flat_ground((-300.0, 300.0), (-300.0, 300.0))], [])
    sim = simulate_frame(lidar, mount, scene, sweep_start_s=0.0, stamp_ns=0,
                         rng=np.random.default_rng(seed))
    return lidar, sim


def test_flat_ground_2_m_below_lies_at_road_z_zero_within_noise() -> None:
    for mount in (MountingPose(height_m=2.0),
                  MountingPose(height_m=2.0, roll_deg=2.0, pitch_deg=-3.0, yaw_deg=30.0)):
        _, sim = _ground_frame(mount)
        xyz = sim.frame.xyz()
        T = mount.T_road_sensor()
        road = xyz @ T[:3, :3].T + T[:3, 3]
        assert len(road) > 10_000
        assert np.abs(road[:, 2]).max() < 5 * NOISE_M
        assert np.all(sim.label == -1)


def test_flat_ground_ranges_per_ring_match_height_over_sine_of_depression() -> None:
    lidar, sim = _ground_frame(MountingPose(height_m=2.0))
    points = sim.frame.points
    ranges = np.linalg.norm(sim.frame.xyz(), axis=1)
    elevation_by_ring = np.sort(lidar.calibration.elevation_rad)
    for ring, elevation in enumerate(elevation_by_ring):
        on_ring = points['ring'] == ring
        expected = 2.0 / np.sin(-elevation) if elevation < 0 else np.inf
        if expected > lidar.config.max_range_m + 5 * NOISE_M:
            assert not on_ring.any(), f'ring {ring} should see no ground'
            continue
        if expected < lidar.config.max_range_m - 5 * NOISE_M:
            assert on_ring.sum() == 1800
        assert np.abs(ranges[on_ring] - expected).max() < 5 * NOISE_M
        assert abs(ranges[on_ring].mean() - expected) < 0.005


def test_dropout_removes_about_the_configured_share_of_returns() -> None:
    lidar = SpinningLidar(SpinningLidarConfig(dropout=0.01))
    n = len(lidar.rays)
    returns = lidar.measure(np.full(n, 10.0), np.ones(n), np.full(n, 0.5),
                            np.random.default_rng(0))
    assert 0.008 < 1 - len(returns.range_m) / n < 0.012
    assert np.allclose(returns.intensity, 127.5)


def test_returns_beyond_max_range_are_dropped() -> None:
    lidar = SpinningLidar(SpinningLidarConfig(dropout=0.0, range_noise_m=0.0))
    n = len(lidar.rays)
    returns = lidar.measure(np.full(n, 200.5), np.ones(n), np.ones(n), np.random.default_rng(0))
    assert len(returns.range_m) == 0


def test_measure_raises_on_arrays_of_the_wrong_length() -> None:
    lidar = SpinningLidar()
    with pytest.raises(SimConfigError, match='true_range_m must have shape'):
        lidar.measure(np.ones(3), np.ones(3), np.ones(3), np.random.default_rng(0))


def test_config_out_of_range_raises_naming_the_field() -> None:
    with pytest.raises(SimConfigError, match=r'dropout is out of range: 1\.5'):
        SpinningLidarConfig(dropout=1.5)
