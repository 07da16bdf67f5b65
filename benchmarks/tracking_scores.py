"""Segmentation and tracking alone on the simulated scenarios, scored against their truth.

    ./lidar-fhwa env -- python benchmarks/tracking_scores.py [--scenarios ...] [--seeds 0 1 2]

The fast loop beside `scenario_scores.py`: no DDS, no reconstruction or classification, so a
60 s scenario takes under a minute. Each scenario is simulated again frame by frame (the same
seed gives the same frames as its bag), run through `Segmenter.segment` and `Tracker.update`
as the `segmentation` and `tracking` nodes run them (background frozen under the boxes of the
tracks confirmed or lost in the frame before), and every finished track becomes a report row
(pass time, direction, lane offset, spot speed at the pass, the tracker's length) scored with
`score_report` against the ground truth of the bag in out/scenarios/ (simulated there first if
missing). Prints one row per run: counts, recall, precision, speed and length errors
(median / p95 of |reported - true|) and the CPU milliseconds a frame (median).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault('OMP_NUM_THREADS', '1')  # one core, as the nodes run

import numpy as np  # noqa: E402

from lidar_fhwa.core.tracking import VehicleTrack  # noqa: E402
from lidar_fhwa.eval.score import score_report  # noqa: E402
from lidar_fhwa.eval.truth import read_ground_truth  # noqa: E402
from lidar_fhwa.sim.scenario import load_scenario  # noqa: E402
from lidar_fhwa.sim.simulate import ScenarioRun  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from scenario_scores import ROOT, SCENARIOS, cli, error  # noqa: E402
from segmentation_tracking import NodeCores, to_road  # noqa: E402


def report_row(track: VehicleTrack) -> dict[str, object]:
    stamps = [d.stamp_ns * 1e-9 for d in track.detections]
    return {'id': track.track_id, 't_first': min(stamps), 't_last': max(stamps),
            't_pass': track.pass_time_ns * 1e-9, 'direction': track.direction,
            'lateral_m': track.lateral_offset_m, 'speed_mps': track.speed_at_pass_mps(),
            'length_m': track.length_m}


def score_run(name: str, seed: int, duration_s: float) -> str:
    bag = ROOT / 'out' / 'scenarios' / f'{name}_s{seed}_{duration_s:g}s'
    if not bag.exists():
        cli('simulate', '--scenario', name, '--out', str(bag), '--seed', str(seed),
            '--duration', str(duration_s))
    run = ScenarioRun(load_scenario(name), seed=seed, duration_s=duration_s)
    T = run.scenario.sensors[0].mount.T_road_sensor()
    cores = NodeCores()
    finished: list[VehicleTrack] = []
    cpu_s = []
    for index in range(run.frame_count):
        step = run.step(index)
        road = to_road(step.frames[0].frame.points, T)
        started = time.process_time()
        finished += cores.frame(step.stamp_ns, road, T).finished
        cpu_s.append(time.process_time() - started)
    finished += cores.tracker.finish_all()
    report = {'source': str(bag), 'frames': run.frame_count, 'frames_dropped': 0,
              'duration_s': duration_s, 'errors': [],
              'vehicles': [report_row(t) for t in finished]}
    score = score_report(report, read_ground_truth(bag))
    det, dims = score['detection'], score['dimensions']
    return (f"| {name} | {seed} | {det['expected']} | {det['hits']} | {det['missed']} | "
            f"{det['false_positives']} | {det['recall']:.3f} | {det['precision']:.3f} | "
            f"{error(dims['speed_mps'])} | {error(dims['length_m'])} | "
            f"{1e3 * float(np.median(cpu_s)):.1f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seeds', type=int, nargs='+', default=[0, 1, 2])
    parser.add_argument('--scenarios', nargs='+', default=list(SCENARIOS))
    args = parser.parse_args()
    print('| scenario | seed | expected | hits | missed | false pos. | recall | precision | '
          'speed [m/s] | length [m] | CPU ms a frame |')
    print('|---|---|---|---|---|---|---|---|---|---|---|')
    for name in args.scenarios:
        for seed in args.seeds:
            print(score_run(name, seed, load_scenario(name).duration_s), flush=True)


if __name__ == '__main__':
    main()
