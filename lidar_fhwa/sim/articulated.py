"""A tractor and semitrailer driving a curve past the roadside sensor, the trailer turning
about its kingpin behind the tractor: the reconstruction issue's articulation case.

The lane bends on a circle of radius ``radius_m`` whose apex lies abreast of the sensor
(``y = lateral + x^2 / 2R`` near it). The tractor heads along the lane at its kingpin; the
trailer, whose axles track inside, heads along the lane where they are, one kingpin-to-axle
length further back: an articulation of about that length over R (2 degrees for a 53 ft
van at R = 300 m). Each sweep is cast with both units posed at its middle, moving straight
along x within it: the few milliseconds in which the sensor's beam crosses the vehicle
drift sideways by under 2 cm at the view's edges.

Along with the pass comes the kingpin's road x-y at each frame, where a tracker following
the vehicle's box would hand over its centre (`VehiclePass.centres_m`): a reconstruction
given only a mean velocity takes the pass for a straight one, and its motion priors hold
the frames to that line (0.3 m wide on a 300 m curve).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..io.frame import Frame
from .dataset import DatasetConfig, PassTruth, SimulatedPass
from .errors import SimError
from .frames import simulate_frame
from .library import draw_tractor_semitrailer
from .mesh import merge_meshes
from .scene import RoadScene
from .sensors import MountingPose, make_lidar
from .vehicles import WHEEL_REFLECTIVITY, Axle, Part, Trajectory, Vehicle, VehicleShape


@dataclass(frozen=True)
class _PosedVehicle(Vehicle):
    """A vehicle whose parts are given already posed (its units turned apart)."""

    posed: tuple[Part, ...] = ()

    def parts(self) -> list[Part]:
        return list(self.posed)


def articulated_pass(seed: int, index: int, *, radius_m: float, speed_mps: float = 10.0,
                     lateral_m: float = 6.0, sensor_height_m: float = 2.2,
                     template_name: str = 'tractor_53ft_van',
                     config: DatasetConfig = DatasetConfig(),  # noqa: B008
                     ) -> tuple[SimulatedPass, np.ndarray]:
    """Simulate one tractor and semitrailer on a curve, driving along +x.

    Returns:
        The pass, its truth that of the vehicle standing straight; and (F, 2) road x-y of
        the kingpin at each frame's stamp [m].

    Raises:
        SimError: If the vehicle never showed ``config.min_points`` points in a frame.

    """
    rng = np.random.default_rng([seed, index])
    rig = _Rig.draw(template_name, rng)
    shape = rig.shape
    lidar = make_lidar(config.model)
    mount = MountingPose(height_m=sensor_height_m)
    T = mount.T_road_sensor()
    reach = config.view_half_length_m + shape.length_m / 2
    period = lidar.frame_period_s
    frames: list[Frame] = []
    kingpins: list[tuple[float, float]] = []
    for sweep in range(int(np.ceil(2 * reach / (speed_mps * period))) + 1):
        start_s = sweep * period
        middle_s = start_s + period / 2
        x = rig.kingpin_road_x(middle_s, speed_mps, config)
        posed = rig.posed(x, radius_m)
        vehicle = _PosedVehicle(
            0, shape, lateral_m + x * x / (2 * radius_m),
            Trajectory.constant_speed(x - speed_mps * middle_s, speed_mps), posed=posed)
        sim = simulate_frame(lidar, mount, RoadScene([], [vehicle]), sweep_index=sweep,
                             sweep_start_s=start_s, stamp_ns=round(start_s * 1e9), rng=rng,
                             frame_id='road')
        points = sim.frame.points[sim.label == 0].copy()
        if points.size < config.min_points:
            continue
        xyz = np.stack([points['x'], points['y'], points['z']], axis=1).astype(np.float64)
        road = xyz @ T[:3, :3].T + T[:3, 3]
        points['x'], points['y'], points['z'] = road[:, 0], road[:, 1], road[:, 2]
        frames.append(Frame(sim.frame.stamp_ns, points, 'road'))
        at_stamp = rig.kingpin_road_x(start_s, speed_mps, config)
        kingpins.append((at_stamp, lateral_m + at_stamp * at_stamp / (2 * radius_m)))
    if not frames:
        msg = f'Articulated pass {index} ({template_name}) never showed {config.min_points} points'
        raise SimError(msg)
    truth = PassTruth(
        index=index, fhwa_class=9, template_name=template_name, length_m=shape.length_m,
        width_m=shape.width_m, height_m=shape.height_m,
        axle_positions_m=shape.axle_positions_m, axle_spacings_m=shape.axle_spacings_m,
        dual_tires=tuple(a.dual for a in shape.axles), speed_mps=speed_mps, direction=1,
        lateral_m=lateral_m, sensor_height_m=sensor_height_m,
        x_at_first_frame_m=-reach + speed_mps * frames[0].stamp_ns * 1e-9)
    return SimulatedPass(frames, truth), np.array(kingpins)


@dataclass(frozen=True)
class _Rig:
    """A tractor and semitrailer as two units about the kingpin (the kingpin at the origin)."""

    shape: VehicleShape
    units: tuple[list[Part], list[Part]]
    kingpin_x: float
    trailer_arm_m: float
    """From the kingpin back to the middle of the trailer's axle group [m]."""

    @classmethod
    def draw(cls, template_name: str, rng: np.random.Generator) -> _Rig:
        shape, tractor_parts, tractor_axles = draw_tractor_semitrailer(template_name, rng)
        fifth_wheel = next(p for p in shape.parts if p.name == 'fifth_wheel')
        kingpin_x = float(fifth_wheel.mesh.vertices[:, 0].mean())
        trailer_axles = shape.axles[tractor_axles:]
        units = (_unit(shape, shape.parts[:tractor_parts], shape.axles[:tractor_axles],
                       kingpin_x),
                 _unit(shape, shape.parts[tractor_parts:], trailer_axles, kingpin_x))
        arm = kingpin_x - float(np.mean([a.x_m for a in trailer_axles]))
        return cls(shape, units, kingpin_x, arm)

    def kingpin_road_x(self, time_s: float, speed_mps: float, config: DatasetConfig) -> float:
        """The kingpin's road x at ``time_s`` after the first sweep's start: the rig starts
        just out of view."""
        reach = config.view_half_length_m + self.shape.length_m / 2
        return -reach + self.kingpin_x + speed_mps * time_s

    def posed(self, x: float, radius_m: float) -> tuple[Part, ...]:
        """Both units turned about the kingpin at road x ``x``: the tractor along the lane
        there, the trailer along it where its axles are."""
        headings = (math.atan(x / radius_m), math.atan((x - self.trailer_arm_m) / radius_m))
        return tuple(Part(part.name, part.mesh.transformed(_yaw(heading), (0.0, 0.0, 0.0)),
                          part.reflectivity)
                     for unit, heading in zip(self.units, headings, strict=True)
                     for part in unit)


def articulated_outline(seed: int, index: int, *, radius_m: float, stamp_s: float,
                        speed_mps: float = 10.0, lateral_m: float = 6.0,
                        template_name: str = 'tractor_53ft_van',
                        config: DatasetConfig = DatasetConfig(),  # noqa: B008
                        ) -> np.ndarray:
    """(N, 3) road x-y-z of the vertices of `articulated_pass`'s vehicle as it stands at
    ``stamp_s`` after the first sweep's start: the truth of a curve's model, whose units
    stand apart by the articulation, as a straight truth's outline does not."""
    rig = _Rig.draw(template_name, np.random.default_rng([seed, index]))
    x = rig.kingpin_road_x(stamp_s, speed_mps, config)
    return np.concatenate([part.mesh.vertices for part in rig.posed(x, radius_m)]) + [
        x, lateral_m + x * x / (2 * radius_m), 0.0]


def _unit(shape: VehicleShape, parts: tuple[Part, ...], axles: tuple[Axle, ...], kingpin_x: float,
          ) -> list[Part]:
    """One unit's parts and tyres, moved so that the kingpin is the origin."""
    to_kingpin = (-kingpin_x, 0.0, 0.0)
    unit = [Part(p.name, p.mesh.transformed(np.eye(3), to_kingpin), p.reflectivity)
            for p in parts]
    tyres = merge_meshes([a.mesh() for a in axles]).transformed(np.eye(3), to_kingpin)
    return [*unit, Part(f'{shape.template_name}_tyres', tyres, WHEEL_REFLECTIVITY)]


def _yaw(heading_rad: float) -> np.ndarray:
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
