"""Extrinsics of an inspection station's sensors from a recorded calibration box.

A box of known size stands on the lane at a known place (station frame). Each sensor's
accumulated sweeps of it are fitted, all six degrees of freedom at once, so that its points
lie on the box's surface or on the ground (z = 0) around it: the ground fixes roll, pitch
and height, the box's faces the yaw and the place along and across the lane. The fit starts
from the configured extrinsics and is a robust least squares (scipy's, soft-L1 loss) over
point-to-surface distances, with the correspondences chosen again as it converges; what is
left over (the RMS distance of the points used) is reported as the residual. The box must be
tall enough (about 2.5 m) for the upper sensor, tilted 45 degrees down with a 25 degree
field, to see its near face; the low sensor sees the ground only far down the lane, and that
far ground is what fixes its height. Our own: the
libraries register point clouds to point clouds, not to an analytic box on a plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares

from lidar_fhwa.core.checks import check_ranges, is_whole
from lidar_fhwa.core.errors import CalibrationError
from lidar_fhwa.core.road_frame import Extrinsics

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class BoxTarget:
    """The calibration box on the ground, station frame.

    Attributes:
        length_m, width_m, height_m: Its size along its own x, y, z [m].
        center_x_m, center_y_m: Where its footprint's centre stands [m].
        yaw_deg: Its x axis from station x, counter-clockwise [deg].

    """

    length_m: float
    width_m: float
    height_m: float
    center_x_m: float = 0.0
    center_y_m: float = 0.0
    yaw_deg: float = 0.0

    def __post_init__(self) -> None:
        """Check the values once."""
        check_ranges(self, {'length_m': self.length_m > 0, 'width_m': self.width_m > 0,
                            'height_m': self.height_m > 0})

    def to_box(self, xyz: FloatArray) -> FloatArray:
        """Station points in the box's frame: origin at its centre, axes along its sides."""
        c, s = math.cos(math.radians(self.yaw_deg)), math.sin(math.radians(self.yaw_deg))
        shifted = xyz - (self.center_x_m, self.center_y_m, self.height_m / 2)
        return np.column_stack([c * shifted[:, 0] + s * shifted[:, 1],
                                -s * shifted[:, 0] + c * shifted[:, 1], shifted[:, 2]])

    def surface_distance(self, xyz: FloatArray) -> FloatArray:
        """(N,) signed distance of station points from the box's surface (negative inside)."""
        q = np.abs(self.to_box(xyz)) - (self.length_m / 2, self.width_m / 2, self.height_m / 2)
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        return outside + np.minimum(q.max(axis=1), 0.0)


@dataclass(frozen=True)
class CalibrationConfig:
    """How the fit chooses its points.

    Attributes:
        start_distance_m: Points this close to the box or the ground, by the configured
            extrinsics, take part in the first round [m]; it must cover their error.
        end_distance_m: The band shrinks to this over the rounds [m].
        rounds: Rounds of choosing points and fitting.
        ground_half_width_m: Ground points this close to the box's centre across the lane
            take part [m]: the lane, not its kerbs (their faces would pass for ground).
        ground_half_length_m: ... and this close along the lane [m]: the low sensor, tilted
            up, sees the ground only beyond 10 m.
        min_box_points: Fewer box points than this: the sensor did not see the box.
        max_points: Box and ground points each thinned to this many (seeded) per round: a
            sweep's hundred thousand ground points add time, not accuracy.

    """

    start_distance_m: float = 0.3
    end_distance_m: float = 0.05
    rounds: int = 4
    ground_half_width_m: float = 1.8
    ground_half_length_m: float = 20.0
    min_box_points: int = 200
    max_points: int = 5000

    def __post_init__(self) -> None:
        """Check the values once."""
        check_ranges(self, {
            'start_distance_m': self.start_distance_m > 0,
            'end_distance_m': 0 < self.end_distance_m <= self.start_distance_m,
            'rounds': is_whole(self.rounds) and self.rounds >= 1,
            'ground_half_width_m': self.ground_half_width_m > 0,
            'ground_half_length_m': self.ground_half_length_m > 0,
            'min_box_points': is_whole(self.min_box_points) and self.min_box_points >= 1,
            'max_points': is_whole(self.max_points) and self.max_points >= 1})


@dataclass(frozen=True)
class SensorCalibration:
    """One sensor's fitted pose.

    Attributes:
        extrinsics: T_station_sensor as position and roll, pitch, yaw.
        box_rms_m: RMS distance of the box points from the box's surface [m].
        ground_rms_m: RMS height of the ground points above z = 0 [m].
        box_points, ground_points: Points the last round used.

    """

    extrinsics: Extrinsics
    box_rms_m: float
    ground_rms_m: float
    box_points: int
    ground_points: int

    @property
    def values(self) -> list[float]:
        """[x y z roll pitch yaw] in m and rad, as ingest's ``extrinsics`` parameter."""
        e = self.extrinsics
        return [e.x_m, e.y_m, e.z_m, e.roll_rad, e.pitch_rad, e.yaw_rad]


def _station(params: FloatArray, xyz: FloatArray) -> FloatArray:
    T = Extrinsics(*params).matrix()
    return xyz @ T[:3, :3].T + T[:3, 3]


def _chosen(station: FloatArray, target: BoxTarget, band_m: float,
            config: CalibrationConfig) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
    # The box's underside is never seen: a point low down is ground, even under the box.
    near_box = (np.abs(target.surface_distance(station)) < band_m) & (station[:, 2] > band_m)
    on_lane = ((np.abs(station[:, 0] - target.center_x_m) < config.ground_half_length_m)
               & (np.abs(station[:, 1] - target.center_y_m) < config.ground_half_width_m))
    ground = ~near_box & (np.abs(station[:, 2]) < band_m) & on_lane
    return near_box, ground


def _thinned(xyz: FloatArray, most: int, rng: np.random.Generator) -> FloatArray:
    return xyz if len(xyz) <= most else xyz[rng.choice(len(xyz), most, replace=False)]


def calibrate_sensor(points: npt.ArrayLike, target: BoxTarget, initial: Extrinsics,
                     config: CalibrationConfig = CalibrationConfig()) -> SensorCalibration:  # noqa: B008
    """Fit one sensor's T_station_sensor to its sweeps of the box and the ground.

    Args:
        points: (N, 3) the sensor's points, its own frame: several sweeps of the still box.
        target: The box and where it stands.
        initial: The configured extrinsics, the fit's start.
        config: How points are chosen.

    Raises:
        CalibrationError: If the points are not (N, 3), or too few of them lie on the box.

    """
    xyz = np.asarray(points, np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        msg = f'calibration points must be (N, 3), got {xyz.shape}'
        raise CalibrationError(msg)
    xyz = xyz[np.isfinite(xyz).all(axis=1)]
    params = np.array([initial.x_m, initial.y_m, initial.z_m, initial.roll_rad,
                       initial.pitch_rad, initial.yaw_rad])
    bands = np.geomspace(config.start_distance_m, config.end_distance_m, config.rounds)
    for band in bands:
        box, ground = _chosen(_station(params, xyz), target, band, config)
        if box.sum() < config.min_box_points:
            msg = (f'{int(box.sum())} points lie within {band:.2f} m of the calibration box '
                   f'({config.min_box_points} needed): is it where the target says, and the '
                   f'start extrinsics within {config.start_distance_m} m?')
            raise CalibrationError(msg)
        rng = np.random.default_rng(0)
        on_box, on_ground = (_thinned(xyz[mask], config.max_points, rng)
                             for mask in (box, ground))

        def residuals(p: FloatArray, on_box: FloatArray = on_box,
                      on_ground: FloatArray = on_ground) -> FloatArray:
            return np.concatenate([target.surface_distance(_station(p, on_box)),
                                   _station(p, on_ground)[:, 2]])

        params = least_squares(residuals, params, loss='soft_l1', f_scale=band / 3).x
    station = _station(params, xyz)
    box_d = target.surface_distance(station[box])
    return SensorCalibration(
        Extrinsics(*(float(v) for v in params)),
        box_rms_m=float(np.sqrt(np.mean(box_d ** 2))),
        ground_rms_m=float(np.sqrt(np.mean(station[ground, 2] ** 2))) if ground.any() else
        math.nan,
        box_points=int(box.sum()), ground_points=int(ground.sum()))
