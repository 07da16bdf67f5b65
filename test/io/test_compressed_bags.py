"""Compressed ROS 2 bags read like plain ones."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from lidar_fhwa.io import (
    POINT_DTYPE,
    array_to_pointcloud2,
    open_point_source,
    rosbags_message_types,
)


@pytest.mark.parametrize('storage', [StoragePlugin.SQLITE3, StoragePlugin.MCAP])
@pytest.mark.parametrize('mode', [CompressionMode.FILE, CompressionMode.MESSAGE])
def test_a_zstd_compressed_bag_yields_its_frames(tmp_path: Path, storage, mode) -> None:
    store = get_typestore(Stores.ROS2_JAZZY)
    points = np.zeros(500, dtype=POINT_DTYPE)
    points['x'] = np.arange(500)
    path = tmp_path / 'compressed'
    writer = Writer(path, version=8, storage_plugin=storage)
    writer.set_compression(mode, CompressionFormat.ZSTD)
    with writer:
        conn = writer.add_connection('/points', 'sensor_msgs/msg/PointCloud2', typestore=store)
        for i in range(3):
            stamp = 1_780_000_000_000_000_000 + i * 100_000_000
            msg = array_to_pointcloud2(points, stamp_ns=stamp, frame_id='velodyne',
                                       types=rosbags_message_types(store))
            writer.write(conn, stamp, store.serialize_cdr(msg, 'sensor_msgs/msg/PointCloud2'))
    with open_point_source(path) as bag:
        frames = [item.frame for item in bag.frames()]
    assert [len(f) for f in frames] == [500, 500, 500]
    np.testing.assert_array_equal(frames[2].points['x'], points['x'])
