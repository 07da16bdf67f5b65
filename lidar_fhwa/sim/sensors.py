"""Spinning LiDAR beam model (Velodyne VLP-32C) and its mounting pose.

Angles come from velodyne_decoder's bundled calibration files. Conventions: the sensor
frame is REP-103 (x forward, y left, z up); azimuth is counter-clockwise from +x, and the
head spins clockwise seen from above, as Velodyne sensors do, so the azimuth *decreases*
during a sweep. A sweep is ``blocks_per_rotation`` firing blocks; every laser fires once
per block, in pairs, ``firing_period_s`` apart, and the block's azimuth advances during
the block. ``ring`` is the laser's rank by elevation (0 = lowest), as velodyne_pointcloud
numbers it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources

import numpy as np
import numpy.typing as npt
import yaml

from lidar_fhwa.core.road_frame import Extrinsics

from .errors import SimConfigError

VLP32C_BLOCK_PERIOD_S = 55.296e-6
"""Firing block period of the VLP-32C (16 firings of 2.304 us plus 18.432 us recharge)."""
VLP32C_FIRING_PERIOD_S = 2.304e-6
"""Time between two firings (laser pairs) within a block."""


@dataclass(frozen=True)
class LaserCalibration:
    """Per-laser angles of a spinning LiDAR, in laser-id (firing) order.

    Attributes:
        elevation_rad: (L,) elevation of each laser [rad], positive up.
        azimuth_offset_rad: (L,) azimuth correction of each laser [rad] (``rot_correction``).

    """

    elevation_rad: npt.NDArray[np.float64]
    azimuth_offset_rad: npt.NDArray[np.float64]

    def __post_init__(self) -> None:
        """Check the shapes once."""
        shape = self.elevation_rad.shape
        if self.elevation_rad.ndim != 1 or shape != self.azimuth_offset_rad.shape:
            msg = (
                f'Calibration arrays must be equal 1-D shapes, got {self.elevation_rad.shape!r} '
                f'and {self.azimuth_offset_rad.shape!r}'
            )
            raise SimConfigError(msg)

    @property
    def num_lasers(self) -> int:
        """Number of lasers."""
        return int(self.elevation_rad.shape[0])

    @property
    def rings(self) -> npt.NDArray[np.uint16]:
        """(L,) ring of each laser: its rank by elevation, 0 = lowest."""
        rings = np.empty(self.num_lasers, dtype=np.uint16)
        rings[np.argsort(self.elevation_rad, kind='stable')] = np.arange(self.num_lasers)
        return rings


def load_velodyne_calibration(model: str = 'VLP-32C') -> LaserCalibration:
    """Read a calibration bundled with velodyne_decoder (``calibrations/<model>.yml``).

    Raises:
        SimConfigError: If there is no such file or it lacks ``lasers``.

    """
    resource = resources.files('velodyne_decoder') / 'calibrations' / f'{model}.yml'
    if not resource.is_file():
        msg = f'velodyne_decoder bundles no calibration for model {model!r}'
        raise SimConfigError(msg)
    data = yaml.safe_load(resource.read_text())
    lasers = data.get('lasers') if isinstance(data, dict) else None
    if not lasers:
        msg = f'Calibration {model!r} has no lasers'
        raise SimConfigError(msg)
    lasers = sorted(lasers, key=lambda laser: int(laser['laser_id']))
    return LaserCalibration(
        elevation_rad=np.array([float(laser['vert_correction']) for laser in lasers]),
        azimuth_offset_rad=np.array([float(laser.get('rot_correction', 0.0)) for laser in lasers]),
    )


@dataclass(frozen=True)
class MountingPose:
    """Pose of the sensor in the road frame (origin on the ground below the sensor).

    Rotation is ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (intrinsic z-y'-x'').
    """

    height_m: float = 2.0
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    yaw_deg: float = 0.0

    def T_road_sensor(self) -> npt.NDArray[np.float64]:
        """Return the (4, 4) homogeneous transform from sensor to road coordinates."""
        return Extrinsics(
            z_m=self.height_m, roll_rad=math.radians(self.roll_deg),
            pitch_rad=math.radians(self.pitch_deg), yaw_rad=math.radians(self.yaw_deg),
        ).matrix()


@dataclass(frozen=True)
class SpinningLidarConfig:
    """Beam and measurement model of a spinning LiDAR (defaults: VLP-32C at 10 Hz)."""

    model: str = 'VLP-32C'
    blocks_per_rotation: int = 1800
    """Firing blocks per sweep: 1800 is 0.2 deg steps."""
    block_period_s: float = VLP32C_BLOCK_PERIOD_S
    firing_period_s: float = VLP32C_FIRING_PERIOD_S
    lasers_per_firing: int = 2
    start_azimuth_deg: float = 0.0
    """Azimuth of the first block of a sweep (where the frame is cut)."""
    range_noise_m: float = 0.02
    """Standard deviation of the Gaussian range noise [m]."""
    dropout: float = 0.01
    """Probability that a return is lost."""
    min_range_m: float = 1.0
    max_range_m: float = 200.0

    def __post_init__(self) -> None:
        """Check the values once."""
        checks = {
            'blocks_per_rotation': self.blocks_per_rotation > 0,
            'block_period_s': self.block_period_s > 0,
            'firing_period_s': self.firing_period_s >= 0,
            'lasers_per_firing': self.lasers_per_firing > 0,
            'range_noise_m': self.range_noise_m >= 0,
            'dropout': 0.0 <= self.dropout < 1.0,
            'min_range_m': 0.0 <= self.min_range_m < self.max_range_m,
        }
        for field, ok in checks.items():
            if not ok:
                msg = f'SpinningLidarConfig.{field} is out of range: {getattr(self, field)!r}'
                raise SimConfigError(msg)

    @property
    def sweep_period_s(self) -> float:
        """Duration of one sweep [s] (99.53 ms for the VLP-32C defaults)."""
        return self.blocks_per_rotation * self.block_period_s


@dataclass(frozen=True)
class RayTable:
    """Every ray of one sweep, block-major (ray ``i`` is block ``i // L``, laser ``i % L``).

    Attributes:
        directions: (N, 3) unit directions in the sensor frame.
        time_s: (N,) firing time from the start of the sweep [s].
        ring: (N,) ring of the ray's laser.
        elevation_rad: (N,) elevation of the ray's laser [rad].

    """

    directions: npt.NDArray[np.float64]
    time_s: npt.NDArray[np.float64]
    ring: npt.NDArray[np.uint16]
    elevation_rad: npt.NDArray[np.float64]

    def __len__(self) -> int:
        """Return the number of rays."""
        return int(self.time_s.shape[0])


@dataclass(frozen=True)
class Returns:
    """Measured returns of the rays that came back.

    Attributes:
        ray_index: (M,) index into the :class:`RayTable`.
        range_m: (M,) measured range, with noise [m].
        intensity: (M,) 0..255.

    """

    ray_index: npt.NDArray[np.int64]
    range_m: npt.NDArray[np.float64]
    intensity: npt.NDArray[np.float32]


class SpinningLidar:
    """The rays of a sweep and the measurement of their true ranges."""

    def __init__(
        self,
        config: SpinningLidarConfig | None = None,
        calibration: LaserCalibration | None = None,
    ) -> None:
        """Build the ray table once (calibration default: the config's model)."""
        self.config = config or SpinningLidarConfig()
        self.calibration = calibration or load_velodyne_calibration(self.config.model)
        self.rays = self._ray_table()

    def _ray_table(self) -> RayTable:
        cfg, cal = self.config, self.calibration
        lasers = np.arange(cal.num_lasers)
        firing_s = (lasers // cfg.lasers_per_firing) * cfg.firing_period_s
        block_s = np.arange(cfg.blocks_per_rotation) * cfg.block_period_s
        time_s = (block_s[:, None] + firing_s[None, :]).reshape(-1)
        step_rad = 2.0 * math.pi / cfg.blocks_per_rotation
        # Clockwise spin: the azimuth falls by one step per block, also within a block.
        azimuth = (
            math.radians(cfg.start_azimuth_deg)
            - time_s / cfg.block_period_s * step_rad
            + np.tile(cal.azimuth_offset_rad, cfg.blocks_per_rotation)
        )
        elevation = np.tile(cal.elevation_rad, cfg.blocks_per_rotation)
        cos_el = np.cos(elevation)
        directions = np.stack(
            [cos_el * np.cos(azimuth), cos_el * np.sin(azimuth), np.sin(elevation)], axis=1,
        )
        return RayTable(directions, time_s, np.tile(cal.rings, cfg.blocks_per_rotation), elevation)

    def measure(
        self,
        true_range_m: npt.NDArray[np.float64],
        cos_incidence: npt.NDArray[np.float64],
        reflectivity: npt.NDArray[np.float64],
        rng: np.random.Generator,
    ) -> Returns:
        """Turn true ranges into returns: range limits, dropout, noise, intensity.

        Args:
            true_range_m: (N,) distance to the first surface per ray, ``inf`` for none.
            cos_incidence: (N,) |cos| of the angle between ray and surface normal.
            reflectivity: (N,) surface reflectivity 0..1.
            rng: Source of noise and dropout.

        Raises:
            SimConfigError: If the arrays do not have one entry per ray.

        """
        n = len(self.rays)
        for name, array in (('true_range_m', true_range_m), ('cos_incidence', cos_incidence),
                            ('reflectivity', reflectivity)):
            if array.shape != (n,):
                msg = f'{name} must have shape {(n,)!r}, got {array.shape!r}'
                raise SimConfigError(msg)
        cfg = self.config
        noisy = true_range_m + rng.normal(0.0, cfg.range_noise_m, n) if cfg.range_noise_m else (
            true_range_m.copy()
        )
        kept = (np.isfinite(true_range_m) & (noisy >= cfg.min_range_m)
                & (noisy <= cfg.max_range_m) & (rng.random(n) >= cfg.dropout))
        index = np.flatnonzero(kept)
        intensity = 255.0 * np.clip(reflectivity[index] * np.abs(cos_incidence[index]), 0.0, 1.0)
        return Returns(index, noisy[index], intensity.astype(np.float32))
