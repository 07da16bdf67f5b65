"""Detection and tracking on the simulated scenarios, scored against their ground truth.

    ./lidar-fhwa env -- python benchmarks/scenario_scores.py [--duration S] [--seeds 0 1 2]

For each scenario and seed: `simulate` it into a bag (kept in out/scenarios/ for the next
run; delete them when the simulator changes), `replay` the bag through the graph in one
process, `score` the report; then one markdown table of the figures issue 4 asks for, a row
per run and one per scenario over its seeds. Each vehicle reported twice (a split) shows as
a false positive; a vehicle not reported as a miss. The duration is each scenario's own
(stop_and_go: 120 s, so that its queues drain past the sensor) unless given.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from lidar_fhwa.sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ('single_lane_truck_scale', 'multi_lane_both_ways', 'stop_and_go',
             'heavy_occlusion')


def cli(*args: str) -> None:
    done = subprocess.run([sys.executable, '-m', 'lidar_fhwa.cli', *args], cwd=ROOT,
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f'lidar-fhwa {" ".join(args)} failed:\n{done.stdout}\n{done.stderr}')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, help="default: each scenario's")
    parser.add_argument('--seeds', type=int, nargs='+', default=[0, 1, 2])
    parser.add_argument('--scenarios', nargs='+', default=list(SCENARIOS))
    parser.add_argument('-p', '--param', action='append', default=[],
                        help='a graph parameter for replay, NODE.NAME=VALUE')
    args = parser.parse_args()
    out = ROOT / 'out' / 'scenarios'
    rows = []
    for name in args.scenarios:
        duration = args.duration or load_scenario(name).duration_s
        total = dict.fromkeys(('expected', 'hits', 'missed', 'false_positives'), 0)
        worst = {'speed_mps': 0.0, 'length_m': 0.0}
        for seed in args.seeds:
            bag = out / f'{name}_s{seed}_{duration:g}s'
            if not bag.exists():
                cli('simulate', '--scenario', name, '--out', str(bag), '--seed', str(seed),
                    '--duration', str(duration))
            report = out / f'{bag.name}_report.json'
            started = time.perf_counter()
            cli('replay', str(bag), '--report', str(report), '--in-process',
                *[item for p in args.param for item in ('-p', p)])
            replay_s = time.perf_counter() - started
            score_dir = out / f'{bag.name}_score'
            cli('score', str(report), '--truth', str(bag), '--out', str(score_dir))
            score = json.loads((score_dir / 'score.json').read_text())
            det, dims = score['detection'], score['dimensions']
            for key in total:
                total[key] += det[key]
            for key in worst:
                worst[key] = max(worst[key], dims[key]['p95_abs'] or 0.0)
            rows.append(
                f"| {name} | {seed} | {duration:g} s | {det['expected']} | {det['hits']} | "
                f"{det['missed']} | {det['false_positives']} | {det['recall']:.3f} | "
                f"{det['precision']:.3f} | {error(dims['speed_mps'])} | "
                f"{error(dims['length_m'])} | {replay_s:.0f} s |")
        reported = total['hits'] + total['false_positives']
        recall = total['hits'] / total['expected'] if total['expected'] else float('nan')
        precision = total['hits'] / reported if reported else float('nan')
        rows.append(
            f"| **{name}** | all | | {total['expected']} | {total['hits']} | {total['missed']} | "
            f"{total['false_positives']} | **{recall:.3f}** | **{precision:.3f}** | "
            f"p95 <= {worst['speed_mps']:.2f} | p95 <= {worst['length_m']:.2f} | |")
    print(f'seeds {" ".join(map(str, args.seeds))}; errors: median / p95 |e|')
    print()
    print('| scenario | seed | duration | expected | hits | missed | false pos. | recall | '
          'precision | speed [m/s] | length [m] | replay |')
    print('|---|---|---|---|---|---|---|---|---|---|---|---|')
    print('\n'.join(rows))


def error(entry: dict) -> str:
    return '-' if entry['median_abs'] is None else (
        f"{entry['median_abs']:.2f} / {entry['p95_abs']:.2f}")


if __name__ == '__main__':
    main()
