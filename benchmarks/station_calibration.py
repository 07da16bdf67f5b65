"""Station extrinsics from a calibration box: how close `calibrate_sensor` comes back.

    ./lidar-fhwa env -- python benchmarks/station_calibration.py [--sweeps 10] [--seed 0]

Both simulated Livox HAPs sweep a still 1.2 x 1.0 x 2.5 m box on the lane
(`lidar_fhwa.sim.inspection_passes.calibration_sweeps`); the fit starts from their true
poses moved 10 cm in x and y, 5 cm in z, 1 degree in roll and pitch and 2 in yaw. Printed:
each sensor's position and angle errors after the fit, its residuals and the fit's time.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from lidar_fhwa.core.road_frame import Extrinsics
from lidar_fhwa.core.station_calibration import BoxTarget, calibrate_sensor
from lidar_fhwa.sim.backgrounds import station_sensor_poses
from lidar_fhwa.sim.inspection_passes import calibration_sweeps

TARGET = BoxTarget(1.2, 1.0, 2.5, center_x_m=1.5)
OFF = np.array([0.1, -0.1, 0.05, math.radians(1), math.radians(-1), math.radians(2)])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--sweeps', type=int, default=10)
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args()
    sweeps = calibration_sweeps(TARGET, sweeps=args.sweeps, seed=args.seed)
    print('| sensor | x, y, z error [cm] | roll, pitch, yaw error [deg] | box RMS [mm] '
          '| ground RMS [mm] | fit [s] |')
    print('|---|---|---|---|---|---|')
    for name, pose in station_sensor_poses()._asdict().items():
        true = np.array([pose.x_m, pose.y_m, pose.z_m,
                         *np.radians([pose.roll_deg, pose.pitch_deg, pose.yaw_deg])])
        points = np.concatenate([f.points for f in sweeps[name]])
        xyz = np.stack([points['x'], points['y'], points['z']], axis=1).astype(np.float64)
        started = time.perf_counter()
        fit = calibrate_sensor(xyz, TARGET, Extrinsics(*(true + OFF)))
        seconds = time.perf_counter() - started
        error = np.array(fit.values) - true
        print(f'| {name} | {", ".join(f"{100 * e:+.2f}" for e in error[:3])} | '
              f'{", ".join(f"{math.degrees(e):+.3f}" for e in error[3:])} | '
              f'{1e3 * fit.box_rms_m:.1f} | {1e3 * fit.ground_rms_m:.1f} | {seconds:.1f} |')


if __name__ == '__main__':
    main()
