"""A tractor and semitrailer on a curve against the same vehicle driving straight.

    ./lidar-fhwa env -- python benchmarks/articulation.py [--passes 10] [--radius 300]
        [--set field=value ...]

Each pass is `lidar_fhwa.sim.articulated.articulated_pass` (a 53 ft van at 10 m/s, 6 m from
a roadside VLP-32C); the straight one is the same draw on a curve of radius 1e9 m. Its
frames go to `reconstruct` with the speed 1 % off and the kingpin's position at each frame
as the tracker's box centres.
Per pass: the length and width errors, against the vehicle standing straight and against
it as it stood at the model's reference frame (`articulated_outline`: on a curve its units
stand apart, and the rig is wider than either), the axle count read, the spread of the
registered frame yaws against the curve's turn over the same frames, and the largest yaw
error of a frame against that turn since the reference frame.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from reconstruction import configured

from lidar_fhwa.core.axles import detect_axles, near_side
from lidar_fhwa.core.reconstruction import VehiclePass, reconstruct
from lidar_fhwa.sim.articulated import articulated_outline, articulated_pass

STRAIGHT_M = 1e9


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--passes', type=int, default=10)
    parser.add_argument('--radius', type=float, default=300.0, help='curve radius [m]')
    parser.add_argument('--set', nargs='*', default=[], metavar='FIELD=VALUE',
                        help='override ReconstructionConfig fields')
    args = parser.parse_args()
    config = configured(args.set)
    print(f'{args.passes} passes, curve radius {args.radius:g} m, {config}\n')
    print('| pass | road | length error [m] | width error [m] '
          '| length error, the vehicle as it stood [m] | width error, as it stood [m] '
          '| axles read / true | frame yaw spread, registered / the curve [deg] '
          '| yaw error, largest [deg] |')
    print('|---|---|---|---|---|---|---|---|---|')
    for index in range(args.passes):
        for road, radius in (('curve', args.radius), ('straight', STRAIGHT_M)):
            simulated, kingpins = articulated_pass(0, index, radius_m=radius)
            truth = simulated.truth
            times = np.array([f.stamp_ns for f in simulated.frames]) * 1e-9
            velocity = np.polyfit(times, kingpins, 1)[0]
            model = reconstruct(VehiclePass(
                index, tuple(simulated.frames), (velocity[0] * 1.01, velocity[1]), 0, 1,
                truth.lateral_m, centres_m=kingpins), config)
            axles = detect_axles(model.points, near=near_side(model.lateral_offset_m, 1))
            yaws = np.degrees(np.arctan2(model.frame_poses[:, 1, 0], model.frame_poses[:, 0, 0]))
            # The trailer's heading turns with its kingpin's x, which runs at the speed.
            used = model.frame_stamps_ns * 1e-9
            turn = math.degrees(truth.speed_mps * float(np.ptp(used)) / radius)
            reference = len(used) // 2
            true_yaws = -np.degrees(truth.speed_mps * (used - used[reference]) / radius)
            yaw_error = float(np.abs(yaws - yaws[reference] - true_yaws).max())
            # The truth as the vehicle stood at the reference frame, units apart, in the
            # model's frame.
            outline = articulated_outline(0, index, radius_m=radius, stamp_s=used[reference])
            pose = model.frame_poses[reference]
            posed = np.ptp(outline @ pose[:3, :3].T + pose[:3, 3], axis=0)
            print(f'| {index} | {road} | {model.length_m - truth.length_m:+.3f} '
                  f'| {model.width_m - truth.width_m:+.3f} '
                  f'| {model.length_m - posed[0]:+.3f} | {model.width_m - posed[1]:+.3f} '
                  f'| {axles.count} / {len(truth.axle_positions_m)} '
                  f'| {np.ptp(yaws):.2f} / {turn:.2f} | {yaw_error:.2f} |', flush=True)


if __name__ == '__main__':
    main()
