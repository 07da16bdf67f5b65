"""One simulated LiDAR sweep: cast the sensor's rays into a scene, measure, label."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..io.frame import POINT_DTYPE, Frame
from .errors import SimError
from .scene import RoadScene
from .sensors import MountingPose, SpinningLidar


@dataclass(frozen=True)
class SimulatedFrame:
    """A simulated sweep and its ground truth.

    Attributes:
        frame: The points in the sensor frame (``POINT_DTYPE``, in firing order).
        label: (M,) int32 per point: the vehicle id hit, or -1 for background.

    """

    frame: Frame
    label: npt.NDArray[np.int32]

    def __post_init__(self) -> None:
        """Check the label shape once."""
        if self.label.shape != (len(self.frame),):
            msg = f'label must have shape {(len(self.frame),)!r}, got {self.label.shape!r}'
            raise SimError(msg)


def simulate_frame(
    lidar: SpinningLidar,
    mount: MountingPose,
    scene: RoadScene,
    *,
    sweep_start_s: float,
    stamp_ns: int,
    rng: np.random.Generator,
    frame_id: str = 'velodyne',
) -> SimulatedFrame:
    """Simulate the sweep that starts at scene time ``sweep_start_s``.

    Args:
        lidar: Beam and measurement model.
        mount: Sensor pose in the road frame.
        scene: What the rays hit.
        sweep_start_s: Scene time of the first block [s]; vehicles move from there.
        stamp_ns: Header stamp of the frame (time of its first block) [ns].
        rng: Noise and dropout source.
        frame_id: Frame id of the points (they are in the sensor frame).

    """
    rays = lidar.rays
    T_road_sensor = mount.T_road_sensor()
    directions = rays.directions @ T_road_sensor[:3, :3].T
    origins = np.broadcast_to(T_road_sensor[:3, 3], directions.shape)
    hits = scene.cast(origins, directions, sweep_start_s + rays.time_s)
    returns = lidar.measure(hits.range_m, hits.cos_incidence, hits.reflectivity, rng)
    index = returns.ray_index
    xyz = rays.directions[index] * returns.range_m[:, None]
    points = np.zeros(index.shape[0], dtype=POINT_DTYPE)
    points['x'], points['y'], points['z'] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    points['intensity'] = returns.intensity
    points['ring'] = rays.ring[index]
    points['time'] = rays.time_s[index]
    return SimulatedFrame(Frame(stamp_ns, points, frame_id), hits.label[index])
