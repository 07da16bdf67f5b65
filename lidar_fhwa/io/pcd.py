"""PCD v0.7 files (Point Cloud Library format): binary writing, binary/ASCII reading."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt

from .errors import PointCloudError
from .frame import POINT_DTYPE

_TYPES = {('F', 4): 'f4', ('F', 8): 'f8', ('U', 1): 'u1', ('U', 2): 'u2', ('U', 4): 'u4',
          ('U', 8): 'u8', ('I', 1): 'i1', ('I', 2): 'i2', ('I', 4): 'i4', ('I', 8): 'i8'}
_HEADER_KEYS = ('VERSION', 'FIELDS', 'SIZE', 'TYPE', 'COUNT', 'WIDTH', 'HEIGHT', 'VIEWPOINT',
                'POINTS', 'DATA')


def write_pcd(path: str | Path, points: npt.NDArray[np.void]) -> None:
    """Write ``POINT_DTYPE`` points as a binary PCD v0.7 file.

    Fields: x y z intensity ring time (SIZE 4 4 4 4 2 4, TYPE F F F F U F); time is
    seconds from the frame stamp, as in the array.

    Raises:
        PointCloudError: If ``points`` is not a 1-D ``POINT_DTYPE`` array.

    """
    if points.dtype != POINT_DTYPE or points.ndim != 1:
        msg = f'write_pcd needs 1-D POINT_DTYPE points, got {points.dtype!r} {points.shape!r}'
        raise PointCloudError(msg)
    count = int(points.shape[0])
    header = (
        '# .PCD v0.7 - Point Cloud Data file format\n'
        'VERSION 0.7\n'
        'FIELDS x y z intensity ring time\n'
        'SIZE 4 4 4 4 2 4\n'
        'TYPE F F F F U F\n'
        'COUNT 1 1 1 1 1 1\n'
        f'WIDTH {count}\n'
        'HEIGHT 1\n'
        'VIEWPOINT 0 0 0 1 0 0 0\n'
        f'POINTS {count}\n'
        'DATA binary\n'
    )
    Path(path).write_bytes(header.encode('ascii') + np.ascontiguousarray(points).tobytes())


def _parse_header(raw: bytes, path: Path) -> tuple[dict[str, list[str]], int]:
    header: dict[str, list[str]] = {}
    pos = 0
    while 'DATA' not in header:
        end = raw.find(b'\n', pos)
        if end < 0:
            msg = f'PCD file {str(path)!r} ends inside its header'
            raise PointCloudError(msg)
        line = raw[pos:end].decode('ascii', errors='replace').strip()
        pos = end + 1
        if not line or line.startswith('#'):
            continue
        key, *values = line.split()
        if key.upper() not in _HEADER_KEYS:
            msg = f'PCD file {str(path)!r} has unknown header line {line!r}'
            raise PointCloudError(msg)
        header[key.upper()] = values
    return header, pos


def _dtype(header: dict[str, list[str]], path: Path) -> np.dtype[np.void]:
    fields = header.get('FIELDS', [])
    sizes = header.get('SIZE', [])
    kinds = header.get('TYPE', [])
    counts = header.get('COUNT', ['1'] * len(fields))
    if not fields or not len(fields) == len(sizes) == len(kinds) == len(counts):
        msg = f'PCD file {str(path)!r} has inconsistent FIELDS/SIZE/TYPE/COUNT: {header!r}'
        raise PointCloudError(msg)
    formats: list[object] = []
    for name, size, kind, count in zip(fields, sizes, kinds, counts, strict=True):
        code = _TYPES.get((kind.upper(), int(size)))
        if code is None:
            msg = f'PCD field {name!r} has unsupported TYPE {kind!r} SIZE {size!r}'
            raise PointCloudError(msg)
        formats.append('<' + code if int(count) == 1 else ('<' + code, (int(count),)))
    names = [name if name != '_' else f'_pad{i}' for i, name in enumerate(fields)]
    return np.dtype({'names': names, 'formats': formats})


def read_pcd(path: str | Path) -> npt.NDArray[np.void]:
    """Read a PCD file (``DATA binary`` or ``ascii``) into a 1-D structured array.

    Any fields are accepted; padding fields named ``_`` become ``_pad<i>``.

    Raises:
        PointCloudError: If the file is missing, malformed, truncated, or uses
            ``binary_compressed``.

    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as err:
        msg = f'Cannot read PCD file {str(path)!r}: {err}'
        raise PointCloudError(msg) from err
    header, start = _parse_header(raw, path)
    dtype = _dtype(header, path)
    try:
        count = int(header.get('POINTS', [''])[0] or
                    int(header['WIDTH'][0]) * int(header['HEIGHT'][0]))
    except (KeyError, ValueError, IndexError) as err:
        msg = f'PCD file {str(path)!r} has no valid POINTS or WIDTH/HEIGHT'
        raise PointCloudError(msg) from err
    kind = header['DATA'][0].lower() if header['DATA'] else ''
    if kind == 'binary':
        need = count * dtype.itemsize
        if len(raw) - start < need:
            msg = f'PCD file {str(path)!r} holds {len(raw) - start} data bytes, needs {need}'
            raise PointCloudError(msg)
        return np.frombuffer(raw, dtype=dtype, count=count, offset=start).copy()
    if kind == 'ascii':
        table = np.loadtxt(raw[start:].decode('ascii').splitlines(), ndmin=2)
        if table.shape[0] != count:
            msg = f'PCD file {str(path)!r} holds {table.shape[0]} rows, POINTS says {count}'
            raise PointCloudError(msg)
        out = np.zeros(count, dtype=dtype)
        column = 0
        for name in dtype.names or ():
            width = int(np.prod(dtype[name].shape)) if dtype[name].shape else 1
            values = table[:, column:column + width]
            out[name] = values.reshape(out[name].shape)
            column += width
        return out
    msg = f'PCD file {str(path)!r} has unsupported DATA {kind!r} (binary or ascii only)'
    raise PointCloudError(msg)
