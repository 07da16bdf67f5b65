"""The road frame from extrinsics and from the ground."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lidar_fhwa.core.errors import CalibrationError
from lidar_fhwa.core.road_frame import (
    Extrinsics,
    fit_ground_plane,
    road_from_ground,
    transform_points,
)


def tilted_ground(rng, roll_deg: float, pitch_deg: float, height: float) -> np.ndarray:
    """Ground points in the frame of a sensor `height` up, rolled and pitched."""
    ground = np.column_stack([rng.uniform(-30, 30, 5000), rng.uniform(-30, 30, 5000),
                              rng.normal(0, 0.01, 5000)])
    T_road_sensor = Extrinsics(z_m=height, roll_rad=np.radians(roll_deg),
                               pitch_rad=np.radians(pitch_deg)).matrix()
    return transform_points(np.linalg.inv(T_road_sensor), ground)


def test_extrinsics_matrix_is_a_rigid_transform_with_the_given_translation() -> None:
    T = Extrinsics(1.0, 2.0, 3.0, 0.1, -0.2, 0.3).matrix()
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], [1.0, 2.0, 3.0])
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)


@pytest.mark.parametrize('values', [[1.0, 2.0], [0, 0, 2, 0, 0, float('nan')]])
def test_extrinsics_refuse_the_wrong_count_or_non_finite_values(values) -> None:
    with pytest.raises(CalibrationError, match='extrinsics'):
        Extrinsics.from_list(values)


def test_auto_calibration_puts_a_tilted_sensors_ground_at_z_zero() -> None:
    rng = np.random.default_rng(1)
    points = tilted_ground(rng, roll_deg=3.0, pitch_deg=-4.0, height=2.0)
    plane = fit_ground_plane(points)
    assert plane.sensor_height_m == pytest.approx(2.0, abs=0.01)
    road = transform_points(road_from_ground(plane), points)
    assert np.abs(road[:, 2]).max() < 0.05
    # the sensor sits on the road-frame z axis, 2 m up
    np.testing.assert_allclose(road_from_ground(plane)[:3, 3], [0, 0, 2.0], atol=0.01)


def test_auto_calibration_skips_a_wall_bigger_than_the_ground() -> None:
    rng = np.random.default_rng(2)
    ground = tilted_ground(rng, 0.0, 0.0, 2.0)[:1500]
    wall = np.column_stack([np.full(6000, 5.0) + rng.normal(0, 0.01, 6000),
                            rng.uniform(-20, 20, 6000), rng.uniform(-2, -0.1, 6000)])
    plane = fit_ground_plane(np.vstack([ground, wall]))
    assert plane.normal[2] > 0.99


def test_auto_calibration_needs_points_below_the_sensor() -> None:
    with pytest.raises(CalibrationError, match='too few points below the sensor'):
        fit_ground_plane(np.ones((100, 3)))


def test_transform_points_names_the_wrong_shape() -> None:
    with pytest.raises(ValueError, match=r'\(N, 3\).*\(4, 2\)'):
        transform_points(np.eye(4), np.zeros((4, 2)))


def test_a_sensor_is_placed_in_the_root_of_the_static_transform_tree() -> None:
    from lidar_fhwa.core.road_frame import transform_to_root

    mount = Extrinsics(0.0, -3.5, 6.0, 0.0, math.radians(45), math.radians(90)).matrix()
    pole = Extrinsics(1.0, 2.0, 0.0).matrix()
    static = {'livox_upper': ('pole', mount), 'pole': ('station', pole)}
    root, T = transform_to_root(static, 'livox_upper')
    assert root == 'station'
    assert np.allclose(T, pole @ mount)
    with pytest.raises(CalibrationError, match="no transform to the frame 'velodyne'"):
        transform_to_root(static, 'velodyne')
    with pytest.raises(CalibrationError, match='cycle'):
        transform_to_root({'a': ('b', pole), 'b': ('a', pole)}, 'a')


def test_sensors_are_placed_only_where_they_hang_from_one_root() -> None:
    from lidar_fhwa.core.road_frame import sensor_poses

    upper = Extrinsics(0.0, -3.5, 6.0, 0.0, math.radians(45), math.radians(90)).matrix()
    lower = Extrinsics(0.0, -3.0, 0.5).matrix()
    tree = {'hap_upper': ('station', upper), 'hap_lower': ('station', lower)}
    root, poses = sensor_poses([tree, tree], ['hap_upper', 'hap_lower'])
    assert root == 'station'
    assert np.allclose(poses[0], upper) and np.allclose(poses[1], lower)
    apart = {'hap_upper': ('station', upper), 'hap_lower': ('map', lower)}
    with pytest.raises(CalibrationError, match=r"different /tf_static roots: \['map', 'station'\]"):
        sensor_poses([apart, apart], ['hap_upper', 'hap_lower'])
