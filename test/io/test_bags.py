"""Tests of reading point topics from bags and writing point bags."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.typesys import Stores, get_typestore

from lidar_fhwa.io import (
    POINT_DTYPE,
    BagError,
    Frame,
    PointBagWriter,
    array_to_pointcloud2,
    frame_to_custom_msg,
    open_point_source,
    read_pcd,
    rosbags_message_types,
    write_point_bag,
)

STAMP_NS = 1_713_492_677_000_000_000


def make_frames(count: int = 3, points: int = 40) -> list[Frame]:
    rng = np.random.default_rng(3)
    frames = []
    for index in range(count):
        cloud = np.zeros(points, dtype=POINT_DTYPE)
        for name in ('x', 'y', 'z', 'intensity'):
            cloud[name] = rng.uniform(-30, 30, points)
        cloud['ring'] = rng.integers(0, 32, points)
        cloud['time'] = np.linspace(0, 0.099, points)
        frames.append(Frame(STAMP_NS + index * 100_000_000, cloud, 'velodyne'))
    return frames


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_written_point_bag_reads_back_frame_for_frame(tmp_path: Path, storage: str) -> None:
    frames = make_frames()
    bag = tmp_path / 'points'
    assert write_point_bag(bag, frames, topic='/lidar/points', storage=storage) == 3
    with open_point_source(bag) as source:
        assert (source.topic, source.msgtype) == ('/lidar/points', 'sensor_msgs/msg/PointCloud2')
        assert source.message_count == 3
        assert (source.start_ns, source.end_ns) == (STAMP_NS, STAMP_NS + 200_000_000)
        entries = list(source.frames())
    assert [e.error for e in entries] == [None] * 3
    for entry, frame in zip(entries, frames, strict=True):
        assert entry.frame is not None
        assert entry.recv_ns == frame.stamp_ns == entry.frame.stamp_ns
        assert entry.frame.frame_id == 'velodyne'
        np.testing.assert_array_equal(entry.frame.points, frame.points)


def test_bare_mcap_file_is_readable(tmp_path: Path) -> None:
    bag = tmp_path / 'points'
    write_point_bag(bag, make_frames(2))
    (mcap,) = bag.glob('*.mcap')
    with open_point_source(mcap) as source:
        assert sum(e.frame is not None for e in source.frames()) == 2


def test_writer_takes_other_messages_beside_the_points(tmp_path: Path) -> None:
    bag = tmp_path / 'sim'
    with PointBagWriter(bag, storage='mcap') as writer:
        for frame in make_frames(2):
            writer.write_frame(frame)
        string = writer.typestore.types['std_msgs/msg/String'](data='truth')
        writer.write('/truth', string, STAMP_NS)
    with open_point_source(bag) as source:
        assert source.topics == {'/points': 'sensor_msgs/msg/PointCloud2',
                                 '/truth': 'std_msgs/msg/String'}
        assert source.topic == '/points'
        with pytest.raises(BagError, match="'/truth'.*'std_msgs/msg/String'"):
            open_point_source(bag, topic='/truth')


def test_nebula_velodyne_scan_bag_decodes_five_frames(nebula_bag: Path) -> None:
    with open_point_source(nebula_bag) as source:
        assert source.msgtype == 'velodyne_msgs/msg/VelodyneScan'
        assert source.topic == '/sensing/lidar/front/velodyne_packets'
        entries = list(source.frames())
    assert len(entries) == 5
    assert all(e.error is None and e.frame is not None for e in entries)
    first = entries[0].frame
    assert first is not None
    assert first.frame_id == 'velodyne_front'
    reference = read_pcd(nebula_bag / 'reference_decode.pcd')
    assert abs(len(first) - len(reference)) / len(reference) <= 0.01
    assert all(len(e.frame) > 25_000 for e in entries if e.frame is not None)


def test_truncated_db3_raises_or_yields_error_entries(nebula_bag: Path, tmp_path: Path) -> None:
    bag = tmp_path / 'cut'
    shutil.copytree(nebula_bag, bag)
    (db3,) = bag.glob('*.db3')
    db3.chmod(0o644)
    db3.write_bytes(db3.read_bytes()[: db3.stat().st_size // 2])
    try:
        with open_point_source(bag) as source:
            entries = list(source.frames())
    except BagError as err:
        assert 'cut' in str(err)
    else:
        assert any(e.error is not None for e in entries) or len(entries) < 5


def test_garbage_metadata_raises_bag_error(tmp_path: Path) -> None:
    bag = tmp_path / 'broken'
    bag.mkdir()
    (bag / 'metadata.yaml').write_text('{{{ this: is: not [yaml')
    with pytest.raises(BagError, match='broken'):
        open_point_source(bag)


def test_missing_path_raises_bag_error_naming_it(tmp_path: Path) -> None:
    with pytest.raises(BagError, match='no_such_bag'):
        open_point_source(tmp_path / 'no_such_bag')


def test_unknown_topic_raises_listing_the_topics(nebula_bag: Path) -> None:
    with pytest.raises(BagError, match=r"no topic '/nope'.*velodyne_packets.*VelodyneScan"):
        open_point_source(nebula_bag, topic='/nope')


def test_bag_without_point_topic_raises_listing_the_topics(tmp_path: Path) -> None:
    bag = tmp_path / 'text'
    with PointBagWriter(bag) as writer:
        writer.write('/chatter', writer.typestore.types['std_msgs/msg/String'](data='x'), 1)
    with pytest.raises(BagError, match="no point topic.*'/chatter'"):
        open_point_source(bag)


def test_ros1_bag_is_read(tmp_path: Path) -> None:
    typestore = get_typestore(Stores.ROS1_NOETIC)
    types = rosbags_message_types(typestore)
    path = tmp_path / 'old.bag'
    frames = make_frames(2)
    with Writer1(path) as writer:
        connection = writer.add_connection('/velodyne_points', 'sensor_msgs/msg/PointCloud2',
                                           typestore=typestore)
        for frame in frames:
            msg = array_to_pointcloud2(frame.points, stamp_ns=frame.stamp_ns, frame_id='v',
                                       types=types)
            raw = typestore.serialize_ros1(msg, 'sensor_msgs/msg/PointCloud2')
            writer.write(connection, frame.stamp_ns, raw)
    with open_point_source(path) as source:
        assert source.topic == '/velodyne_points'
        entries = list(source.frames())
    assert [e.error for e in entries] == [None, None]
    for entry, frame in zip(entries, frames, strict=True):
        assert entry.frame is not None
        np.testing.assert_array_equal(entry.frame.points, frame.points)


def test_livox_custom_msg_bag_round_trips(tmp_path: Path) -> None:
    bag = tmp_path / 'livox'
    frames = make_frames(2)
    with PointBagWriter(bag, storage='sqlite3') as writer:
        for frame in frames:
            writer.write('/livox/lidar', frame_to_custom_msg(frame, writer.typestore),
                         frame.stamp_ns)
    with open_point_source(bag) as source:
        assert source.msgtype == 'livox_ros_driver2/msg/CustomMsg'
        entries = list(source.frames())
    for entry, frame in zip(entries, frames, strict=True):
        assert entry.frame is not None
        assert entry.frame.stamp_ns == frame.stamp_ns
        np.testing.assert_allclose(entry.frame.xyz(), frame.xyz())
        np.testing.assert_allclose(entry.frame.points['time'], frame.points['time'], atol=1e-9)


def test_corrupt_message_becomes_an_error_entry(tmp_path: Path) -> None:
    bag = tmp_path / 'bad'
    frames = make_frames(2)
    with PointBagWriter(bag) as writer:
        writer.write_frame(frames[0])
        msg = array_to_pointcloud2(frames[1].points, stamp_ns=frames[1].stamp_ns,
                                   frame_id='v', types=rosbags_message_types(writer.typestore))
        msg.row_step = 10**6  # claims more data than it has
        writer.write('/points', msg, frames[1].stamp_ns)
    with open_point_source(bag) as source:
        entries = list(source.frames())
    assert entries[0].frame is not None
    assert entries[1].frame is None
    assert entries[1].error is not None
    assert 'PointCloudError' in entries[1].error
