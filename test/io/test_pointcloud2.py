"""Tests of PointCloud2 <-> NumPy for rclpy and rosbags messages."""

from __future__ import annotations

import array
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from lidar_fhwa.io import (
    POINT_DTYPE,
    MessageTypes,
    PointCloudError,
    array_to_pointcloud2,
    pointcloud2_to_array,
    rclpy_message_types,
    rosbags_message_types,
    to_point_frame,
)
from lidar_fhwa.io.frame import sensor_indices, with_sensor_field

STAMP_NS = 1_713_492_677_464_078_412


@dataclass(frozen=True)
class Field:
    name: str
    offset: int
    datatype: int
    count: int = 1


@dataclass(frozen=True)
class Cloud:
    """A minimal PointCloud2 stand-in for hand-made layouts."""

    fields: list[Field]
    point_step: int
    width: int
    data: bytes
    height: int = 1
    row_step: int = -1
    is_bigendian: bool = False
    is_dense: bool = True
    header: Any = field(default=None)

    def __post_init__(self) -> None:
        if self.row_step < 0:
            object.__setattr__(self, 'row_step', self.point_step * self.width)


def flavours() -> list[MessageTypes]:
    return [rclpy_message_types(), rosbags_message_types(get_typestore(Stores.ROS2_JAZZY))]


def sample_points(count: int = 50) -> np.ndarray:
    rng = np.random.default_rng(1)
    points = np.zeros(count, dtype=POINT_DTYPE)
    for name in ('x', 'y', 'z', 'intensity'):
        points[name] = rng.uniform(-80, 80, count)
    points['ring'] = rng.integers(0, 32, count)
    points['time'] = np.linspace(0, 0.1, count)
    return points


@pytest.mark.parametrize('types', flavours(), ids=['rclpy', 'rosbags'])
def test_round_trip_keeps_points_stamp_and_frame_id(types: MessageTypes) -> None:
    points = sample_points()
    msg = array_to_pointcloud2(points, stamp_ns=STAMP_NS, frame_id='velodyne', types=types)
    assert isinstance(msg.data, np.ndarray if types.numpy_data else array.array)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1_713_492_677, 464_078_412)
    assert msg.header.frame_id == 'velodyne'
    assert msg.point_step == 22
    assert msg.is_dense
    assert not msg.is_bigendian
    back = pointcloud2_to_array(msg)
    assert back.dtype == POINT_DTYPE
    np.testing.assert_array_equal(back.view(np.uint8), points.view(np.uint8))


def test_rosbags_message_survives_cdr_serialisation() -> None:
    typestore = get_typestore(Stores.ROS2_JAZZY)
    msg = array_to_pointcloud2(sample_points(), stamp_ns=STAMP_NS, frame_id='v',
                               types=rosbags_message_types(typestore))
    raw = typestore.serialize_cdr(msg, 'sensor_msgs/msg/PointCloud2')
    back = typestore.deserialize_cdr(raw, 'sensor_msgs/msg/PointCloud2')
    np.testing.assert_array_equal(pointcloud2_to_array(back), sample_points())


@pytest.mark.parametrize('types', flavours(), ids=['rclpy', 'rosbags'])
def test_nan_cloud_is_not_dense_and_keeps_its_nans(types: MessageTypes) -> None:
    points = sample_points(6)
    points['y'][2] = np.nan
    msg = array_to_pointcloud2(points, stamp_ns=0, frame_id='v', types=types)
    assert not msg.is_dense
    back = pointcloud2_to_array(msg)
    assert np.isnan(back['y'][2])
    assert to_point_frame(back)[1] == 1


@pytest.mark.parametrize('types', flavours(), ids=['rclpy', 'rosbags'])
def test_a_merged_cloud_carries_each_points_sensor(types: MessageTypes) -> None:
    points = sample_points(6)
    points['x'][2] = np.nan
    merged = with_sensor_field(points, np.array([0, 0, 0, 1, 1, 1], np.uint8))
    msg = array_to_pointcloud2(merged, stamp_ns=0, frame_id='station', types=types)
    assert [f.name for f in msg.fields][-1] == 'sensor' and msg.point_step == 23
    back = pointcloud2_to_array(msg)
    kept, dropped = to_point_frame(back)
    assert dropped == 1
    np.testing.assert_array_equal(sensor_indices(back), [0, 0, 1, 1, 1])
    assert len(sensor_indices(back)) == len(kept)
    assert sensor_indices(pointcloud2_to_array(array_to_pointcloud2(
        points, stamp_ns=0, frame_id='v', types=types))) is None


@pytest.mark.parametrize('types', flavours(), ids=['rclpy', 'rosbags'])
def test_organised_cloud_comes_back_flattened_row_by_row(types: MessageTypes) -> None:
    points = sample_points(12).reshape(3, 4)
    msg = array_to_pointcloud2(points, stamp_ns=0, frame_id='os', types=types)
    assert (msg.height, msg.width, msg.row_step) == (3, 4, 88)
    back = pointcloud2_to_array(msg)
    assert back.shape == (12,)
    np.testing.assert_array_equal(back.reshape(3, 4), points)


def test_every_datatype_and_sub_array_fields_round_trip() -> None:
    dtype = np.dtype([('a', 'i1'), ('b', 'u1'), ('c', '<i2'), ('d', '<u2'), ('e', '<i4'),
                      ('f', '<u4'), ('x', '<f4'), ('y', '<f8'), ('z', '<f4', (3,))])
    points = np.zeros(5, dtype=dtype)
    for name in dtype.names:
        values = np.arange(1, 6)
        points[name] = values[:, None] if points[name].ndim > 1 else values
    msg = array_to_pointcloud2(points, stamp_ns=0, frame_id='v', types=flavours()[1])
    assert [f.datatype for f in msg.fields] == [1, 2, 3, 4, 5, 6, 7, 8, 7]
    assert msg.fields[-1].count == 3
    back = pointcloud2_to_array(msg)
    assert back.dtype == dtype
    np.testing.assert_array_equal(back, points)


def test_big_endian_cloud_is_read_with_its_byte_order() -> None:
    dtype = np.dtype([('x', '>f4'), ('y', '>f4'), ('z', '>f4'), ('intensity', '>u2')])
    points = np.zeros(3, dtype=dtype)
    points['x'] = [1.5, -2.25, 3.0]
    points['intensity'] = [1, 256, 65535]
    fields = [Field('x', 0, 7), Field('y', 4, 7), Field('z', 8, 7), Field('intensity', 12, 4)]
    msg = Cloud(fields, 14, 3, points.tobytes(), is_bigendian=True)
    back = pointcloud2_to_array(msg)
    np.testing.assert_array_equal(back['x'], [1.5, -2.25, 3.0])
    np.testing.assert_array_equal(back['intensity'], [1, 256, 65535])
    converted, _ = to_point_frame(back)
    np.testing.assert_array_equal(converted['intensity'], [1, 256, 65535])
    relittled = array_to_pointcloud2(back, stamp_ns=0, frame_id='v', types=flavours()[0])
    assert not relittled.is_bigendian
    np.testing.assert_array_equal(pointcloud2_to_array(relittled)['x'], [1.5, -2.25, 3.0])


def test_padded_ouster_style_layout_with_row_padding_is_read() -> None:
    # Ouster driver layout: x y z pad(4) intensity(f4 @16) t(u4 @20) reflectivity(u2 @24)
    # ring(u2 @26) ambient(u2 @28) pad range(u4 @32), point_step 48; rows padded by 8 bytes.
    dtype = np.dtype({'names': ['x', 'y', 'z', 'intensity', 't', 'reflectivity', 'ring',
                                'ambient', 'range'],
                      'formats': ['<f4', '<f4', '<f4', '<f4', '<u4', '<u2', '<u2', '<u2',
                                  '<u4'],
                      'offsets': [0, 4, 8, 16, 20, 24, 26, 28, 32], 'itemsize': 48})
    height, width = 2, 3
    points = np.zeros((height, width), dtype=dtype)
    points['x'] = np.arange(6).reshape(2, 3)
    points['t'] = 1_000_000
    points['ring'] = [[0, 0, 0], [1, 1, 1]]
    rows = [points[row].tobytes() + b'\xab' * 8 for row in range(height)]
    fields = [Field(name, dtype.fields[name][1], code) for name, code in
              zip(dtype.names, [7, 7, 7, 7, 6, 4, 4, 4, 6], strict=True)]
    msg = Cloud(fields, 48, width, b''.join(rows), height=height, row_step=48 * 3 + 8)
    back = pointcloud2_to_array(msg)
    np.testing.assert_array_equal(back['x'], np.arange(6))
    converted, _ = to_point_frame(back)
    np.testing.assert_array_equal(converted['ring'], [0, 0, 0, 1, 1, 1])
    np.testing.assert_allclose(converted['time'], 1e-3)


def test_velodyne_driver_layout_with_padding_is_read() -> None:
    # velodyne_pointcloud with 4 bytes of padding after z and point_step 32.
    fields = [Field('x', 0, 7), Field('y', 4, 7), Field('z', 8, 7), Field('intensity', 16, 7),
              Field('ring', 20, 4), Field('time', 24, 7)]
    raw = np.zeros(2, dtype={'names': ['x', 'ring', 'time'], 'formats': ['<f4', '<u2', '<f4'],
                             'offsets': [0, 20, 24], 'itemsize': 32})
    raw['x'] = [4, 5]
    raw['ring'] = [31, 2]
    raw['time'] = [0.05, 0.06]
    back = pointcloud2_to_array(Cloud(fields, 32, 2, raw.tobytes()))
    converted, _ = to_point_frame(back)
    np.testing.assert_array_equal(converted['ring'], [31, 2])
    np.testing.assert_allclose(converted['time'], [0.05, 0.06])


def xyz_cloud(**changes: Any) -> Cloud:
    fields = [Field('x', 0, 7), Field('y', 4, 7), Field('z', 8, 7)]
    return replace(Cloud(fields, 12, 4, bytes(48)), **changes)


def test_empty_cloud_gives_an_empty_array() -> None:
    assert pointcloud2_to_array(xyz_cloud(width=0, data=b'')).shape == (0,)


def test_short_data_raises_with_the_sizes() -> None:
    with pytest.raises(PointCloudError, match=r'holds 40 bytes.*48'):
        pointcloud2_to_array(xyz_cloud(data=bytes(40)))


def test_row_step_below_width_times_point_step_raises() -> None:
    with pytest.raises(PointCloudError, match='row_step 40'):
        pointcloud2_to_array(xyz_cloud(row_step=40))


def test_unknown_datatype_raises_naming_the_field() -> None:
    fields = [Field('x', 0, 7), Field('y', 4, 9), Field('z', 8, 7)]
    with pytest.raises(PointCloudError, match="'y' has unknown datatype 9"):
        pointcloud2_to_array(xyz_cloud(fields=fields))


def test_field_reaching_beyond_point_step_raises() -> None:
    fields = [Field('x', 0, 7), Field('y', 4, 7), Field('z', 10, 7)]
    with pytest.raises(PointCloudError, match="'z' spans bytes 10..14 beyond point_step 12"):
        pointcloud2_to_array(xyz_cloud(fields=fields))


def test_overlapping_fields_raise() -> None:
    fields = [Field('x', 0, 7), Field('y', 2, 7), Field('z', 8, 7)]
    with pytest.raises(PointCloudError, match="'x' and 'y' overlap"):
        pointcloud2_to_array(xyz_cloud(fields=fields))


def test_zero_point_step_with_points_raises() -> None:
    with pytest.raises(PointCloudError, match='point_step'):
        pointcloud2_to_array(xyz_cloud(fields=[], point_step=0, row_step=0))


def test_duplicate_field_names_raise() -> None:
    fields = [Field('x', 0, 7), Field('x', 4, 7), Field('z', 8, 7)]
    with pytest.raises(PointCloudError, match="Duplicate PointField name 'x'"):
        pointcloud2_to_array(xyz_cloud(fields=fields))


def test_unsupported_numpy_dtype_cannot_be_written() -> None:
    points = np.zeros(2, dtype=[('x', '<f4'), ('id', '<i8')])
    with pytest.raises(PointCloudError, match="'id'"):
        array_to_pointcloud2(points, stamp_ns=0, frame_id='v', types=flavours()[1])
    with pytest.raises(PointCloudError, match='structured'):
        array_to_pointcloud2(np.zeros(3), stamp_ns=0, frame_id='v', types=flavours()[1])
