"""What segmentation hands to tracking, and tracking to reconstruction (road frame, no ROS).

Road frame: x along the direction of travel, y left, z up, origin on the ground below the
sensor. Points are ``POINT_DTYPE`` arrays (``lidar_fhwa.io.frame``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import numpy.typing as npt

from .errors import CoreError


@dataclass(frozen=True)
class OrientedBox:
    """A box on the ground: an oriented rectangle in x-y, from ``z_min_m`` to ``z_max_m``.

    Attributes:
        center_x_m: Road x of the rectangle's centre [m].
        center_y_m: Road y of the rectangle's centre [m].
        length_m: Extent along the heading [m].
        width_m: Extent across the heading [m].
        heading_rad: Yaw of the long axis from road x, counter-clockwise, in (-pi, pi].
        z_min_m: Lowest point [m].
        z_max_m: Highest point [m] (the object's height above the ground).

    """

    center_x_m: float
    center_y_m: float
    length_m: float
    width_m: float
    heading_rad: float
    z_min_m: float = 0.0
    z_max_m: float = 0.0

    def __post_init__(self) -> None:
        """Check the values once."""
        values = (self.center_x_m, self.center_y_m, self.length_m, self.width_m,
                  self.heading_rad, self.z_min_m, self.z_max_m)
        if not all(math.isfinite(v) for v in values) or self.length_m < 0 or self.width_m < 0:
            msg = f'OrientedBox needs finite values and non-negative extents, got {values!r}'
            raise CoreError(msg)

    @property
    def center(self) -> npt.NDArray[np.float64]:
        """(2,) centre in road x-y [m]."""
        return np.array([self.center_x_m, self.center_y_m])

    @property
    def area_m2(self) -> float:
        """Top-view area [m^2]."""
        return self.length_m * self.width_m

    def corners(self) -> npt.NDArray[np.float64]:
        """(4, 2) corners in road x-y, counter-clockwise from front-left."""
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        along, across = np.array([c, s]), np.array([-s, c])
        half_l, half_w = self.length_m / 2, self.width_m / 2
        signs = ((1, 1), (-1, 1), (-1, -1), (1, -1))
        return np.array([self.center + a * half_l * along + b * half_w * across
                         for a, b in signs])

    @cached_property
    def xy_bounds(self) -> tuple[float, float, float, float]:
        """x min, x max, y min, y max of the corners [m]: kept, as tracking asks it often."""
        corners = self.corners()
        return (float(corners[:, 0].min()), float(corners[:, 0].max()),
                float(corners[:, 1].min()), float(corners[:, 1].max()))


@dataclass(frozen=True)
class Detection:
    """One object segmented out of one frame.

    Attributes:
        stamp_ns: Sensor time of the frame [ns].
        box: Its fitted box.
        points: Its points in the road frame (``POINT_DTYPE``).

    """

    stamp_ns: int
    box: OrientedBox
    points: npt.NDArray[np.void] = field(repr=False)

    @property
    def point_count(self) -> int:
        """Number of points."""
        return int(self.points.shape[0])


DENSE_FRAME_SHARE = 0.2
"""A frame with fewer points than this share of a pass's densest is too sparse to register
(reconstruction's default ``min_peak_share``)."""


def spread_frames(point_counts: npt.ArrayLike, max_frames: int,
                  min_points: float = 1) -> list[int]:
    """Indices of the frames with at least ``min_points`` points, at most ``max_frames`` of
    them, spread evenly over the pass by frame, oldest first.

    Raises:
        CoreError: If ``max_frames`` is below 1.

    """
    if max_frames < 1:
        msg = f'max_frames must be at least 1, got {max_frames!r}'
        raise CoreError(msg)
    kept = np.flatnonzero(np.asarray(point_counts) >= min_points)
    if len(kept) > max_frames:
        kept = kept[np.linspace(0, len(kept) - 1, max_frames).round().astype(int)]
    return kept.tolist()
