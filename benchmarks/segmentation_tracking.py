"""Segmentation plus tracking per VLP-32C frame of a busy scenario, on one core.

    ./lidar-fhwa env -- python benchmarks/segmentation_tracking.py [--seconds 20]

Simulates `heavy_occlusion` (four lanes, 1100 veh/h a lane), learns the background from its
first 5 s, then times `Segmenter.segment` + `Tracker.update` per frame (the cores of the
`segmentation` and `tracking` nodes, no DDS; as in the graph, each frame's background
learning is frozen under the boxes of the tracks confirmed or lost in the frame before)
beside plain scikit-learn DBSCAN (eps 1.0 m, min_samples 5) on the same frame's foreground
points. Prints median and 99th percentile of the CPU time (`time.process_time`: what one
core spends, whatever else shares the machine).
Goal (issue 4): median <= 20 ms a frame, 5x headroom at 10 Hz.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault('OMP_NUM_THREADS', '1')  # one core, as the issue asks

import numpy as np  # noqa: E402
from sklearn.cluster import DBSCAN  # noqa: E402

from lidar_fhwa.core.segmentation import Segmenter  # noqa: E402
from lidar_fhwa.core.tracking import Tracker, TrackerOutput, TrackState  # noqa: E402
from lidar_fhwa.sim.scenario import load_scenario  # noqa: E402
from lidar_fhwa.sim.simulate import ScenarioRun  # noqa: E402


def to_road(points: np.ndarray, T: np.ndarray) -> np.ndarray:
    road = points.copy()
    xyz = np.stack([points['x'], points['y'], points['z']], axis=1) @ T[:3, :3].T + T[:3, 3]
    road['x'], road['y'], road['z'] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    return road


class NodeCores:
    """`Segmenter` and `Tracker` one frame at a time as the `segmentation` and `tracking`
    nodes run them: the background frozen under the boxes of the tracks confirmed or lost in
    the frame before (the tracks topic the segmentation node listens to)."""

    def __init__(self) -> None:
        self.segmenter, self.tracker = Segmenter(), Tracker()
        self.live: list = []

    def frame(self, stamp_ns: int, road: np.ndarray, T: np.ndarray) -> TrackerOutput:
        result = self.segmenter.segment(stamp_ns, road, T_road_sensor=T, live_boxes=self.live)
        output = self.tracker.update(stamp_ns, result.detections)
        self.live = [t.box for t in output.tracks
                     if t.state in (TrackState.CONFIRMED, TrackState.LOST)]
        return output


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=20.0)
    args = parser.parse_args()
    warmup = 50
    run = ScenarioRun(load_scenario('heavy_occlusion'), seed=0, duration_s=args.seconds + 5.0)
    T = run.scenario.sensors[0].mount.T_road_sensor()
    cores = NodeCores()
    ours, peer, sizes = [], [], []
    for index in range(run.frame_count):
        step = run.step(index)
        road = to_road(step.frames[0].frame.points, T)
        started = time.process_time()
        cores.frame(step.stamp_ns, road, T)
        elapsed = time.process_time() - started
        if index < warmup:
            continue
        foreground = cores.segmenter.background.foreground(step.frames[0].frame.points)
        xy = np.stack([road['x'][foreground], road['y'][foreground]], axis=1)
        started = time.process_time()
        if len(xy):
            DBSCAN(eps=1.0, min_samples=5).fit(xy)
        peer.append(time.process_time() - started)
        ours.append(elapsed)
        sizes.append((len(road), len(xy)))
    ms = np.array(ours) * 1e3
    peer_ms = np.array(peer) * 1e3
    points, fg = np.mean(sizes, axis=0)
    print(f'heavy_occlusion, {len(ms)} frames after {warmup} of learning; '
          f'{points:.0f} points, {fg:.0f} foreground a frame (mean)')
    print()
    print('| per frame | median ms | p99 ms |')
    print('|---|---|---|')
    print(f'| ours: segmentation + tracking | {np.median(ms):.1f} | {np.percentile(ms, 99):.1f} |')
    print(f'| peer: scikit-learn DBSCAN on the foreground only | {np.median(peer_ms):.1f} | '
          f'{np.percentile(peer_ms, 99):.1f} |')


if __name__ == '__main__':
    main()
