"""Training data for the object-type network: one-frame views of vehicles and of what is not.

A roadside sensor's clusters are not all vehicles: cyclists and scooter riders on the
shoulder, pedestrians (alone, in pairs, pushing a cart), deer, blown vegetation, work-zone
drums and barricades. Those that pass the obstacle filter's size bounds would enter the
vehicle stream, so the object-type network learns them from these samples. A sample is the
points of one object in one VLP-32C frame, in the road frame, as segmentation would cut
them: the lowest 0.1 m gone with the ground, and sometimes only part of the object (another
vehicle in front of it, or the edge of range).

The meshes are drawn per sample from ranges of real body sizes (standing height 1.5-1.95 m,
wheel radius 0.30-0.36 m, wheelbase 1.0-1.15 m; a white-tailed deer's body 1.2-1.6 m long).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from lidar_fhwa.core.object_type import OBJECT_TYPES

from .errors import SimConfigError
from .library import draw_class
from .mesh import Mesh, box_mesh, cylinder_mesh, icosahedron_mesh, merge_meshes
from .frames import NOISE_LABEL, simulate_frame
from .scene import RoadScene, StaticObject
from .sensors import MountingPose, make_lidar
from .vehicles import Trajectory, Vehicle

GROUND_CUT_M = 0.1
"""Segmentation's background model takes the points this close to the ground with it."""


def _rotation_to(direction: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """A rotation taking +z to the unit vector ``direction`` (Rodrigues)."""
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, direction)
    s, c = np.linalg.norm(axis), float(z @ direction)
    if s < 1e-9:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = axis / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * K + (1 - c) * K @ K


def rod(start: npt.ArrayLike, end: npt.ArrayLike, thickness_m: float) -> Mesh:
    """A square-section bar from ``start`` to ``end``: limbs, frame tubes, legs."""
    p0, p1 = np.asarray(start, np.float64), np.asarray(end, np.float64)
    length = float(np.linalg.norm(p1 - p0))
    h = thickness_m / 2
    bar = box_mesh((-h, -h, 0.0), (h, h, max(length, 1e-3)))
    return bar.transformed(_rotation_to((p1 - p0) / max(length, 1e-9)), p0)


def _person(rng: np.random.Generator, *, x_m: float = 0.0, y_m: float = 0.0,
            riding: bool = False) -> list[Mesh]:
    """A walking (or, with ``riding``, seated-less standing) person facing +x."""
    height = rng.uniform(1.5, 1.95)
    hip, shoulder = 0.52 * height, 0.82 * height
    half_width = rng.uniform(0.17, 0.24)
    depth = rng.uniform(0.2, 0.3)
    stride = 0.0 if riding else rng.uniform(0.0, 0.45) * height * 0.4
    parts = [
        box_mesh((x_m - depth / 2, y_m - half_width, hip), (x_m + depth / 2, y_m + half_width,
                                                            shoulder)),
        icosahedron_mesh((x_m + 0.02, y_m, shoulder + 0.1 * height), 0.065 * height),
    ]
    for side, swing in ((-1, 1), (1, -1)):
        leg_y = y_m + side * 0.45 * half_width
        parts.append(rod((x_m, leg_y, hip), (x_m + swing * stride / 2, leg_y, 0.0), 0.13))
        arm_y = y_m + side * (half_width + 0.04)
        parts.append(rod((x_m, arm_y, shoulder), (x_m - swing * stride / 3, arm_y, hip), 0.085))
    if rng.random() < 0.3:  # a backpack
        parts.append(box_mesh((x_m - depth / 2 - 0.18, y_m - 0.16, hip + 0.1),
                              (x_m - depth / 2, y_m + 0.16, shoulder - 0.05)))
    return parts


def pedestrian_mesh(rng: np.random.Generator) -> Mesh:
    """One person, two walking side by side or one behind the other, or one pushing a cart
    or a stroller (the last three are long enough to pass the obstacle filter)."""
    kind = rng.choice(['alone', 'pair', 'file', 'cart'], p=[0.35, 0.25, 0.15, 0.25])
    parts = _person(rng)
    if kind == 'pair':
        parts += _person(rng, y_m=rng.uniform(0.55, 0.9))
    elif kind == 'file':
        parts += _person(rng, x_m=-rng.uniform(0.8, 1.6), y_m=rng.uniform(-0.2, 0.2))
    elif kind == 'cart':
        front = rng.uniform(0.35, 0.5)
        length, half = rng.uniform(0.6, 0.95), rng.uniform(0.25, 0.32)
        top = rng.uniform(0.75, 1.05)
        parts += [box_mesh((front, -half, 0.35), (front + length, half, top)),
                  rod((0.15, -half, top + 0.05), (front, -half, top), 0.03),
                  rod((0.15, half, top + 0.05), (front, half, top), 0.03)]
        for wx in (front + 0.05, front + length - 0.05):
            for wy in (-half, half):
                parts.append(cylinder_mesh((wx, wy, 0.1), 0.1, 0.04, axis=1, segments=10))
    return merge_meshes(parts)


def cyclist_mesh(rng: np.random.Generator) -> Mesh:
    """A bicycle and its rider facing +x, or a stand-up scooter and its rider."""
    if rng.random() < 0.2:
        deck = rng.uniform(0.9, 1.15)
        parts = [box_mesh((-deck / 2, -0.08, 0.08), (deck / 2, 0.08, 0.16)),
                 rod((deck / 2 - 0.05, 0.0, 0.1), (deck / 2 + 0.05, 0.0, 1.05), 0.04),
                 rod((deck / 2 + 0.05, -0.25, 1.05), (deck / 2 + 0.05, 0.25, 1.05), 0.03)]
        for x in (-deck / 2, deck / 2):
            parts.append(cylinder_mesh((x, 0.0, 0.1), 0.1, 0.05, axis=1, segments=10))
        return merge_meshes(parts + _person(rng, riding=True))
    radius = rng.uniform(0.3, 0.36)
    wheelbase = rng.uniform(1.0, 1.15)
    tyre = rng.uniform(0.03, 0.06)
    rear, front = -wheelbase / 2, wheelbase / 2
    saddle = np.array([rear + 0.3, 0.0, radius + rng.uniform(0.55, 0.7)])
    bars = np.array([front - 0.08, 0.0, saddle[2] + rng.uniform(-0.05, 0.1)])
    crank = np.array([rear + 0.42, 0.0, 0.3])
    parts = [cylinder_mesh((x, 0.0, radius), radius, tyre, axis=1, segments=20)
             for x in (rear, front)]
    parts += [rod((rear, 0, radius), crank, 0.035), rod(crank, saddle, 0.035),
              rod(crank, bars - (0, 0, 0.1), 0.04), rod(saddle, bars - (0, 0, 0.08), 0.035),
              rod((front, 0, radius), bars, 0.03),
              rod(bars + (0, -0.28, 0), bars + (0, 0.28, 0), 0.03)]
    height = rng.uniform(1.5, 1.95)
    lean = rng.uniform(0.2, 0.45)  # upright city bike to a racing crouch
    shoulder = saddle + np.array([lean * 0.6, 0.0, 0.32 * height * (1.2 - lean)])
    head = shoulder + np.array([0.1, 0.0, 0.12 * height])
    torso = rod(saddle + (0, 0, 0.05), shoulder, 0.3)
    parts += [torso, icosahedron_mesh(head, 0.065 * height)]
    phase = rng.uniform(0, 2 * np.pi)
    for side, offset in ((-1, 0.0), (1, np.pi)):
        pedal = crank + np.array([0.17 * np.cos(phase + offset), side * 0.12,
                                  0.17 * np.sin(phase + offset)])
        knee = (saddle + pedal) / 2 + np.array([0.2, 0.0, 0.1])
        hip = saddle + np.array([0.0, side * 0.1, 0.05])
        parts += [rod(hip, knee, 0.12), rod(knee, pedal, 0.1),
                  rod(shoulder + (0, side * 0.18, 0), bars + (0, side * 0.25, 0), 0.08)]
    if rng.random() < 0.15:  # a child or cargo trailer behind
        parts += [box_mesh((rear - 1.2, -0.38, 0.2), (rear - 0.35, 0.38, 0.85)),
                  rod((rear - 0.35, 0.0, 0.3), (rear, 0.0, radius), 0.03)]
    return merge_meshes(parts)


def other_mesh(rng: np.random.Generator) -> Mesh:
    """Something that is neither a road user nor a vehicle: a deer, a blown bush, work-zone
    drums in a row, an A-frame barricade. (No flat panel: a vehicle's side seen alone is one,
    and a vehicle must not be taken for clutter.)"""
    kind = rng.choice(['deer', 'vegetation', 'drums', 'barricade'])
    if kind == 'deer':
        length = rng.uniform(1.2, 1.6)
        belly = rng.uniform(0.55, 0.8)
        body_top = belly + rng.uniform(0.35, 0.45)
        parts = [box_mesh((-length / 2, -0.2, belly), (length / 2, 0.2, body_top))]
        for x in (-length / 2 + 0.1, length / 2 - 0.1):
            for y in (-0.12, 0.12):
                parts.append(rod((x, y, belly + 0.05), (x + rng.uniform(-0.1, 0.1), y, 0.0),
                                 0.07))
        neck = np.array([length / 2, 0.0, body_top - 0.1])
        head = neck + np.array([0.2, 0.0, rng.uniform(0.4, 0.55)])
        parts += [rod(neck, head, 0.16), box_mesh(head + (0, -0.08, -0.08),
                                                  head + (0.3, 0.08, 0.08))]
        return merge_meshes(parts)
    if kind == 'vegetation':
        n = int(rng.integers(6, 18))
        centres = np.column_stack([rng.uniform(-1.0, 1.0, n) * rng.uniform(0.6, 1.4),
                                   rng.uniform(-0.5, 0.5, n), rng.uniform(0.2, 1.5, n)])
        return merge_meshes([icosahedron_mesh(c, r)
                             for c, r in zip(centres, rng.uniform(0.12, 0.45, n), strict=True)])
    if kind == 'drums':
        n = int(rng.integers(2, 5))
        gap = rng.uniform(0.8, 2.5)
        return merge_meshes([cylinder_mesh((k * gap, rng.uniform(-0.2, 0.2), 0.5),
                                           0.29, 1.0, segments=14) for k in range(n)])
    width = rng.uniform(1.2, 2.5)  # an A-frame barricade
    height = rng.uniform(1.0, 1.5)
    parts = [box_mesh((-width / 2, -0.03, height - 0.25 * (k + 1) - 0.05),
                      (width / 2, 0.03, height - 0.25 * (k + 1) + 0.15)) for k in range(3)]
    for x in (-width / 2 + 0.1, width / 2 - 0.1):
        parts += [rod((x, -0.4, 0.0), (x, 0.0, height), 0.05),
                  rod((x, 0.4, 0.0), (x, 0.0, height), 0.05)]
    return merge_meshes(parts)


MESHES: dict[str, Callable[[np.random.Generator], Mesh]] = {
    'cyclist': cyclist_mesh, 'pedestrian': pedestrian_mesh, 'other': other_mesh}


@dataclass(frozen=True)
class ObjectSampleConfig:
    """Where the objects stand and how the sensor sees them.

    Attributes:
        lateral_m: Range of the object's distance across the road from the sensor [m].
        along_m: Range of its road x [m].
        sensor_height_m: Range of the sensor height [m].
        heading_jitter_deg: Road users and vehicles move along the road, within this
            much; pedestrians and "other" face any way.
        partial_fraction: Share of samples cut to a part of the object along its length.
        min_points: Fewer points than this is not a sample (the obstacle filter's bound).
        model: Sensor model.

    """

    lateral_m: tuple[float, float] = (3.0, 30.0)
    along_m: tuple[float, float] = (-25.0, 25.0)
    sensor_height_m: tuple[float, float] = (1.8, 2.6)
    heading_jitter_deg: float = 15.0
    partial_fraction: float = 0.25
    min_points: int = 20
    model: str = 'VLP-32C'

    def __post_init__(self) -> None:
        """Check the values once."""
        ok = (0 < self.lateral_m[0] <= self.lateral_m[1]
              and self.along_m[0] <= self.along_m[1]
              and 0 < self.sensor_height_m[0] <= self.sensor_height_m[1]
              and 0 <= self.partial_fraction <= 1 and self.min_points >= 1)
        if not ok:
            msg = f'ObjectSampleConfig is out of range: {self!r}'
            raise SimConfigError(msg)


def _heading(rng: np.random.Generator, kind: str, jitter_deg: float) -> float:
    if kind in ('pedestrian', 'other'):
        return float(rng.uniform(-np.pi, np.pi))
    return float(rng.choice([0.0, np.pi]) + np.radians(rng.uniform(-jitter_deg, jitter_deg)))


def _yaw(angle: float) -> npt.NDArray[np.float64]:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def object_sample(kind: str, rng: np.random.Generator,
                  config: ObjectSampleConfig = ObjectSampleConfig()) -> npt.NDArray[np.float64]:  # noqa: B008
    """The (N, 3) road-frame points of one ``kind`` object in one frame; N may be below
    ``min_points`` (too far or too hidden: the caller draws again).

    Raises:
        SimConfigError: If ``kind`` is not one of :data:`OBJECT_TYPES`.

    """
    if kind not in OBJECT_TYPES:
        msg = f'object kind must be one of {OBJECT_TYPES}, got {kind!r}'
        raise SimConfigError(msg)
    lidar = make_lidar(config.model)
    mount = MountingPose(height_m=float(rng.uniform(*config.sensor_height_m)))
    side = 1.0 if rng.random() < 0.5 else -1.0
    position = (float(rng.uniform(*config.along_m)),
                side * float(rng.uniform(*config.lateral_m)), 0.0)
    heading = _heading(rng, kind, config.heading_jitter_deg)
    if kind == 'car':
        shape = draw_class(int(rng.integers(1, 15)), rng)
        # Vehicles keep to the lane: their heading is +x or -x, the jitter is for the rest.
        vehicle = Vehicle(0, shape, position[1], Trajectory.constant_speed(position[0], 0.0),
                          direction=1 if abs(heading) < np.pi / 2 else -1)
        scene = RoadScene([], [vehicle])
    else:
        mesh = MESHES[kind](rng).transformed(_yaw(heading), position)
        scene = RoadScene([StaticObject(kind, mesh, float(rng.uniform(0.1, 0.8)))], [])
    sim = simulate_frame(lidar, mount, scene, sweep_index=0, sweep_start_s=0.0, stamp_ns=0,
                         rng=rng, frame_id='road')
    points = sim.frame.points[sim.label != NOISE_LABEL]
    xyz = np.stack([points['x'], points['y'], points['z']], axis=1).astype(np.float64)
    T = mount.T_road_sensor()
    road = xyz @ T[:3, :3].T + T[:3, 3]
    road = road[road[:, 2] > GROUND_CUT_M]
    if road.shape[0] and rng.random() < config.partial_fraction:
        along = road @ _yaw(heading)[:, 0]
        lo, hi = along.min(), along.max()
        keep = rng.uniform(0.4, 0.9) * (hi - lo)
        start = lo + rng.uniform(0, hi - lo - keep)
        road = road[(along >= start) & (along <= start + keep)]
    return road


def object_samples(per_type: int, seed: int,
                   config: ObjectSampleConfig = ObjectSampleConfig()  # noqa: B008
                   ) -> Iterator[tuple[str, npt.NDArray[np.float64]]]:
    """``per_type`` samples of every object type in turn, each with at least ``min_points``
    points; the same seed gives the same samples."""
    for index in range(per_type):
        for t, kind in enumerate(OBJECT_TYPES):
            rng = np.random.default_rng([seed, index, t])
            while True:
                points = object_sample(kind, rng, config)
                if points.shape[0] >= config.min_points:
                    break
            yield kind, points
