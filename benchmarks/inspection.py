"""Carriage inspection against the simulator's truth: station passes and the paper's trucks.

    ./lidar-fhwa env -- python benchmarks/inspection.py [--seed 0] [--passes 20]
        [--repeats 10] [--speed-error 0.01] [--workers 1] [--baseline FILE] [--default-heap]

Each pass is one truck driven through the simulated inspection station past both Livox HAPs
(`lidar_fhwa.sim.inspection_passes`), reconstructed with the tracker's speed ``speed-error``
off (issue 4 measured 1 %), and measured by `inspect_carriage`. Two tables:

1. ``--passes`` random carriages (open with 0-6 tie bars and often cargo, sometimes heaped over
   the walls, or closed; 4.5-13 m; up to 20 km/h; either direction; dust up to 0.02 echoes
   a ray): the share of passes within +-5 cm for length, width, height and floor height,
   tie bars all found within +-5 cm (and those standing clear of the cargo, where the others
   lie buried in it: found, and no bar where there is none; one half in the load may be found
   or not), the right-rear top corner within +-8 cm in the station frame at the pass time,
   and how many passes with a true error over 10 cm (length, width, height, floor or
   corner) were flagged ``needs_review``.
2. The paper's four trucks (its Table 1) measured ``--repeats`` times each (new seed, speed
   and dust each time): mean and standard deviation of each dimension against the truth.

Also the time of one `inspect_carriage` call (one core) and of the model it was given, and
the time on about 1.2 M raw points of each paper truck (the issue's merged dual-Livox frame);
with ``--baseline``, an earlier checkout's code timed in turn with ours on those frames.
``--passes 0 --repeats 0`` times the frames alone. The process keeps its freed memory as the
nodes' do (`lidar_fhwa.heap`); ``--default-heap`` times it with glibc's default.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import resource
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np
from threadpoolctl import threadpool_limits

from lidar_fhwa.core.errors import CoreError
from lidar_fhwa.core.inspection import inspect_carriage, point_at_pass_time
from lidar_fhwa.heap import keep_freed_memory
from lidar_fhwa.sim.inspection_passes import (
    MAX_SPEED_MPS,
    PAPER_VEHICLES,
    CarriageSpec,
    PassOptions,
    carriage_truck,
    random_carriage_spec,
    reconstruct_inspection_pass,
    simulate_inspection_pass,
)

TOLERANCE_M = 0.05
CORNER_TOLERANCE_M = 0.08
REVIEW_ERROR_M = 0.10
DIMENSIONS = ('length_m', 'width_m', 'height_m', 'floor_height_m')


@dataclass(frozen=True)
class Outcome:
    """One pass measured: errors against the truth [m], NaN where nothing was measured."""

    label: str
    open_top: bool
    errors: dict[str, float]
    bars_ok: bool | None
    """All tie bars found within 5 cm (None: the carriage has none)."""
    seen_bars_ok: bool | None
    """Those that stand clear of the cargo found within 5 cm, and no bar where there is
    none: a bar half in the load may be found or not."""
    corner_m: float
    needs_review: bool
    reasons: tuple[str, ...]
    failed: str
    inspect_s: float
    model_points: int

    @property
    def worst_m(self) -> float:
        values = [abs(v) for v in self.errors.values()] + [self.corner_m]
        return math.inf if any(math.isnan(v) for v in values) else max(values)


def bars_match(found: tuple[float, ...], truth: tuple[float, ...]) -> bool:
    """As many bars as the truth, each within 5 cm."""
    return len(found) == len(truth) and bool(
        np.all(np.abs(np.subtract(found, truth)) <= TOLERANCE_M))


def clear_bars_match(found: tuple[float, ...], clear: tuple[float, ...],
                     truth: tuple[float, ...]) -> bool:
    """Each bar clear of the cargo found within 5 cm, and each bar found within 5 cm of its
    own true one."""
    nearest = [int(np.argmin(np.abs(np.subtract(truth, x)))) for x in found]
    return (all(np.any(np.abs(np.subtract(found, x)) <= TOLERANCE_M) for x in clear)
            and all(abs(x - truth[k]) <= TOLERANCE_M for x, k in zip(found, nearest, strict=True))
            and len(set(nearest)) == len(found))


def run_pass(job: tuple[str, CarriageSpec, int, float]) -> Outcome:
    """Simulate, reconstruct and measure one pass (in a worker process)."""
    label, spec, seed, speed_error = job
    rng = np.random.default_rng([seed, 99])
    options = PassOptions(speed_mps=float(rng.uniform(1.5, MAX_SPEED_MPS)),
                          direction=1 if rng.random() < 0.5 else -1,
                          lane_y_m=float(rng.uniform(-0.3, 0.3)),
                          dust_rate=float(rng.uniform(0.0, 0.02)))
    inspection = simulate_inspection_pass(carriage_truck(spec), options, seed=seed)
    truth = inspection.carriage
    nan = dict.fromkeys(DIMENSIONS, math.nan)
    try:
        model = reconstruct_inspection_pass(inspection, speed_error=speed_error)
        # One core: process_time counts every thread's, and OpenBLAS's spin idle for these
        # small products (0.71 s against 0.44 s a model, the same wall time).
        with threadpool_limits(1):
            start = time.process_time()
            m = inspect_carriage(model.points, near=inspection.near,
                                 motion_residual_m=model.motion_residual_m)
            spent = time.process_time() - start
    except CoreError as error:
        return Outcome(label, spec.open_top, nan, None, None, math.nan, True, (), str(error),
                       math.nan, 0)
    errors = {k: getattr(m, k) - getattr(truth, k) for k in DIMENSIONS}
    bars_ok = bars_match(m.tie_bars_x_m, truth.tie_bars_x_m) if truth.tie_bars_x_m else None
    seen_bars_ok = (clear_bars_match(m.tie_bars_x_m, spec.visible_tie_bars_x_m,
                                     truth.tie_bars_x_m) if truth.tie_bars_x_m else None)
    corner = point_at_pass_time(m.rear_corner, frame_stamps_ns=model.frame_stamps_ns,
                                frame_poses=model.frame_poses, pass_time_ns=model.pass_time_ns)
    return Outcome(label, spec.open_top, errors, bars_ok, seen_bars_ok,
                   float(np.linalg.norm(corner - inspection.true_rear_corner())),
                   m.needs_review, m.review_reasons, '', spent, len(model.points))


RAW_POINTS = 1_200_000
"""Points of the issue's merged dual-Livox frame (the paper's: about 1.2 M)."""


@dataclass(frozen=True)
class FrameTime:
    """`inspect_carriage` on one raw frame: its points, our CPU seconds (the least of the
    calls), of them that call's in the kernel and its page faults, and the baseline's
    seconds (NaN without one)."""

    points: int
    seconds: float
    kernel_s: float
    page_faults: int
    baseline_s: float


def raw_points_time(spec: CarriageSpec, seed: int, baseline: ModuleType | None = None,
                    ) -> FrameTime:
    """`inspect_carriage` timed (one core, the least of three runs) on a pass's raw points,
    the densest sweeps until :data:`RAW_POINTS`, each point moved into the vehicle frame by
    the truck's true motion at its own time: a frame as large as the issue's, where the
    station's models hold about a third of that. With a ``baseline`` module, its
    `inspect_carriage` runs in turn with ours (the least of seven runs each): this host's
    speed drifts, so codes are compared side by side."""
    inspection = simulate_inspection_pass(carriage_truck(spec), PassOptions(), seed=seed)
    vehicle = inspection.vehicle
    clouds = []
    for frame in inspection.frames:
        p = frame.points
        xyz = np.stack([p['x'], p['y'], p['z']], axis=1).astype(np.float64)
        at = vehicle.position_at(frame.stamp_ns * 1e-9 + p['time'].astype(np.float64))
        clouds.append((xyz - at) @ vehicle.rotation())
    clouds.sort(key=len, reverse=True)
    count = int(np.searchsorted(np.cumsum([len(c) for c in clouds]), RAW_POINTS)) + 1
    xyz = np.concatenate(clouds[:count])
    codes = [inspect_carriage] + ([baseline.inspect_carriage] if baseline else [])
    spent: list[list[float]] = [[] for _ in codes]
    kernel, faults = [], []
    with threadpool_limits(1):
        for _ in range(7 if baseline else 3):
            for code, seconds in zip(codes, spent, strict=True):
                before = resource.getrusage(resource.RUSAGE_SELF)
                start = time.process_time()
                code(xyz, near=inspection.near)
                seconds.append(time.process_time() - start)
                after = resource.getrusage(resource.RUSAGE_SELF)
                if code is inspect_carriage:
                    kernel.append(after.ru_stime - before.ru_stime)
                    faults.append(after.ru_minflt - before.ru_minflt)
    least = int(np.argmin(spent[0]))
    return FrameTime(len(xyz), spent[0][least], kernel[least], faults[least],
                     min(spent[1]) if baseline else math.nan)


def load_baseline(path: Path) -> ModuleType:
    """Another checkout's ``lidar_fhwa/core/inspection.py`` (``git show
    REV:lidar_fhwa/core/inspection.py > FILE``), loaded beside ours in ``lidar_fhwa.core``, so
    its relative imports come from this checkout."""
    spec = importlib.util.spec_from_file_location('lidar_fhwa.core.inspection_baseline', path)
    if spec is None or spec.loader is None or not path.is_file():
        msg = f'no Python module at {path}'
        raise SystemExit(msg)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def share(flags: list[bool]) -> str:
    return f'{100 * np.mean(flags):.0f} % ({sum(flags)}/{len(flags)})' if flags else '-'


def pass_table(outcomes: list[Outcome]) -> None:
    print('| carriages | passes | failed | length | width | height | floor | tie bars | '
          'tie bars clear of the cargo | rear corner | error > 10 cm flagged | flagged |')
    print('|---|---|---|---|---|---|---|---|---|---|---|---|')
    for name, group in (('open', [o for o in outcomes if o.open_top]),
                        ('closed', [o for o in outcomes if not o.open_top]),
                        ('all', outcomes)):
        done = [o for o in group if not o.failed]
        within = [share([abs(o.errors[k]) <= TOLERANCE_M for o in done]) for k in DIMENSIONS]
        bars = share([bool(o.bars_ok) for o in done if o.bars_ok is not None])
        seen = share([bool(o.seen_bars_ok) for o in done if o.seen_bars_ok is not None])
        corner = share([o.corner_m <= CORNER_TOLERANCE_M for o in done])
        bad = [o for o in done if o.worst_m > REVIEW_ERROR_M]
        flagged = share([o.needs_review for o in bad])
        print(f'| {name} | {len(group)} | {len(group) - len(done)} | {" | ".join(within)} | '
              f'{bars} | {seen} | {corner} | {flagged} | {share([o.needs_review for o in done])} |')


def paper_table(outcomes: list[Outcome]) -> None:
    print('| truck | truth L x W x H [cm] | runs | length error mean / sd [cm] | width | '
          'height | floor | tie bars within 5 cm | flagged |')
    print('|---|---|---|---|---|---|---|---|---|')
    for name, spec in PAPER_VEHICLES.items():
        done = [o for o in outcomes if o.label == name and not o.failed]
        cells = []
        for k in DIMENSIONS:
            e = np.array([o.errors[k] for o in done]) * 100
            cells.append(f'{np.mean(e):+.1f} / {np.std(e):.1f}' if e.size else '-')
        truth = ' x '.join(f'{v * 100:.0f}' for v in (spec.length_m, spec.width_m,
                                                       spec.wall_height_m))
        bars = share([bool(o.bars_ok) for o in done])
        print(f'| {name} | {truth} | {len(done)} | {" | ".join(cells)} | {bars} | '
              f'{share([o.needs_review for o in done])} |')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seed', type=int, default=0, help='simulation seed')
    parser.add_argument('--passes', type=int, default=20, help='random station passes')
    parser.add_argument('--repeats', type=int, default=10, help='runs of each paper truck')
    parser.add_argument('--speed-error', type=float, default=0.01,
                        help="the tracker's speed error given to reconstruction")
    parser.add_argument('--workers', type=int, default=1, help='processes')
    parser.add_argument('--default-heap', action='store_true',
                        help="glibc's default heap, not the nodes' (lidar_fhwa.heap)")
    parser.add_argument('--baseline', type=Path,
                        help="an earlier inspection.py, timed in turn with ours on the raw "
                             "frames (git show REV:lidar_fhwa/core/inspection.py > FILE)")
    args = parser.parse_args()
    # The heap as every node's process keeps it, here and in the workers.
    heap_setting = None if args.default_heap else keep_freed_memory
    if heap_setting:
        heap_setting()
    baseline = load_baseline(args.baseline) if args.baseline else None
    rng = np.random.default_rng(args.seed)
    jobs = [(f'random_{i}', random_carriage_spec(rng), args.seed * 10_000 + i, args.speed_error)
            for i in range(args.passes)]
    jobs += [(name, spec, args.seed * 10_000 + 1000 * (k + 1) + r, args.speed_error)
             for k, (name, spec) in enumerate(PAPER_VEHICLES.items())
             for r in range(args.repeats)]
    with ProcessPoolExecutor(args.workers, initializer=heap_setting) as pool:
        outcomes = list(pool.map(run_pass, jobs))
    random_passes = [o for o in outcomes if o.label.startswith('random_')]
    print(f'seed {args.seed}, speed error {args.speed_error:+.0%}, tolerance +-5 cm '
          f'(corner +-8 cm)\n')
    pass_table(random_passes)
    print()
    paper_table([o for o in outcomes if not o.label.startswith('random_')])
    timed = [o for o in outcomes if not o.failed]
    if timed:
        print(f'\ninspect_carriage: median {np.median([o.inspect_s for o in timed]):.2f} s CPU '
              f'a model of median {np.median([o.model_points for o in timed]) / 1e3:.0f} k '
              f'points')
    for k, (name, spec) in enumerate(PAPER_VEHICLES.items()):
        frame = raw_points_time(spec, args.seed * 10_000 + 1000 * (k + 1), baseline)
        line = (f'inspect_carriage on {frame.points / 1e6:.2f} M raw points of {name}: '
                f'{frame.seconds:.2f} s CPU ({frame.kernel_s:.3f} s in the kernel, '
                f'{frame.page_faults} page faults)')
        if baseline:
            line += (f', the baseline {frame.baseline_s:.2f} s '
                     f'({frame.seconds / frame.baseline_s:.2f} of its time)')
        print(line)
    for o in outcomes:
        if o.failed or (o.worst_m > REVIEW_ERROR_M and not o.needs_review):
            errors = {k: round(v, 3) for k, v in o.errors.items()}
            print(f'  {o.label}: {o.failed or "unflagged"} {errors} corner {o.corner_m:.3f} '
                  f'{o.reasons}')


if __name__ == '__main__':
    main()
