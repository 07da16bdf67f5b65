"""Triangle meshes of simple shapes, as plain arrays (no Open3D needed to build them)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .errors import SimConfigError


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh.

    Attributes:
        vertices: (V, 3) float32 vertex coordinates [m].
        triangles: (T, 3) uint32 vertex indices.

    """

    vertices: npt.NDArray[np.float32]
    triangles: npt.NDArray[np.uint32]

    def __post_init__(self) -> None:
        """Check the shapes once."""
        if self.vertices.ndim != 2 or self.vertices.shape[1] != 3:
            msg = f'Mesh vertices must be (V, 3), got {self.vertices.shape!r}'
            raise SimConfigError(msg)
        if self.triangles.ndim != 2 or self.triangles.shape[1] != 3:
            msg = f'Mesh triangles must be (T, 3), got {self.triangles.shape!r}'
            raise SimConfigError(msg)

    def transformed(
        self, rotation: npt.NDArray[np.float64], translation: Sequence[float],
    ) -> Mesh:
        """Return the mesh with ``R @ v + t`` applied to each vertex."""
        rotated = self.vertices.astype(np.float64) @ np.asarray(rotation).T
        vertices = rotated + np.asarray(translation)
        return Mesh(vertices.astype(np.float32), self.triangles)


def _mesh(vertices: npt.ArrayLike, triangles: npt.ArrayLike) -> Mesh:
    return Mesh(np.asarray(vertices, dtype=np.float32), np.asarray(triangles, dtype=np.uint32))


def merge_meshes(meshes: Sequence[Mesh]) -> Mesh:
    """Concatenate meshes into one.

    Raises:
        SimConfigError: If ``meshes`` is empty.

    """
    if not meshes:
        msg = 'Cannot merge an empty list of meshes'
        raise SimConfigError(msg)
    offsets = np.cumsum([0] + [m.vertices.shape[0] for m in meshes[:-1]])
    return _mesh(
        np.concatenate([m.vertices for m in meshes]),
        np.concatenate([m.triangles + offset for m, offset in zip(meshes, offsets, strict=True)]),
    )


def box_mesh(lower: Sequence[float], upper: Sequence[float]) -> Mesh:
    """An axis-aligned box from corner ``lower`` to corner ``upper`` [m].

    Raises:
        SimConfigError: If the box is empty along an axis.

    """
    lo, hi = np.asarray(lower, dtype=np.float64), np.asarray(upper, dtype=np.float64)
    if lo.shape != (3,) or hi.shape != (3,) or not np.all(hi > lo):
        msg = f'Box corners must be 3-vectors with upper > lower, got {lower!r} and {upper!r}'
        raise SimConfigError(msg)
    corners = np.array([[hi[i] if (k >> i) & 1 else lo[i] for i in range(3)] for k in range(8)])
    faces = [(0, 2, 6, 4), (1, 5, 7, 3), (0, 4, 5, 1), (2, 3, 7, 6), (0, 1, 3, 2), (4, 6, 7, 5)]
    triangles = [tri for a, b, c, d in faces for tri in ((a, b, c), (a, c, d))]
    return _mesh(corners, triangles)


def quad_mesh(corners: Sequence[Sequence[float]]) -> Mesh:
    """A planar quadrilateral from four corners in order [m]."""
    return _mesh(corners, [(0, 1, 2), (0, 2, 3)])


def cylinder_mesh(
    center: Sequence[float], radius_m: float, length_m: float, *, axis: int = 2,
    segments: int = 16,
) -> Mesh:
    """A closed cylinder of ``segments`` sides along coordinate ``axis`` (0, 1 or 2).

    Raises:
        SimConfigError: If the radius, length, axis or segment count is invalid.

    """
    if radius_m <= 0 or length_m <= 0 or axis not in (0, 1, 2) or segments < 3:
        msg = (
            f'Invalid cylinder: radius_m={radius_m!r}, length_m={length_m!r}, axis={axis!r}, '
            f'segments={segments!r}'
        )
        raise SimConfigError(msg)
    angles = np.arange(segments) * (2.0 * math.pi / segments)
    circle = np.stack([radius_m * np.cos(angles), radius_m * np.sin(angles)], axis=1)
    # Local frame: the cylinder along z, then the axes rolled so z becomes ``axis``.
    bottom = np.column_stack([circle, np.full(segments, -length_m / 2)])
    top = np.column_stack([circle, np.full(segments, length_m / 2)])
    caps = np.array([[0.0, 0.0, -length_m / 2], [0.0, 0.0, length_m / 2]])
    local = np.concatenate([bottom, top, caps])
    vertices = np.roll(local, shift=axis - 2, axis=1) + np.asarray(center, dtype=np.float64)
    i = np.arange(segments)
    j = (i + 1) % segments
    b_center, t_center = 2 * segments, 2 * segments + 1
    triangles = np.concatenate([
        np.stack([i, j, segments + j], axis=1),
        np.stack([i, segments + j, segments + i], axis=1),
        np.stack([np.full(segments, b_center), j, i], axis=1),
        np.stack([np.full(segments, t_center), segments + i, segments + j], axis=1),
    ])
    return _mesh(vertices, triangles)
