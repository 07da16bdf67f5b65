"""Tests of the Frame record, to_point_frame and PCD files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lidar_fhwa.io import POINT_DTYPE, Frame, PointCloudError, read_pcd, to_point_frame, write_pcd


def make_points(count: int = 10) -> np.ndarray:
    points = np.zeros(count, dtype=POINT_DTYPE)
    points['x'] = np.arange(count)
    points['y'] = -np.arange(count)
    points['z'] = 0.5
    points['intensity'] = 7.0
    points['ring'] = np.arange(count) % 32
    points['time'] = np.linspace(0.0, 0.1, count)
    return points


def test_point_dtype_has_the_velodyne_pointcloud_layout() -> None:
    assert POINT_DTYPE.itemsize == 22
    assert [POINT_DTYPE.fields[n][1] for n in POINT_DTYPE.names] == [0, 4, 8, 12, 16, 18]
    assert POINT_DTYPE['ring'] == np.dtype('<u2')
    assert POINT_DTYPE['time'] == np.dtype('<f4')


def test_frame_rejects_points_of_another_dtype() -> None:
    with pytest.raises(PointCloudError, match='POINT_DTYPE'):
        Frame(0, np.zeros(3, dtype=[('x', 'f4')]), 'v')


def test_frame_point_times_are_float64_absolute_seconds() -> None:
    stamp_ns = 1_713_492_677_464_078_412
    frame = Frame(stamp_ns, make_points(), 'velodyne')
    times = frame.point_times_s()
    assert times.dtype == np.float64
    assert times[-1] - times[0] == pytest.approx(0.1, abs=1e-6)
    assert frame.xyz().shape == (10, 3)


def test_to_point_frame_maps_field_aliases_and_fills_missing_ones() -> None:
    source = np.zeros(4, dtype=[('z', '<f8'), ('x', '>f4'), ('y', '<i2'),
                                ('reflectivity', 'u1'), ('line', 'u1'), ('offset_time', '<u4')])
    source['x'] = [1, 2, 3, 4]
    source['reflectivity'] = 9
    source['line'] = 3
    source['offset_time'] = [0, 1000, 2000, 3000]
    points, dropped = to_point_frame(source)
    assert dropped == 0
    assert points.dtype == POINT_DTYPE
    np.testing.assert_array_equal(points['x'], [1, 2, 3, 4])
    np.testing.assert_array_equal(points['intensity'], 9)
    np.testing.assert_array_equal(points['ring'], 3)
    np.testing.assert_allclose(points['time'], [0, 1e-6, 2e-6, 3e-6])


def test_to_point_frame_drops_non_finite_rows_and_counts_them() -> None:
    source = np.zeros((2, 3), dtype=[('x', 'f4'), ('y', 'f4'), ('z', 'f4')])
    source['x'][0, 1] = np.nan
    source['z'][1, 2] = np.inf
    points, dropped = to_point_frame(source)
    assert dropped == 2
    assert points.shape == (4,)


def test_to_point_frame_raises_without_xyz() -> None:
    with pytest.raises(PointCloudError, match=r"\['z'\]"):
        to_point_frame(np.zeros(2, dtype=[('x', 'f4'), ('y', 'f4')]))
    with pytest.raises(PointCloudError, match='structured'):
        to_point_frame(np.zeros(2))


def test_pcd_round_trip_keeps_every_field(tmp_path: Path) -> None:
    points = make_points(100)
    path = tmp_path / 'cloud.pcd'
    write_pcd(path, points)
    assert b'FIELDS x y z intensity ring time' in path.read_bytes()[:300]
    back = read_pcd(path)
    for name in POINT_DTYPE.names:
        np.testing.assert_array_equal(back[name], points[name])


def test_pcd_reader_reads_ascii_files(tmp_path: Path) -> None:
    path = tmp_path / 'a.pcd'
    path.write_text('VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n'
                    'WIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n')
    back = read_pcd(path)
    np.testing.assert_array_equal(back['z'], [3, 6])


def test_pcd_reader_reads_the_nebula_reference(nebula_bag: Path) -> None:
    reference = read_pcd(nebula_bag / 'reference_decode.pcd')
    assert reference.dtype.names == ('x', 'y', 'z')
    assert reference.shape == (26216,)


def test_pcd_reader_raises_on_truncated_and_compressed_files(tmp_path: Path) -> None:
    path = tmp_path / 'cut.pcd'
    write_pcd(path, make_points(10))
    path.write_bytes(path.read_bytes()[:-5])
    with pytest.raises(PointCloudError, match='data bytes'):
        read_pcd(path)
    path.write_bytes(path.read_bytes().replace(b'DATA binary', b'DATA binary_compressed'))
    with pytest.raises(PointCloudError, match='binary_compressed'):
        read_pcd(path)
    with pytest.raises(PointCloudError, match='missing.pcd'):
        read_pcd(tmp_path / 'missing.pcd')
