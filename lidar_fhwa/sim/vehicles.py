"""Parametric vehicles (body boxes on wheels) moving along the road at constant speed.

Vehicle frame: origin on the ground at the centre of the footprint, x forward (direction
of travel), y left, z up. A vehicle drives along road x in a lane at constant speed; a
negative speed drives towards -x (the vehicle is turned round).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .errors import SimConfigError
from .mesh import Mesh, box_mesh, cylinder_mesh, merge_meshes


@dataclass(frozen=True)
class BodyBox:
    """One box of a vehicle body, in the vehicle frame [m]."""

    x_min_m: float
    x_max_m: float
    z_min_m: float
    z_max_m: float


@dataclass(frozen=True)
class VehicleShape:
    """A vehicle as body boxes plus a pair of wheels on each axle.

    Attributes:
        name: What it is (``'passenger_car'``).
        width_m: Body width; the wheels sit just inside it.
        bodies: Body boxes (x, z extents; full width).
        axle_x_m: Axle positions along vehicle x [m].
        wheel_radius_m: Wheel radius [m].
        wheel_width_m: Tyre width [m].

    """

    name: str
    width_m: float
    bodies: tuple[BodyBox, ...]
    axle_x_m: tuple[float, ...]
    wheel_radius_m: float
    wheel_width_m: float = 0.25

    def __post_init__(self) -> None:
        """Check the values once."""
        if not self.bodies or self.width_m <= 0 or self.wheel_radius_m <= 0:
            msg = (
                f'VehicleShape {self.name!r} needs bodies and positive width and wheel radius, '
                f'got {len(self.bodies)} bodies, width_m={self.width_m!r}, '
                f'wheel_radius_m={self.wheel_radius_m!r}'
            )
            raise SimConfigError(msg)

    @property
    def length_m(self) -> float:
        """Overall length [m]."""
        return max(b.x_max_m for b in self.bodies) - min(b.x_min_m for b in self.bodies)

    @property
    def height_m(self) -> float:
        """Overall height [m]."""
        return max(b.z_max_m for b in self.bodies)

    def body_mesh(self) -> Mesh:
        """The body boxes as one mesh, in the vehicle frame."""
        half = self.width_m / 2
        return merge_meshes([
            box_mesh((b.x_min_m, -half, b.z_min_m), (b.x_max_m, half, b.z_max_m))
            for b in self.bodies
        ])

    def wheel_mesh(self) -> Mesh:
        """The wheels as one mesh, in the vehicle frame (5 cm inside the body sides)."""
        y = self.width_m / 2 - 0.05 - self.wheel_width_m / 2
        return merge_meshes([
            cylinder_mesh((x, side * y, self.wheel_radius_m), self.wheel_radius_m,
                          self.wheel_width_m, axis=1)
            for x in self.axle_x_m for side in (-1.0, 1.0)
        ])


def passenger_car() -> VehicleShape:
    """A 4.5 m car: a lower body and a cabin, 2.7 m wheelbase."""
    return VehicleShape(
        name='passenger_car', width_m=1.8,
        bodies=(BodyBox(-2.25, 2.25, 0.2, 0.95), BodyBox(-1.4, 1.0, 0.95, 1.45)),
        axle_x_m=(1.35, -1.35), wheel_radius_m=0.32, wheel_width_m=0.22,
    )


def box_truck() -> VehicleShape:
    """An 8 m two-axle box truck: a 2 m cab and a 5.8 m cargo box, 4.8 m wheelbase."""
    return VehicleShape(
        name='box_truck', width_m=2.5,
        bodies=(BodyBox(2.0, 4.0, 0.45, 2.8), BodyBox(-4.0, 1.8, 0.7, 3.6)),
        axle_x_m=(3.0, -1.8), wheel_radius_m=0.5, wheel_width_m=0.3,
    )


@dataclass(frozen=True)
class Vehicle:
    """A vehicle driving along road x at constant speed.

    Attributes:
        vehicle_id: Ground-truth label of its points (>= 0).
        shape: Its shape.
        lane_y_m: Road y of its centre line [m].
        x0_m: Road x of its footprint centre at time 0 of the scene [m].
        speed_mps: Speed along road x [m/s]; negative drives towards -x.

    """

    vehicle_id: int
    shape: VehicleShape
    lane_y_m: float
    x0_m: float
    speed_mps: float

    def __post_init__(self) -> None:
        """Check the id once."""
        if self.vehicle_id < 0:
            msg = f'vehicle_id must be >= 0 (-1 labels the background), got {self.vehicle_id!r}'
            raise SimConfigError(msg)

    def position_at(self, time_s: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """(N, 3) road position of the footprint centre at scene times ``time_s`` (N,) [s]."""
        time_s = np.asarray(time_s, dtype=np.float64)
        position = np.zeros((*time_s.shape, 3))
        position[..., 0] = self.x0_m + self.speed_mps * time_s
        position[..., 1] = self.lane_y_m
        return position

    def parts(self) -> tuple[Mesh, Mesh]:
        """Body and wheel meshes, oriented in road axes, centred on the vehicle origin."""
        yaw = np.pi if self.speed_mps < 0 else 0.0
        c, s = np.cos(yaw), np.sin(yaw)
        rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        zero = (0.0, 0.0, 0.0)
        return (self.shape.body_mesh().transformed(rotation, zero),
                self.shape.wheel_mesh().transformed(rotation, zero))
