"""``sensor_msgs/msg/PointCloud2`` <-> NumPy structured arrays, for any field layout.

Works on rclpy messages (``data`` is an ``array.array('B')``) and on messages
deserialised by rosbags (``data`` is a ``numpy.uint8`` array): only the attributes
are read, so any object with the PointCloud2 fields will do.

Reading keeps the message's own layout (offsets, padding, byte order, sub-array
fields for ``count > 1``, NaNs of non-dense clouds); organised clouds
(``height > 1``) come back flattened row by row, so point ``(row, col)`` is at
``row * width + col``. Writing always produces little-endian data.
"""

from __future__ import annotations

import array
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from .errors import PointCloudError

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

# PointField datatypes (sensor_msgs/msg/PointField constants) and their NumPy codes.
DATATYPES: dict[int, str] = {
    1: 'i1',  # INT8
    2: 'u1',  # UINT8
    3: 'i2',  # INT16
    4: 'u2',  # UINT16
    5: 'i4',  # INT32
    6: 'u4',  # UINT32
    7: 'f4',  # FLOAT32
    8: 'f8',  # FLOAT64
}
_CODES = {code: datatype for datatype, code in DATATYPES.items()}


@dataclass(frozen=True)
class MessageTypes:
    """The message classes one flavour (rclpy or rosbags) builds PointCloud2 from.

    Attributes:
        point_cloud2: ``sensor_msgs/msg/PointCloud2`` class.
        point_field: ``sensor_msgs/msg/PointField`` class.
        header: ``std_msgs/msg/Header`` class.
        time: ``builtin_interfaces/msg/Time`` class.
        numpy_data: True where ``data`` must be a NumPy uint8 array (rosbags), False
            where it is an ``array.array('B')`` (rclpy).

    """

    point_cloud2: type[Any]
    point_field: type[Any]
    header: type[Any]
    time: type[Any]
    numpy_data: bool


def rclpy_message_types() -> MessageTypes:
    """Return the rclpy message classes (imported here, so rclpy stays optional)."""
    from builtin_interfaces.msg import Time
    from sensor_msgs.msg import PointCloud2, PointField
    from std_msgs.msg import Header

    return MessageTypes(PointCloud2, PointField, Header, Time, numpy_data=False)


def rosbags_message_types(typestore: Typestore) -> MessageTypes:
    """Return the message classes of a rosbags typestore (ROS 1 or ROS 2)."""
    types = typestore.types
    return MessageTypes(
        types['sensor_msgs/msg/PointCloud2'],
        types['sensor_msgs/msg/PointField'],
        types['std_msgs/msg/Header'],
        types['builtin_interfaces/msg/Time'],
        numpy_data=True,
    )


def _as_bytes(data: object) -> npt.NDArray[np.uint8]:
    if isinstance(data, np.ndarray):
        return np.ascontiguousarray(data).view(np.uint8).reshape(-1)
    try:
        return np.frombuffer(memoryview(data), dtype=np.uint8)  # type: ignore[arg-type]
    except TypeError:
        return np.asarray(data, dtype=np.uint8).reshape(-1)


def message_dtype(msg: Any) -> np.dtype[np.void]:
    """Return the structured dtype one point of a PointCloud2 message has.

    Raises:
        PointCloudError: On an unknown datatype, a duplicate or empty field name, fields
            that overlap each other or reach beyond ``point_step``.

    """
    order = '>' if msg.is_bigendian else '<'
    point_step = int(msg.point_step)
    names: list[str] = []
    formats: list[Any] = []
    offsets: list[int] = []
    spans: list[tuple[int, int, str]] = []
    for field in msg.fields:
        name = str(field.name)
        if not name:
            msg_ = f'PointField with an empty name at offset {field.offset!r}'
            raise PointCloudError(msg_)
        if name in names:
            msg_ = f'Duplicate PointField name {name!r}'
            raise PointCloudError(msg_)
        code = DATATYPES.get(int(field.datatype))
        if code is None:
            msg_ = f'PointField {name!r} has unknown datatype {field.datatype!r}'
            raise PointCloudError(msg_)
        count = max(int(field.count), 1)  # count 0 is seen in the wild and means 1
        base = np.dtype(order + code)
        offset = int(field.offset)
        end = offset + base.itemsize * count
        if end > point_step:
            msg_ = (
                f'PointField {name!r} spans bytes {offset}..{end} beyond point_step '
                f'{point_step!r}'
            )
            raise PointCloudError(msg_)
        for start, stop, other in spans:
            if offset < stop and start < end:
                msg_ = f'PointFields {other!r} and {name!r} overlap'
                raise PointCloudError(msg_)
        spans.append((offset, end, name))
        names.append(name)
        formats.append(base if count == 1 else (base, (count,)))
        offsets.append(offset)
    return np.dtype(
        {'names': names, 'formats': formats, 'offsets': offsets, 'itemsize': point_step},
    )


def pointcloud2_to_array(msg: Any) -> npt.NDArray[np.void]:
    """Convert a PointCloud2 message into a 1-D structured array (a copy).

    Args:
        msg: rclpy or rosbags ``sensor_msgs/msg/PointCloud2``.

    Returns:
        ``height * width`` points, row by row, in the message's own layout and byte
        order (``is_dense`` false clouds keep their NaNs).

    Raises:
        PointCloudError: If the layout or the data size is inconsistent.

    """
    height, width = int(msg.height), int(msg.width)
    point_step, row_step = int(msg.point_step), int(msg.row_step)
    dtype = message_dtype(msg)
    if height * width == 0:
        return np.zeros(0, dtype=dtype)
    if point_step <= 0:
        msg_ = f'point_step is {point_step!r} for a cloud {width!r} points wide'
        raise PointCloudError(msg_)
    if row_step < width * point_step:
        msg_ = (
            f'row_step {row_step!r} is less than width * point_step = '
            f'{width} * {point_step} = {width * point_step}'
        )
        raise PointCloudError(msg_)
    data = _as_bytes(msg.data)
    if data.size < height * row_step:
        msg_ = (
            f'PointCloud2 data holds {data.size!r} bytes, height * row_step needs '
            f'{height} * {row_step} = {height * row_step}'
        )
        raise PointCloudError(msg_)
    rows = data[: height * row_step].reshape(height, row_step)[:, : width * point_step]
    return np.ascontiguousarray(rows).view(dtype).reshape(-1).copy()


def _point_fields(dtype: np.dtype[np.void], types: MessageTypes) -> list[Any]:
    fields = []
    for name in dtype.names or ():
        sub, offset = dtype.fields[name][:2]  # type: ignore[index]
        base, shape = (sub.base, sub.shape) if sub.shape else (sub, ())
        code = _CODES.get(base.str[1:])
        if code is None:
            msg = f'Field {name!r} has dtype {base!r}, which PointField cannot hold'
            raise PointCloudError(msg)
        count = int(np.prod(shape)) if shape else 1
        fields.append(types.point_field(name=name, offset=offset, datatype=code, count=count))
    return fields


def array_to_pointcloud2(
    points: npt.NDArray[np.void],
    *,
    stamp_ns: int,
    frame_id: str,
    types: MessageTypes,
) -> Any:
    """Build a little-endian PointCloud2 message from a structured array.

    Args:
        points: 1-D (unorganised) or 2-D (organised, ``(height, width)``) structured
            array; its offsets and padding are kept, its byte order made little.
        stamp_ns: Header stamp [ns since the epoch].
        frame_id: Header frame id.
        types: Message classes of the flavour to build (rclpy or rosbags).

    Returns:
        A ``sensor_msgs/msg/PointCloud2`` of the given flavour; ``is_dense`` is False
        when any x, y or z is non-finite.

    Raises:
        PointCloudError: If ``points`` is not a 1-D or 2-D structured array of
            PointField-compatible fields.

    """
    if points.dtype.names is None or points.ndim not in {1, 2}:
        msg = (
            f'Expected a 1-D or 2-D structured array, got dtype {points.dtype!r} '
            f'with shape {points.shape!r}'
        )
        raise PointCloudError(msg)
    height, width = (1, points.shape[0]) if points.ndim == 1 else points.shape
    little = np.ascontiguousarray(points.astype(points.dtype.newbyteorder('<')))
    fields = _point_fields(little.dtype, types)
    dense = True
    for axis in ('x', 'y', 'z'):
        if axis in little.dtype.names and not np.all(np.isfinite(little[axis])):
            dense = False
    raw = little.reshape(-1).view(np.uint8).reshape(-1)
    data: Any = raw.copy() if types.numpy_data else array.array('B', raw.tobytes())
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    header_kwargs: dict[str, Any] = {
        'stamp': types.time(sec=sec, nanosec=nanosec),
        'frame_id': frame_id,
    }
    if 'seq' in getattr(types.header, '__dataclass_fields__', {}):
        header_kwargs['seq'] = 0  # ROS 1 header (rosbags ROS 1 typestore)
    return types.point_cloud2(
        header=types.header(**header_kwargs),
        height=int(height),
        width=int(width),
        fields=fields,
        is_bigendian=False,
        point_step=int(little.dtype.itemsize),
        row_step=int(little.dtype.itemsize * width),
        data=data,
        is_dense=dense,
    )
