"""Whole-pass reconstruction against the simulator's truth, ours beside peer registrations.

    ./lidar-fhwa env -- python benchmarks/reconstruction.py [--seed 0] [--passes 3]
        [--classes 2 5 9] [--velocity-error 0.1] [--peers] [--set field=value ...]

Each pass is one simulated vehicle driving past a roadside VLP-32C
(`lidar_fhwa.sim.dataset.simulate_pass`); its frames go to `reconstruct` with the tracker's
velocity replaced by the true one scaled by 1 + velocity-error (the tracker's own error is
about 1 %; 10 % is the stress case of DESIGN.md). Per FHWA class it prints:

- length error of the model against the vehicle's true length (median of |error|, p95);
- model-to-true-surface distance: every model point taken back to the road through its
  frame's pose and into the true vehicle frame at that frame's time, then its distance to
  the true mesh (Open3D RaycastingScene); the median over the points of a pass, then the
  median over passes;
- the largest yaw error of a pass's frame poses;
- the time of one `reconstruct` call on one core; for ours also the time Open3D's
  statistical outlier removal alone takes on the same pass (50 neighbours, 2 sigma, on each
  frame the model used and once on the merged model): the floor that the issue's own steps
  set under any registration.

With ``--peers`` the same pipeline runs with its pairwise registration swapped for Open3D's
point-to-plane ICP (yaw-projected, as the pose graph only keeps yaw) and, if installed,
probreg's FilterReg (`benchmarks/requirements-peers.txt`), all in the same run.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np

from lidar_fhwa.core import reconstruction
from lidar_fhwa.core.reconstruction import ReconstructionConfig, VehiclePass, reconstruct
from lidar_fhwa.core.registration import RegistrationResult, voxel_downsample
from lidar_fhwa.sim.dataset import DatasetConfig, SimulatedPass, simulate_pass
from lidar_fhwa.sim.library import draw_class
from lidar_fhwa.sim.mesh import merge_meshes


def true_surface(seed: int, index: int, fhwa_class: int) -> object:
    """The vehicle's mesh in its own frame, as a RaycastingScene (simulate_pass' first draw)."""
    import open3d as o3d

    shape = draw_class(fhwa_class, np.random.default_rng([seed, index]))
    mesh = merge_meshes([p.mesh for p in shape.parts] + [shape.wheel_mesh()])
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(mesh.vertices.astype(np.float32)),
                        o3d.core.Tensor(mesh.triangles.astype(np.uint32)))
    return scene


def surface_distance(model: reconstruction.VehicleModel, simulated: SimulatedPass,
                     scene: object) -> float:
    """Median distance of the model's points to the true surface [m]."""
    import open3d as o3d

    truth = simulated.truth
    t0 = simulated.frames[0].stamp_ns
    distances = []
    for k, T_vehicle_road in enumerate(model.frame_poses):
        mine = model.points[model.point_frames == k]
        if not len(mine):
            continue
        T_road_vehicle = np.linalg.inv(T_vehicle_road)
        road = mine @ T_road_vehicle[:3, :3].T + T_road_vehicle[:3, 3]
        elapsed = (model.frame_stamps_ns[k] - t0) * 1e-9
        x = truth.x_at_first_frame_m + truth.direction * truth.speed_mps * elapsed
        local = road - [x, truth.lateral_m, 0.0]
        if truth.direction < 0:
            local[:, :2] *= -1
        query = o3d.core.Tensor(local.astype(np.float32))
        distances.append(scene.compute_distance(query).numpy())
    return float(np.median(np.concatenate(distances)))


def yaw_error_deg(model: reconstruction.VehicleModel, direction: int) -> float:
    """Largest yaw error of the frame poses: T_vehicle_road should turn road x onto +-x."""
    true = 0.0 if direction > 0 else math.pi
    yaws = np.arctan2(model.frame_poses[:, 1, 0], model.frame_poses[:, 0, 0])
    return float(np.degrees(np.abs(np.angle(np.exp(1j * (yaws + true))))).max())


# --- peer registrations, swapped into the same pipeline -------------------------------------

def _open3d_icp(source: np.ndarray, target: np.ndarray, init: np.ndarray,
                max_correspondence_m: float) -> RegistrationResult:
    import open3d as o3d

    reg = o3d.pipelines.registration
    s = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(source))
    t = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(target))
    t.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(1.0, 100))
    result = reg.registration_icp(s, t, max_correspondence_m, init,
                                  reg.TransformationEstimationPointToPlane())
    T = result.transformation
    information = np.asarray(reg.get_information_matrix_from_point_clouds(
        s, t, max_correspondence_m, T))[np.ix_([3, 4, 5, 2], [3, 4, 5, 2])]
    return RegistrationResult(np.asarray(T), float(result.fitness), float(result.inlier_rmse),
                              information, 0, True)


def _probreg(source: np.ndarray, target: np.ndarray, init: np.ndarray,
             max_correspondence_m: float) -> RegistrationResult:
    from probreg import filterreg

    moved = source @ init[:3, :3].T + init[:3, 3]
    result = filterreg.registration_filterreg(moved, target, sigma2=0.05, w=0.1,
                                              update_sigma2=True, maxiter=40)
    step = np.eye(4)
    step[:3, :3] = result.transformation.rot
    step[:3, 3] = result.transformation.t
    T = step @ init
    icp = _open3d_icp(source, target, T, max_correspondence_m)  # quality and information only
    return dataclasses.replace(icp, T_target_source=T)


def peer(register: Callable[..., RegistrationResult]) -> Callable[..., RegistrationResult]:
    def coarse_to_fine(*, source: np.ndarray, target: np.ndarray, init: np.ndarray,
                       config: object) -> RegistrationResult:
        fine = getattr(config, 'fine', config)
        return register(voxel_downsample(source, 0.05), voxel_downsample(target, 0.05),
                        np.asarray(init), fine.max_correspondence_m)
    return coarse_to_fine


@contextmanager
def registration_swapped(register: Callable[..., RegistrationResult] | None) -> Iterator[None]:
    if register is None:
        yield
        return
    saved = reconstruction.ground_constrained_registration, reconstruction.filterreg
    reconstruction.ground_constrained_registration = reconstruction.filterreg = register
    try:
        yield
    finally:
        reconstruction.ground_constrained_registration, reconstruction.filterreg = saved


def methods(with_peers: bool) -> list[tuple[str, Callable[..., RegistrationResult] | None]]:
    found: list[tuple[str, Callable[..., RegistrationResult] | None]] = [
        ('ours: ground-constrained FilterReg', None)]
    if with_peers:
        found.append(('Open3D ICP point-to-plane', peer(_open3d_icp)))
        try:
            import probreg  # noqa: F401
            found.append(('probreg FilterReg', peer(_probreg)))
        except ImportError:
            print('probreg is not installed: see benchmarks/requirements-peers.txt')
    return found


def outlier_removal_s(model: reconstruction.VehicleModel, simulated: SimulatedPass) -> float:
    """CPU seconds of Open3D's remove_statistical_outlier (50, 2) on each frame the model
    used and once on the model's points."""
    import open3d as o3d

    used = set(model.frame_stamps_ns.tolist())
    clouds = [np.stack([f.points['x'], f.points['y'], f.points['z']], axis=1).astype(np.float64)
              for f in simulated.frames if f.stamp_ns in used]
    started = time.process_time()
    for xyz in [*clouds, model.points]:
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz))
        cloud.remove_statistical_outlier(nb_neighbors=50, std_ratio=2.0)
    return time.process_time() - started


def configured(items: list[str]) -> ReconstructionConfig:
    """ReconstructionConfig with FIELD=VALUE overrides; nested fields by dotted names."""
    config = ReconstructionConfig()
    for item in items:
        name, _, text = item.partition('=')
        value: object = (tuple(int(v) for v in text.split(',') if v) if name == 'skip_edges'
                         else int(text) if text.lstrip('-').isdigit() else float(text))
        path = name.split('.')
        parents = [config]
        for part in path[:-1]:
            parents.append(getattr(parents[-1], part))
        for parent, part in zip(reversed(parents), reversed(path), strict=True):
            value = dataclasses.replace(parent, **{part: value})
        config = value
    return config


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seed', type=int, default=0, help='simulation seed')
    parser.add_argument('--passes', type=int, default=3, help='passes per class')
    parser.add_argument('--classes', type=int, nargs='+', default=[2, 5, 9])
    parser.add_argument('--velocity-error', type=float, default=0.1,
                        help='relative error of the velocity handed to reconstruct')
    parser.add_argument('--peers', action='store_true', help='also run the peer registrations')
    parser.add_argument('--set', nargs='*', default=[], metavar='FIELD=VALUE',
                        help='override ReconstructionConfig fields')
    args = parser.parse_args()
    config = configured(args.set)
    passes = [(c, i, simulate_pass(DatasetConfig(), args.seed, i, c))
              for c in args.classes for i in range(args.passes)]
    print(f'seed {args.seed}, {args.passes} passes per class, velocity '
          f'{args.velocity_error:+.0%} off, {config}\n')
    print('| method | class | passes | frames (median) | length error median / p95 [m] '
          '| surface distance median [m] | yaw error max [deg] | time median [s] |')
    print('|---|---|---|---|---|---|---|---|')
    floors: dict[int, list[float]] = {}
    for name, register in methods(args.peers):
        rows: dict[int, list[tuple[float, ...]]] = {}
        for fhwa_class, index, simulated in passes:
            truth = simulated.truth
            speed = truth.direction * truth.speed_mps * (1 + args.velocity_error)
            vehicle_pass = VehiclePass(index, tuple(simulated.frames), (speed, 0.0), 0,
                                       truth.direction, truth.lateral_m)
            with registration_swapped(register):
                started = time.process_time()
                model = reconstruct(vehicle_pass, config)
                elapsed = time.process_time() - started
            scene = true_surface(args.seed, index, fhwa_class)
            rows.setdefault(fhwa_class, []).append((
                abs(model.length_m - truth.length_m), surface_distance(model, simulated, scene),
                yaw_error_deg(model, truth.direction), elapsed, model.frames_used))
            if register is None:
                floors.setdefault(fhwa_class, []).append(outlier_removal_s(model, simulated))
        for fhwa_class, values in rows.items():
            a = np.array(values)
            print(f'| {name} | {fhwa_class} | {len(a)} | {np.median(a[:, 4]):.0f} '
                  f'| {np.median(a[:, 0]):.3f} / {np.quantile(a[:, 0], 0.95):.3f} '
                  f'| {np.median(a[:, 1]):.3f} | {a[:, 2].max():.2f} | {np.median(a[:, 3]):.2f} |',
                  flush=True)
    print('\n| class | Open3D outlier removal alone, the same frames and model: median [s] |')
    print('|---|---|')
    for fhwa_class, values in floors.items():
        print(f'| {fhwa_class} | {np.median(values):.2f} |')


if __name__ == '__main__':
    main()
