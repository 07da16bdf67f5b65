"""Trucks driven through the inspection station: each pass's points seen by both Livox HAPs.

A pass is one truck with a carriage (:class:`CarriageSpec`) at up to 20 km/h past the
station's two sensors (:func:`~lidar_fhwa.sim.backgrounds.station_sensor_poses`); each frame
holds the truck's own points from both sensors, merged in the station frame, as the
station's ingest would merge them, plus the dust echoes that fall near the truck (a
segmentation cannot tell those from the truck). As in :func:`~lidar_fhwa.sim.dataset.simulate_pass`
the graph is not run and the background is not cast: it hides nothing between the sensors
and the lane, and the truck's points come from the ground-truth labels.

The trucks are built here from the simulator's parts (``Part``, ``Axle``, box meshes), not
drawn from the library, so a test or benchmark can set the carriage's length, walls, tie
bars and cargo exactly. :data:`PAPER_VEHICLES` rebuilds the inspection paper's four trucks.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ..core.reconstruction import ReconstructionConfig, VehicleModel, VehiclePass, reconstruct
from ..core.registration import RegistrationConfig
from ..core.station_calibration import BoxTarget
from ..io.frame import Frame
from .backgrounds import SensorPose, StationLayout, station_background, station_sensor_poses
from .errors import SimConfigError, SimError
from .frames import NOISE_LABEL, simulate_frame
from .mesh import Mesh, box_mesh, merge_meshes, prism_mesh
from .scene import RoadScene, StaticObject
from .sensors import MountingPose, WeatherConfig, make_lidar
from .vehicles import (
    Axle,
    CarriageTruth,
    Part,
    Trajectory,
    Vehicle,
    VehicleShape,
    centred_on_footprint,
)

FloatArray = npt.NDArray[np.float64]
MAX_SPEED_MPS = 20 / 3.6
"""The station's speed limit: 20 km/h."""
SEMITRAILER_FROM_M = 9.0
"""Carriages at least this long ride on a semitrailer behind a tractor; shorter ones on a
straight truck."""
SENSORS = ('upper', 'lower')
FLOOR_M = 0.12
"""Thickness of an open carriage's floor [m]."""
DUST_MARGIN_M = 0.6
"""Dust echoes this close to the truck's box are kept with its points."""
STATION_RECONSTRUCTION = ReconstructionConfig(
    max_frames=15, voxel_m=0.02, max_source_points=3000, reverse_check_m=0.1,
    reskew_mps=0.05, centre_sigma_m=0.1, prior_accel_sigma_mps2=0.1,
    registration=RegistrationConfig(fine_voxel_m=0.04))
"""Reconstruction for the station's dense dual-HAP frames, as
``config/station_reconstruction.yaml`` sets it: 15 frames cover the carriage (a HAP frame
holds 10-40 thousand of a truck's points) and 2 cm voxels keep the edges the inspection
fits (with the defaults, 30 frames at 1 cm, a pass took 20 s instead of 6 s here).
Registered at 4 cm with 3000 source points, not 10 cm and 1000: a closed box's side wall
leaves only its ends and the wheels to fix the slide along it, and closed boxes came out
within 5 cm long in 7 of 8 passes, not 2. Each registration also runs the other way
(``reverse_check_m``): the eighth had one that settled 0.32 m off, and all 8 came out
within 5 cm. The tracker's box centres are smoothed (``centre_sigma_m``): a truck longer
than the view has its centre placed from whichever end shows, 0.2-0.6 m astray. A second
de-skewing pass runs from 0.05 m/s off (``reskew_mps``): a speed 3 % off cost 4.3 cm of
length without it. The velocity may change by 0.1 m/s^2, not 1
(``prior_accel_sigma_mps2``): a truck crawls through the station steadily, and a
registration across the sensors matched an open carriage's end wall's inner face, seen
before, to its outer face, seen after, 2.4-4.4 cm off the truth; held to its neighbours'
motion, that one edge no longer shortens the model."""


@dataclass(frozen=True)
class CarriageSpec:
    """A truck to inspect: its carriage, cab and load.

    Attributes:
        length_m: Outer length of the carriage [m].
        width_m: Outer width [m].
        wall_height_m: Walls (or box) from the floor's underside to their top [m].
        floor_height_m: Underside of the floor above the ground [m].
        open_top: Walls and tie bars (True) or a closed box (False).
        tie_bars_x_m: Each tie bar's centre from the rear edge [m] (open carriages only).
        cargo_fill: Height of a cargo heap inside an open carriage as a share of the walls'
            inner height (0: empty); over 1 it rises above the walls.
        cab_height_m: Roof of the cab [m].
        cab_gap_m: From the cab's back to the carriage's front [m].
        wall_m: Thickness of the walls [m].
        bar_m: Square section of a tie bar [m].

    """

    length_m: float
    width_m: float = 2.55
    wall_height_m: float = 1.5
    floor_height_m: float = 1.25
    open_top: bool = True
    tie_bars_x_m: tuple[float, ...] = ()
    cargo_fill: float = 0.0
    cab_height_m: float = 3.0
    cab_gap_m: float = 1.0
    wall_m: float = 0.05
    bar_m: float = 0.06

    def __post_init__(self) -> None:
        """Check the values once."""
        checks = {
            'length_m': 2.0 <= self.length_m <= 20.0,
            'width_m': 1.5 <= self.width_m <= 3.0,
            'wall_height_m': 0.3 <= self.wall_height_m <= 3.5,
            'floor_height_m': 0.6 <= self.floor_height_m <= 1.6,
            'tie_bars_x_m': all(self.wall_m < x < self.length_m - self.wall_m
                                for x in self.tie_bars_x_m)
            and (self.open_top or not self.tie_bars_x_m),
            'cargo_fill': 0.0 <= self.cargo_fill <= 2.0,
            'cab_height_m': 1.5 <= self.cab_height_m <= 4.5,
            'cab_gap_m': 0.05 <= self.cab_gap_m <= 3.0,
            'wall_m': 0.01 <= self.wall_m <= 0.2,
            'bar_m': 0.02 <= self.bar_m <= 0.2,
        }
        for name, ok in checks.items():
            if not ok:
                msg = f'CarriageSpec.{name} is out of range: {getattr(self, name)!r}'
                raise SimConfigError(msg)

    @property
    def top_m(self) -> float:
        """Top of the walls above the ground [m]."""
        return self.floor_height_m + self.wall_height_m

    @property
    def heap_outline_m(self) -> FloatArray:
        """(4, 2) the cargo heap's side outline, (x from the rear edge, height above the
        ground) [m]: flat on top over the middle half, sloping to the floor at the ends;
        empty without cargo."""
        if not self.open_top or self.cargo_fill <= 0:
            return np.zeros((0, 2))
        floor_top = self.floor_height_m + FLOOR_M
        x0, x1 = self.wall_m + 0.05, self.length_m - self.wall_m - 0.05
        peak = floor_top + self.cargo_fill * (self.top_m - floor_top)
        slope = 0.25 * (x1 - x0)
        return np.array([(x0, floor_top), (x0 + slope, peak), (x1 - slope, peak),
                         (x1, floor_top)])

    @property
    def visible_tie_bars_x_m(self) -> tuple[float, ...]:
        """The tie bars whose underside stands clear of the cargo heap: those a sensor can
        see, where the others lie buried in it."""
        outline = self.heap_outline_m
        if not len(outline):
            return self.tie_bars_x_m
        heap = np.interp(self.tie_bars_x_m, outline[:, 0], outline[:, 1], left=0.0, right=0.0)
        return tuple(x for x, h in zip(self.tie_bars_x_m, heap, strict=True)
                     if h < self.top_m - self.bar_m)


def evenly_spaced_bars(length_m: float, count: int) -> tuple[float, ...]:
    """``count`` tie bars spread evenly between the end walls, from the rear edge [m]."""
    pitch = length_m / (count + 1)
    return tuple(round(pitch * (i + 1), 3) for i in range(count))


# The inspection paper's Table 1 lists each carriage's length, width and height and its tie
# bar count; the bar positions are not given to us, so they are spread evenly. Its height
# (1.36-1.55 m) can only be the walls' depth (no truck is 1.55 m tall): the floors are put at
# a semitrailer's 1.25 m, and the 8 m carriage on a straight truck at 1.1 m.
PAPER_VEHICLES: dict[str, CarriageSpec] = {
    'paper_1': CarriageSpec(12.95, 2.58, 1.55, 1.25, tie_bars_x_m=evenly_spaced_bars(12.95, 3)),
    'paper_2': CarriageSpec(8.04, 2.55, 1.36, 1.1, tie_bars_x_m=evenly_spaced_bars(8.04, 2),
                            cab_gap_m=0.3),
    'paper_3': CarriageSpec(11.50, 2.55, 1.50, 1.25, tie_bars_x_m=evenly_spaced_bars(11.5, 4)),
    'paper_4': CarriageSpec(12.97, 2.55, 1.55, 1.25, tie_bars_x_m=evenly_spaced_bars(12.97, 6)),
}
"""The paper's four vehicles (its Table 1), by name."""


def _box(x_m: tuple[float, float], y_m: tuple[float, float], z_m: tuple[float, float]) -> Mesh:
    return box_mesh((min(x_m), y_m[0], z_m[0]), (max(x_m), y_m[1], z_m[1]))


def _carriage_parts(spec: CarriageSpec, front_x: float) -> list[Part]:
    """Floor, walls, tie bars and cargo of the carriage whose front is at ``front_x``."""
    rear, half, wall = front_x - spec.length_m, spec.width_m / 2, spec.wall_m
    floor, top = spec.floor_height_m, spec.top_m
    if not spec.open_top:
        return [Part('carriage_box', _box((rear, front_x), (-half, half), (floor, top)), 0.6)]
    floor_top = floor + FLOOR_M
    parts = [
        Part('carriage_floor', _box((rear, front_x), (-half, half), (floor, floor_top)), 0.5),
        Part('carriage_walls', merge_meshes([
            _box((rear, front_x), (-half, -half + wall), (floor_top, top)),
            _box((rear, front_x), (half - wall, half), (floor_top, top)),
            _box((front_x - wall, front_x), (-half, half), (floor_top, top)),
            _box((rear, rear + wall), (-half, half), (floor_top, top))]), 0.6)]
    if spec.tie_bars_x_m:
        b = spec.bar_m / 2
        parts.append(Part('carriage_tie_bars', merge_meshes(
            [_box((rear + x - b, rear + x + b), (-half, half), (top - spec.bar_m, top))
             for x in spec.tie_bars_x_m]), 0.55))
    if spec.cargo_fill > 0:
        outline = [(rear + x, z) for x, z in spec.heap_outline_m[::-1]]
        parts.append(Part('cargo', prism_mesh(outline, -half + wall + 0.03, half - wall - 0.03),
                          0.4))
    return parts


def carriage_truck(spec: CarriageSpec, name: str = 'inspection_truck') -> VehicleShape:
    """A truck carrying ``spec``'s carriage, with its ``CarriageTruth``.

    Carriages from :data:`SEMITRAILER_FROM_M` up ride on a semitrailer (tractor, fifth wheel,
    tandem at the rear); shorter ones on a straight truck whose frame runs under them.
    """
    semi = spec.length_m >= SEMITRAILER_FROM_M
    cab_len, cab_w = (3.0, 2.5) if semi else (2.2, 2.45)
    parts = [Part('bumper', _box((-0.3, 0.0), (-1.2, 1.2), (0.35, 0.7)), 0.85),
             Part('cab', _box((-cab_len, -0.1), (-cab_w / 2, cab_w / 2),
                              (1.0, spec.cab_height_m)), 0.6)]
    front = -cab_len - spec.cab_gap_m
    rear = front - spec.length_m
    parts += _carriage_parts(spec, front)
    radius = 0.52 if semi else 0.48
    axles = [Axle(-1.2, radius, 2.34)]
    if semi:
        fifth = front - 1.2
        drives = [fifth - 0.1 + 0.65, fifth - 0.1 - 0.65]
        axles += [Axle(x, radius, 2.48, dual=True) for x in drives]
        axles += [Axle(x, radius, 2.48, dual=True) for x in (rear + 2.2, rear + 0.9)]
        parts.append(Part('fifth_wheel', _box((fifth - 0.45, fifth + 0.45), (-0.47, 0.47),
                                              (spec.floor_height_m - 0.18,
                                               spec.floor_height_m)), 0.25))
        parts.append(Part('frame_rails', merge_meshes(
            [_box((-0.3, drives[-1] - 0.7), (s * 0.43 - 0.05, s * 0.43 + 0.05),
                  (spec.floor_height_m - 0.45, spec.floor_height_m - 0.18))
             for s in (1.0, -1.0)]), 0.25))
    else:
        axles.append(Axle(rear + 0.3 + 0.3 * spec.length_m, radius, 2.4, dual=True))
        parts.append(Part('frame_rails', merge_meshes(
            [_box((-0.3, rear + 0.2), (s * 0.43 - 0.05, s * 0.43 + 0.05),
                  (spec.floor_height_m - 0.25, spec.floor_height_m)) for s in (1.0, -1.0)]),
            0.25))
    moved_parts, moved_axles = centred_on_footprint(parts, axles)
    shift = moved_axles[0].x_m - axles[0].x_m
    truth = CarriageTruth(spec.length_m, spec.width_m, spec.top_m, spec.floor_height_m,
                          rear + shift, tuple(sorted(spec.tie_bars_x_m)))
    return VehicleShape(name, 9 if semi else 6, moved_parts, moved_axles, truth)


def random_carriage_spec(rng: np.random.Generator, *, length_m: tuple[float, float] = (4.5, 13.0),
                         ) -> CarriageSpec:
    """A carriage as the station sees them: 4.5-13 m, open (with 0-6 tie bars and often a
    load, sometimes heaped over the walls) or closed."""
    length = float(rng.uniform(*length_m))
    open_top = bool(rng.random() < 0.6)
    wall = float(rng.uniform(0.8, 1.8) if open_top else rng.uniform(1.8, 2.7))
    floor = float(rng.uniform(1.15, 1.3) if length >= SEMITRAILER_FROM_M
                  else rng.uniform(0.95, 1.2))
    bars: tuple[float, ...] = ()
    fill = 0.0
    if open_top:
        count = int(rng.integers(0, 7))
        pitch = length / (count + 1)
        bars = tuple(sorted(float(pitch * (i + 1 + rng.uniform(-0.2, 0.2)))
                            for i in range(count)))
        fill = float(rng.uniform(0.3, 1.3)) if rng.random() < 0.7 else 0.0
    return CarriageSpec(length, float(rng.uniform(2.4, 2.6)), wall, floor, open_top, bars, fill,
                        cab_height_m=float(rng.uniform(2.8, 3.4)),
                        cab_gap_m=float(rng.uniform(0.3, 1.3) if length >= SEMITRAILER_FROM_M
                                        else rng.uniform(0.15, 0.4)))


@dataclass(frozen=True)
class PassOptions:
    """How the truck drives through the station.

    Attributes:
        speed_mps: Constant speed [m/s], at most 20 km/h.
        direction: +1 along station x, -1 the other way (the truck turned round).
        lane_y_m: Station y of the truck's centre line [m].
        dust_rate: Dust echoes per ray (0.02: heavy dust), near the truck kept.
        sensors: Which of the station's sensors see the pass ('upper', 'lower').
        view_half_length_m: A frame is cast while the truck is this close to the sensors
            along x [m] (their 120 deg field of view reaches about 6 m along the lane's
            near side and 10 m at its top).

    """

    speed_mps: float = 3.0
    direction: int = 1
    lane_y_m: float = 0.0
    dust_rate: float = 0.0
    sensors: tuple[str, ...] = SENSORS
    view_half_length_m: float = 10.0

    def __post_init__(self) -> None:
        """Check the values once."""
        checks = {
            'speed_mps': 0.2 <= self.speed_mps <= MAX_SPEED_MPS + 1e-9,
            'direction': self.direction in (1, -1),
            'lane_y_m': abs(self.lane_y_m) <= 1.0,
            'dust_rate': 0.0 <= self.dust_rate <= 0.2,
            'sensors': bool(self.sensors) and set(self.sensors) <= set(SENSORS)
            and len(set(self.sensors)) == len(self.sensors),
            'view_half_length_m': self.view_half_length_m > 0,
        }
        for name, ok in checks.items():
            if not ok:
                msg = f'PassOptions.{name} is out of range: {getattr(self, name)!r}'
                raise SimConfigError(msg)


@dataclass(frozen=True)
class InspectionPass:
    """One truck's pass through the station.

    Attributes:
        frames: Per sweep, the truck's points (and dust near it) from every sensor merged in
            the station frame, oldest first; ``time`` is each point's offset from the stamp.
        shape: The truck; ``shape.carriage`` is the truth (vehicle frame: footprint centre).
        vehicle: How it drove (station frame).
        options: The pass's options.
        pass_time_ns: When the footprint centre crossed station x = 0 [ns].

    """

    frames: list[Frame] = field(repr=False)
    shape: VehicleShape
    vehicle: Vehicle
    options: PassOptions
    pass_time_ns: int

    @property
    def near(self) -> int:
        """The sign of vehicle-frame y on the side facing the sensors (they stand at -y)."""
        return -self.options.direction

    @property
    def carriage(self) -> CarriageTruth:
        """The true carriage."""
        if self.shape.carriage is None:
            msg = f'{self.shape.template_name!r} has no carriage'
            raise SimError(msg)
        return self.shape.carriage

    def true_rear_corner(self) -> FloatArray:
        """(3,) the right-rear top corner of the carriage in the station frame at the pass
        time [m]: (rear x, right side, wall top) of the truth, carried by the truck's pose."""
        c = self.carriage
        corner = np.array([c.rear_x_m, -c.width_m / 2, c.height_m])
        position = self.vehicle.position_at(self.pass_time_ns * 1e-9)
        return position + self.vehicle.rotation() @ corner


def station_mount(pose: SensorPose) -> MountingPose:
    """A station sensor's pose as the simulator mounts it."""
    return MountingPose(height_m=pose.z_m, roll_deg=pose.roll_deg, pitch_deg=pose.pitch_deg,
                        yaw_deg=pose.yaw_deg, x_m=pose.x_m, y_m=pose.y_m)


def calibration_sweeps(target: BoxTarget, *, sweeps: int = 10, seed: int = 0,
                       layout: StationLayout | None = None) -> dict[str, list[Frame]]:
    """Each station sensor's sweeps of a still calibration box on the lane, in the sensor's
    own frame (``livox_upper``, ``livox_lower``), the station's background around it."""
    box = box_mesh((-target.length_m / 2, -target.width_m / 2, 0.0),
                   (target.length_m / 2, target.width_m / 2, target.height_m))
    c, s = np.cos(np.radians(target.yaw_deg)), np.sin(np.radians(target.yaw_deg))
    box = box.transformed(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]),
                          (target.center_x_m, target.center_y_m, 0.0))
    scene = RoadScene([*station_background(layout), StaticObject('box', box, 0.6)], [])
    lidar, rng = make_lidar('HAP'), np.random.default_rng(seed)
    return {name: [simulate_frame(lidar, station_mount(pose), scene, sweep_index=k,
                                  sweep_start_s=0.1 * k,
                                  stamp_ns=1_780_000_000_000_000_000 + k * 100_000_000,
                                  rng=rng, frame_id=f'livox_{name}').frame
                   for k in range(sweeps)]
            for name, pose in station_sensor_poses(layout)._asdict().items()}


def simulate_inspection_pass(shape: VehicleShape, options: PassOptions | None = None, *,
                             seed: int = 0, layout: StationLayout | None = None,
                             min_points: int = 50) -> InspectionPass:
    """Drive ``shape`` through the station and keep what the sensors saw of it.

    Scene time 0 and stamp 0 are the same instant; the truck's footprint centre crosses
    station x = 0 at scene time ``(view_half_length_m + length / 2) / speed``.

    Raises:
        SimConfigError: If the shape has no carriage.
        SimError: If no frame showed ``min_points`` of the truck's points.

    """
    opts = options or PassOptions()
    if shape.carriage is None:
        msg = f'Shape {shape.template_name!r} has no carriage to inspect'
        raise SimConfigError(msg)
    poses = station_sensor_poses(layout)
    weather = WeatherConfig(spurious_return_rate=opts.dust_rate, mean_range_m=3.0,
                            max_range_m=8.0)
    sensors = []
    for name in opts.sensors:
        sensors.append((make_lidar('HAP', weather=weather), station_mount(getattr(poses, name))))
    reach = opts.view_half_length_m + shape.length_m / 2
    x0 = -opts.direction * reach
    vehicle = Vehicle(0, shape, opts.lane_y_m,
                      Trajectory.constant_speed(x0, opts.direction * opts.speed_mps),
                      direction=opts.direction)
    scene = RoadScene([], [vehicle])
    period = sensors[0][0].frame_period_s
    rng = np.random.default_rng([seed, 11])
    half = np.array([shape.length_m / 2, shape.width_m / 2]) + DUST_MARGIN_M
    frames: list[Frame] = []
    for sweep in range(int(np.ceil(2 * reach / (opts.speed_mps * period))) + 1):
        start_s = sweep * period
        centre = vehicle.position_at(start_s + period / 2)
        kept = []
        for lidar, mount in sensors:
            sim = simulate_frame(lidar, mount, scene, sweep_index=sweep, sweep_start_s=start_s,
                                 stamp_ns=round(start_s * 1e9), rng=rng, frame_id='station')
            T = mount.T_road_sensor()
            xyz = sim.frame.xyz() @ T[:3, :3].T + T[:3, 3]
            near = ((np.abs(xyz[:, :2] - centre[:2]) <= half).all(axis=1)
                    & (xyz[:, 2] <= shape.height_m + DUST_MARGIN_M))
            mine = (sim.label == 0) | ((sim.label == NOISE_LABEL) & near)
            points = sim.frame.points[mine].copy()
            points['x'], points['y'], points['z'] = xyz[mine, 0], xyz[mine, 1], xyz[mine, 2]
            kept.append(points)
        points = np.concatenate(kept)
        if len(points) >= min_points:
            frames.append(Frame(round(start_s * 1e9), points, 'station'))
    if not frames:
        msg = f'{shape.template_name!r} never showed {min_points} points'
        raise SimError(msg)
    return InspectionPass(frames, shape, vehicle, opts, round(reach / opts.speed_mps * 1e9))


def vehicle_pass(inspection: InspectionPass, *, speed_error: float = 0.01,
                 track_id: int = 0) -> VehiclePass:
    """The pass as the station's tracker would hand it to reconstruction: the truck's frames
    and its velocity, ``speed_error`` off as a tracker's is (issue 4 measured 1 %)."""
    opts = inspection.options
    velocity = opts.direction * opts.speed_mps * (1 + speed_error)
    return VehiclePass(track_id, tuple(inspection.frames), (velocity, 0.0),
                       inspection.pass_time_ns, opts.direction, opts.lane_y_m)


def reconstruct_inspection_pass(inspection: InspectionPass, *, speed_error: float = 0.01,
                                config: ReconstructionConfig | None = None) -> VehicleModel:
    """The truck's model (vehicle frame) built by the reconstruction core from the pass
    (``config``: :data:`STATION_RECONSTRUCTION` by default).

    Raises:
        ReconstructionError: If the pass holds too little for a model.

    """
    return reconstruct(vehicle_pass(inspection, speed_error=speed_error),
                       config or STATION_RECONSTRUCTION)
