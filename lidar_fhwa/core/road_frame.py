"""The road frame (DESIGN.md, "Frames"): x along the direction of travel, y left, z up, origin
on the ground below the sensor; and the transforms into it.

The road frame comes from configured extrinsics, or from auto-calibration: the ground plane by
RANSAC (Open3D's `segment_plane`) and, until tracking supplies the travel direction, the
sensor's own x axis projected onto the ground.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from lidar_fhwa.core.errors import CalibrationError


@dataclass(frozen=True)
class Extrinsics:
    """Pose of a sensor in the road frame: translation in m, roll/pitch/yaw in rad (ZYX)."""

    x_m: float = 0.0
    y_m: float = 0.0
    z_m: float = 0.0
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rad: float = 0.0

    @classmethod
    def from_list(cls, values: list[float] | tuple[float, ...]) -> Extrinsics:
        """From `[x, y, z, roll, pitch, yaw]` (m, rad), the layout of the parameter files."""
        if len(values) != 6:
            msg = f'extrinsics need 6 values [x, y, z, roll, pitch, yaw], got {list(values)!r}'
            raise CalibrationError(msg)
        if not all(np.isfinite(v) for v in values):
            msg = f'extrinsics must be finite, got {list(values)!r}'
            raise CalibrationError(msg)
        return cls(*(float(v) for v in values))

    def matrix(self) -> npt.NDArray[np.float64]:
        """T_road_sensor, 4 x 4."""
        cr, sr = np.cos(self.roll_rad), np.sin(self.roll_rad)
        cp, sp = np.cos(self.pitch_rad), np.sin(self.pitch_rad)
        cy, sy = np.cos(self.yaw_rad), np.sin(self.yaw_rad)
        rot_x = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
        rot_y = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
        rot_z = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
        T = np.eye(4)
        T[:3, :3] = rot_z @ rot_y @ rot_x
        T[:3, 3] = (self.x_m, self.y_m, self.z_m)
        return T


@dataclass(frozen=True)
class GroundPlane:
    """Plane `normal . p + offset = 0` in the sensor frame; normal unit length, pointing up."""

    normal: npt.NDArray[np.float64]
    offset_m: float
    inlier_fraction: float

    @property
    def sensor_height_m(self) -> float:
        """Distance of the sensor origin above the plane."""
        return float(self.offset_m)


@dataclass(frozen=True)
class GroundFitConfig:
    distance_threshold_m: float = 0.08
    iterations: int = 500
    max_tilt_deg: float = 30.0  # a ground normal further from sensor z than this is a wall
    min_points: int = 500
    seed: int = 0


def transform_points(
    T_to_from: npt.NDArray[np.float64], xyz: npt.NDArray[np.floating]
) -> npt.NDArray[np.float64]:
    """Apply a 4 x 4 transform to (N, 3) points."""
    xyz = np.asarray(xyz, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        msg = f'points must have shape (N, 3), got {xyz.shape!r}'
        raise ValueError(msg)
    return xyz @ T_to_from[:3, :3].T + T_to_from[:3, 3]


def fit_ground_plane(
    xyz: npt.NDArray[np.floating], config: GroundFitConfig = GroundFitConfig()
) -> GroundPlane:
    """The ground under a roughly upright sensor, by RANSAC over the points below it."""
    import open3d as o3d  # costs a second to import: only where auto-calibration is used

    xyz = np.asarray(xyz, dtype=np.float64)
    xyz = xyz[np.isfinite(xyz).all(axis=1)]
    below = xyz[xyz[:, 2] < 0.0]
    if len(below) < config.min_points:
        msg = (f'too few points below the sensor to find the ground: {len(below)!r} '
               f'(need {config.min_points})')
        raise CalibrationError(msg)
    o3d.utility.random.seed(config.seed)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(below))
    remaining = cloud
    cos_max = np.cos(np.radians(config.max_tilt_deg))
    # The largest plane may be a building face: take the largest one that is level enough.
    for _ in range(4):
        if len(remaining.points) < config.min_points:
            break
        model, inliers = remaining.segment_plane(
            distance_threshold=config.distance_threshold_m, ransac_n=3,
            num_iterations=config.iterations)
        normal = np.asarray(model[:3], dtype=np.float64)
        offset = float(model[3])
        scale = np.linalg.norm(normal)
        normal, offset = normal / scale, offset / scale
        if normal[2] < 0:
            normal, offset = -normal, -offset
        if normal[2] >= cos_max and offset > 0:
            return GroundPlane(normal=normal, offset_m=offset,
                               inlier_fraction=len(inliers) / len(below))
        remaining = remaining.select_by_index(inliers, invert=True)
    msg = f'no level ground plane within {config.max_tilt_deg!r} deg of the sensor z axis'
    raise CalibrationError(msg)


def road_from_ground(
    plane: GroundPlane,
    travel_direction: npt.NDArray[np.float64] | None = None,
) -> npt.NDArray[np.float64]:
    """T_road_sensor from the ground plane and a travel direction in the sensor frame.

    Without a travel direction the sensor's x axis stands in for it; tracking can supply the
    real one later (the mean velocity of the first tracks).
    """
    z_axis = plane.normal
    direction = np.array([1.0, 0.0, 0.0]) if travel_direction is None else travel_direction
    x_axis = direction - np.dot(direction, z_axis) * z_axis
    if np.linalg.norm(x_axis) < 1e-6:
        msg = f'travel direction {direction!r} is perpendicular to the ground'
        raise CalibrationError(msg)
    x_axis = x_axis / np.linalg.norm(x_axis)
    y_axis = np.cross(z_axis, x_axis)
    R_sensor_road = np.stack([x_axis, y_axis, z_axis], axis=1)
    T = np.eye(4)
    T[:3, :3] = R_sensor_road.T
    # The sensor origin lies sensor_height above the ground, straight over the road origin.
    T[:3, 3] = (0.0, 0.0, plane.sensor_height_m)
    return T


def transform_to_root(static: dict[str, tuple[str, npt.NDArray[np.float64]]],
                      frame: str) -> tuple[str, npt.NDArray[np.float64]]:
    """``frame``'s pose in the root of a static transform tree, as ``/tf_static`` gives it.

    Args:
        static: Per child frame, its parent frame and ``T_parent_child`` (4, 4).
        frame: The frame to place (a sensor's ``header.frame_id``).

    Returns:
        The root frame's name and ``T_root_frame``.

    Raises:
        CalibrationError: If ``frame`` is not in the tree or the tree has a cycle.

    """
    if frame not in static:
        msg = f'/tf_static has no transform to the frame {frame!r}; it has {sorted(static)}'
        raise CalibrationError(msg)
    T, seen = np.eye(4), {frame}
    while frame in static:
        parent, T_parent = static[frame]
        T = np.asarray(T_parent, np.float64) @ T
        if parent in seen:
            msg = f'/tf_static has a cycle through {parent!r}'
            raise CalibrationError(msg)
        seen.add(parent)
        frame = parent
    return frame, T


def sensor_poses(trees: Sequence[dict[str, tuple[str, npt.NDArray[np.float64]]]],
                 frames: Sequence[str]) -> tuple[str, list[npt.NDArray[np.float64]]]:
    """Each sensor's pose in the one root that its static transform tree hangs from.

    Args:
        trees: Per sensor, the static transforms it is placed by (one bag's ``/tf_static``
            each, or the same live tree for all).
        frames: Per sensor, its clouds' ``header.frame_id``.

    Returns:
        The root frame's name and each sensor's ``T_root_sensor``.

    Raises:
        CalibrationError: If a frame is not in its tree, a tree has a cycle, or the sensors
            hang from different roots (their poses could not be merged).

    """
    placed = [transform_to_root(tree, frame) for tree, frame in zip(trees, frames, strict=True)]
    roots = sorted({root for root, _ in placed})
    if len(roots) > 1:
        msg = f'the sensors hang from different /tf_static roots: {roots}'
        raise CalibrationError(msg)
    return roots[0], [T for _, T in placed]
