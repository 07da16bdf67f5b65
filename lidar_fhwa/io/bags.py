"""Point clouds from ROS 1 and ROS 2 bags, and writing ROS 2 point bags (rosbags).

Readable: ROS 2 bag directories (sqlite3 or mcap, compressed in file or message mode),
bare ``.db3`` / ``.mcap`` files, and ROS 1 ``.bag`` files. Point topics are
``sensor_msgs/msg/PointCloud2``, ``velodyne_msgs/msg/VelodyneScan`` and
``livox_ros_driver2/msg/CustomMsg``.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, Self

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from .errors import BagError
from .frame import Frame, to_point_frame
from .livox import LIVOX_CUSTOM_MSG, LIVOX_CUSTOM_POINT, custom_msg_to_frame
from .pointcloud2 import array_to_pointcloud2, pointcloud2_to_array, rosbags_message_types
from .velodyne import VelodyneConfig, decode_scan_packets

POINTCLOUD2 = 'sensor_msgs/msg/PointCloud2'
VELODYNE_SCAN = 'velodyne_msgs/msg/VelodyneScan'
LIVOX_CUSTOM = 'livox_ros_driver2/msg/CustomMsg'
POINT_MSGTYPES = (POINTCLOUD2, VELODYNE_SCAN, LIVOX_CUSTOM)
"""Message types a point source reads, in order of preference."""

_EXTRA_TYPES = {
    'velodyne_msgs/msg/VelodyneScan': 'std_msgs/Header header\nVelodynePacket[] packets\n',
    'velodyne_msgs/msg/VelodynePacket': 'builtin_interfaces/Time stamp\nuint8[1206] data\n',
    'livox_ros_driver2/msg/CustomMsg': LIVOX_CUSTOM_MSG,
    'livox_ros_driver2/msg/CustomPoint': LIVOX_CUSTOM_POINT,
}
_STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
PROJECT_MSG_DIR = Path(__file__).resolve().parents[2] / 'lidar_fhwa_msgs' / 'msg'
"""The ``.msg`` files of ``lidar_fhwa_msgs`` in the source tree this package runs from."""


def ingest_typestore(store: Stores = Stores.ROS2_JAZZY) -> Typestore:
    """Return a typestore with the Velodyne and Livox driver messages registered."""
    typestore = get_typestore(store)
    types: dict[str, Any] = {}
    for name, text in _EXTRA_TYPES.items():
        types.update(get_types_from_msg(text, name))
    typestore.register(types)
    return typestore


def project_typestore(store: Stores = Stores.ROS2_JAZZY) -> Typestore:
    """Return :func:`ingest_typestore` with every ``lidar_fhwa_msgs`` message registered too.

    Read from the ``.msg`` files themselves, so bags of ground truth and results can be
    written and read without the colcon build.

    Raises:
        BagError: If the message definitions are missing.

    """
    files = sorted(PROJECT_MSG_DIR.glob('*.msg'))
    if not files:
        msg = f'No lidar_fhwa_msgs definitions in {str(PROJECT_MSG_DIR)!r}'
        raise BagError(msg)
    typestore = ingest_typestore(store)
    types: dict[str, Any] = {}
    for path in files:
        types.update(get_types_from_msg(path.read_text(), f'lidar_fhwa_msgs/msg/{path.stem}'))
    typestore.register(types)
    return typestore


@dataclass(frozen=True)
class BagFrame:
    """One message of a point topic.

    Attributes:
        recv_ns: Bag log (receive) time [ns].
        frame: The decoded frame, or None where the message could not be decoded.
        error: Why the message could not be decoded, or None.

    """

    recv_ns: int
    frame: Frame | None
    error: str | None = None


def _stamp_ns(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def decode_point_message(
    msg: Any,
    msgtype: str,
    velodyne: VelodyneConfig | None = None,
) -> Frame:
    """Decode a deserialised point message into a Frame.

    PointCloud2 rows with non-finite coordinates are dropped.

    Raises:
        IngestError: If the message cannot be decoded (BagError, PacketError,
            PointCloudError); rosbags may raise its own errors for unreadable data.

    """
    if msgtype == POINTCLOUD2:
        stamp_ns = _stamp_ns(msg.header)
        points, _ = to_point_frame(pointcloud2_to_array(msg), stamp_ns=stamp_ns)
        return Frame(stamp_ns, points, str(msg.header.frame_id))
    if msgtype == VELODYNE_SCAN:
        packets = [(_stamp_ns(packet), packet.data) for packet in msg.packets]
        packets = [(stamp * 1e-9, bytes(data)) for stamp, data in packets]
        return decode_scan_packets(packets, velodyne, frame_id=str(msg.header.frame_id))
    if msgtype == LIVOX_CUSTOM:
        return custom_msg_to_frame(msg)
    error = f'Message type {msgtype!r} is not one of {POINT_MSGTYPES!r}'
    raise BagError(error)


class BagPointSource:
    """The frames of one point topic of a bag. Use :func:`open_point_source`."""

    def __init__(
        self,
        path: Path,
        *,
        topic: str | None = None,
        velodyne: VelodyneConfig | None = None,
    ) -> None:
        """Open the bag and pick the topic.

        Raises:
            BagError: If the bag cannot be opened or holds no such point topic.

        """
        self.path = path
        self.velodyne = velodyne
        if not path.exists():
            msg = f'Bag {str(path)!r} does not exist'
            raise BagError(msg)
        # rosbags raises several unrelated types (ReaderError, AnyReaderError, sqlite3
        # and mcap errors, YAML and OS errors) on broken bags: any of them is a BagError.
        try:
            self._reader = AnyReader([path], default_typestore=ingest_typestore())
            self._reader.open()
        except Exception as err:
            msg = f'Cannot open bag {str(path)!r}: {type(err).__name__}: {err}'
            raise BagError(msg) from err
        try:
            self._select(topic)
        except BagError:
            self.close()
            raise

    def _select(self, topic: str | None) -> None:
        connections = self._reader.connections
        available = {c.topic: c.msgtype for c in connections}
        if topic is None:
            for msgtype in POINT_MSGTYPES:
                topic = next((c.topic for c in connections if c.msgtype == msgtype), None)
                if topic is not None:
                    break
            if topic is None:
                msg = f'Bag {str(self.path)!r} has no point topic; its topics: {available!r}'
                raise BagError(msg)
        if topic not in available:
            msg = f'Bag {str(self.path)!r} has no topic {topic!r}; its topics: {available!r}'
            raise BagError(msg)
        if available[topic] not in POINT_MSGTYPES:
            msg = (
                f'Topic {topic!r} of bag {str(self.path)!r} has type {available[topic]!r}, '
                f'not one of {POINT_MSGTYPES!r}'
            )
            raise BagError(msg)
        self.topic: str = topic
        """The point topic read."""
        self.msgtype: str = available[topic]
        """Its message type."""
        self._connections = [c for c in connections if c.topic == topic]
        self.message_count: int = sum(c.msgcount for c in self._connections)
        """Number of messages on the topic."""
        self.start_ns: int = int(self._reader.start_time)
        """Bag start time [ns]."""
        # rosbags' end_time is exclusive (last log time + 1 ns).
        self.end_ns: int = max(self.start_ns, int(self._reader.end_time) - 1)
        """Log time of the bag's last message [ns]."""

    @property
    def topics(self) -> Mapping[str, str]:
        """All topics of the bag and their message types."""
        return {c.topic: c.msgtype for c in self._reader.connections}

    def frames(self) -> Iterator[BagFrame]:
        """Yield one :class:`BagFrame` per message, in log-time order.

        A message that fails to deserialise or decode yields an entry with ``error``
        set; a storage failure while reading yields one last error entry.
        """
        messages = self._reader.messages(connections=self._connections)
        recv_ns = self.start_ns
        while True:
            try:
                connection, recv_ns, raw = next(messages)
            except StopIteration:
                return
            except Exception as err:  # noqa: BLE001 - storage failures come in many types
                yield BagFrame(recv_ns, None, f'bag read failed: {type(err).__name__}: {err}')
                return
            try:
                msg = self._reader.deserialize(raw, connection.msgtype)
                frame = decode_point_message(msg, connection.msgtype, self.velodyne)
            except Exception as err:  # noqa: BLE001 - a bad message is a counted drop
                yield BagFrame(recv_ns, None, f'{type(err).__name__}: {err}')
                continue
            yield BagFrame(recv_ns, frame, None)

    def close(self) -> None:
        """Close the bag."""
        self._reader.close()

    def __enter__(self) -> Self:
        """Return self."""
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        """Close the bag."""
        self.close()


def open_point_source(
    path: str | Path,
    *,
    topic: str | None = None,
    velodyne: VelodyneConfig | None = None,
) -> BagPointSource:
    """Open a bag and select its point topic.

    Args:
        path: ROS 2 bag directory, bare ``.db3``/``.mcap`` file, or ROS 1 ``.bag``.
        topic: Topic to read; default the first PointCloud2 topic, else the first
            VelodyneScan topic, else the first Livox CustomMsg topic.
        velodyne: Decoder settings for VelodyneScan topics (default: auto-detect).

    Raises:
        BagError: If the bag is missing or broken, or holds no such point topic (the
            message lists the topics there are).

    """
    return BagPointSource(Path(path), topic=topic, velodyne=velodyne)


class PointBagWriter:
    """Write a ROS 2 bag: point frames as PointCloud2 and any other messages.

    Use as a context manager. Connections are created on first use of a topic.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        storage: str = 'mcap',
        typestore: Typestore | None = None,
        compress: bool = False,
    ) -> None:
        """Create the bag (``path`` must not exist yet).

        ``compress`` zstd-compresses an mcap bag's chunks (storage-level compression: any
        mcap reader, ``ros2 bag`` and Foxglove read it as it is).

        Raises:
            BagError: If ``storage`` is unknown or the bag cannot be created.

        """
        if storage not in _STORAGES:
            msg = f'storage must be one of {sorted(_STORAGES)!r}, got {storage!r}'
            raise BagError(msg)
        self.path = Path(path)
        self.typestore = typestore or ingest_typestore()
        self._types = rosbags_message_types(self.typestore)
        self._connections: dict[str, Any] = {}
        self._writer = Writer(self.path, version=9, storage_plugin=_STORAGES[storage])
        if compress:
            if storage != 'mcap':
                msg = f'compress needs mcap storage, got {storage!r}'
                raise BagError(msg)
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        try:
            self._writer.open()
        except Exception as err:
            msg = f'Cannot create bag {str(self.path)!r}: {err}'
            raise BagError(msg) from err

    def add_connection(self, topic: str, msgtype: str) -> None:
        """Declare ``topic`` with ``msgtype`` (idempotent for the same type).

        Raises:
            BagError: If the topic exists with another type.

        """
        if topic in self._connections:
            if self._connections[topic].msgtype != msgtype:
                msg = f'Topic {topic!r} already has type {self._connections[topic].msgtype!r}'
                raise BagError(msg)
            return
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self.typestore,
        )

    def write(self, topic: str, msg: Any, recv_ns: int) -> None:
        """Serialise a rosbags message and write it at log time ``recv_ns`` [ns]."""
        self.add_connection(topic, msg.__msgtype__)
        raw = self.typestore.serialize_cdr(msg, msg.__msgtype__)
        self._writer.write(self._connections[topic], int(recv_ns), raw)

    def write_frame(
        self,
        frame: Frame,
        *,
        topic: str = '/points',
        frame_id: str | None = None,
        recv_ns: int | None = None,
    ) -> None:
        """Write a frame as PointCloud2 (``POINT_DTYPE`` layout), logged at its stamp."""
        msg = array_to_pointcloud2(
            frame.points, stamp_ns=frame.stamp_ns, frame_id=frame_id or frame.frame_id,
            types=self._types,
        )
        self.write(topic, msg, frame.stamp_ns if recv_ns is None else recv_ns)

    def close(self) -> None:
        """Finish the bag (writes metadata.yaml)."""
        self._writer.close()

    def __enter__(self) -> Self:
        """Return self."""
        return self

    def __exit__(self, *_: object) -> None:
        """Finish the bag."""
        self.close()


def write_point_bag(
    path: str | Path,
    frames: Iterable[Frame],
    *,
    topic: str = '/points',
    frame_id: str | None = None,
    storage: str = 'mcap',
    extra: Iterable[tuple[str, Any, int]] | None = None,
) -> int:
    """Write frames as ``sensor_msgs/msg/PointCloud2`` into a new ROS 2 bag.

    Args:
        path: Bag directory to create.
        frames: Frames to write, each logged at its stamp.
        topic: Point topic.
        frame_id: Overrides each frame's frame id.
        storage: ``'mcap'`` or ``'sqlite3'``.
        extra: Further ``(topic, rosbags message, recv_ns)`` to write.

    Returns:
        The number of frames written.

    """
    count = 0
    with PointBagWriter(path, storage=storage) as writer:
        writer.add_connection(topic, POINTCLOUD2)
        for frame in frames:
            writer.write_frame(frame, topic=topic, frame_id=frame_id)
            count += 1
        for extra_topic, msg, recv_ns in extra or ():
            writer.write(extra_topic, msg, recv_ns)
    return count


def _transform_matrix(transform: Any) -> np.ndarray:  # noqa: ANN401 (geometry_msgs/Transform)
    from scipy.spatial.transform import Rotation  # noqa: PLC0415

    q, t = transform.rotation, transform.translation
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
    T[:3, 3] = (t.x, t.y, t.z)
    return T


def static_transforms_of_messages(messages: Iterable[Any]) -> dict[str, tuple[str, np.ndarray]]:
    """Per child frame, its parent and ``T_parent_child``, from ``tf2_msgs/TFMessage``s
    (rosbags' or rclpy's: the fields are the same); a later transform of a child wins."""
    static: dict[str, tuple[str, np.ndarray]] = {}
    for message in messages:
        for stamped in message.transforms:
            static[str(stamped.child_frame_id)] = (str(stamped.header.frame_id),
                                                   _transform_matrix(stamped.transform))
    return static


def read_bag_frames_and_transforms(path: str | Path, topics: Sequence[str | None]
                                   ) -> tuple[list[str], dict[str, tuple[str, np.ndarray]]]:
    """The ``header.frame_id`` of each point topic's first message, and the bag's
    ``/tf_static`` (empty where it has none).

    Raises:
        BagError: If the bag cannot be read, or a topic has no message.

    """
    frames = []
    for topic in topics:
        with open_point_source(Path(path), topic=topic) as source:
            first = next((f for f in source.frames() if f.frame is not None), None)
            if first is None:
                msg = f'Bag {str(path)!r}: topic {source.topic!r} has no readable message'
                raise BagError(msg)
            frames.append(first.frame.frame_id)
    try:
        with AnyReader([Path(path)], default_typestore=ingest_typestore()) as reader:
            connections = [c for c in reader.connections if c.topic == '/tf_static']
            # rosbags reads every topic for an empty list of connections.
            messages = [reader.deserialize(raw, c.msgtype)
                        for c, _, raw in reader.messages(connections=connections)
                        ] if connections else []
    except Exception as err:
        msg = f'Cannot read /tf_static of bag {str(path)!r}: {type(err).__name__}: {err}'
        raise BagError(msg) from err
    return frames, static_transforms_of_messages(messages)
