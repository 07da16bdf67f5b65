"""SORT tracking against simulated roadside passes.

Detections come from the simulator's ground-truth labels (the clustering stage is tested on
its own): per vehicle and frame, its road-frame points and their axis-aligned box. The
``ring`` field of those points carries the vehicle's id, so a finished track can be checked
for the vehicles whose points it holds.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest
import yaml

from lidar_fhwa.core.errors import ConfigError, CoreError
from lidar_fhwa.core.objects import Detection, OrientedBox
from lidar_fhwa.core.tracking import (
    FinishReason,
    Tracker,
    TrackerConfig,
    TrackerOutput,
    TrackState,
    VehicleTrack,
    join_detections,
)
from lidar_fhwa.io.frame import POINT_DTYPE
from lidar_fhwa.sim.frames import simulate_frame
from lidar_fhwa.sim.library import draw_class, draw_vehicle
from lidar_fhwa.sim.scenario import load_scenario
from lidar_fhwa.sim.scene import RoadScene
from lidar_fhwa.sim.sensors import MountingPose, make_lidar
from lidar_fhwa.sim.simulate import SIM_START_NS, ScenarioRun
from lidar_fhwa.sim.vehicles import Trajectory, Vehicle

PERIOD_S = 0.1
ROOT = Path(__file__).resolve().parents[2]
FIXTURES = ROOT / 'test' / 'fixtures'
MIN_POINTS = 10
"""A vehicle with fewer returns in a frame is not detected in it."""


@dataclass(frozen=True)
class Frame:
    stamp_ns: int
    detections: dict[int, Detection]  # by vehicle id


@dataclass(frozen=True)
class Pass:
    frames: list[Frame]
    vehicles: dict[int, Vehicle]

    def scene_time_s(self, stamp_ns: int | np.int64) -> float:
        return (int(stamp_ns) - SIM_START_NS) * 1e-9


def box_of(points: npt.NDArray[np.void]) -> OrientedBox:
    x, y, z = (points[k].astype(np.float64) for k in ('x', 'y', 'z'))
    return OrientedBox((x.min() + x.max()) / 2, (y.min() + y.max()) / 2, x.max() - x.min(),
                       y.max() - y.min(), 0.0, z.min(), z.max())


def detections_of(points: npt.NDArray[np.void], label: npt.NDArray[np.int32],
                  T_road_sensor: npt.NDArray[np.float64], stamp_ns: int) -> dict[int, Detection]:
    """One detection per labelled vehicle, points moved into the road frame."""
    road = points.copy()
    xyz = np.stack([points[k].astype(np.float64) for k in ('x', 'y', 'z')], axis=1)
    xyz = xyz @ T_road_sensor[:3, :3].T + T_road_sensor[:3, 3]
    road['x'], road['y'], road['z'] = xyz.T
    detections = {}
    for vehicle_id in np.unique(label[label >= 0]):
        mine = road[label == vehicle_id]
        if len(mine) >= MIN_POINTS:
            mine['ring'] = vehicle_id
            detections[int(vehicle_id)] = Detection(stamp_ns, box_of(mine), mine)
    return detections


def ray_cast_pass(vehicles: list[Vehicle], frames: int) -> Pass:
    """A VLP-32C 2 m up at the road origin, no background, watching ``vehicles``."""
    lidar, mount = make_lidar('VLP-32C', start_azimuth_deg=-90.0), MountingPose(height_m=2.0)
    scene, T = RoadScene([], vehicles), mount.T_road_sensor()
    out = []
    for i in range(frames):
        stamp = SIM_START_NS + i * 100_000_000
        sim = simulate_frame(lidar, mount, scene, sweep_index=i, sweep_start_s=i * PERIOD_S,
                             stamp_ns=stamp, rng=np.random.default_rng(i))
        out.append(Frame(stamp, detections_of(sim.frame.points, sim.label, T, stamp)))
    return Pass(out, {v.vehicle_id: v for v in vehicles})


def run(frames: Iterable[Frame], config: TrackerConfig | None = None,
        ) -> tuple[list[VehicleTrack], list[TrackerOutput]]:
    tracker = Tracker(config)
    outputs = [tracker.update(f.stamp_ns, list(f.detections.values())) for f in frames]
    return [v for o in outputs for v in o.finished] + list(tracker.finish_all()), outputs


def vehicles_in(track: VehicleTrack) -> Counter[int]:
    """Points of each vehicle the track holds."""
    return Counter(int(r) for d in track.detections for r in d.points['ring'])


def truth_pass_time_s(vehicle: Vehicle) -> float:
    """Scene time the vehicle's footprint centre crossed road x = 0."""
    trajectory = vehicle.trajectory
    return float(np.interp(0.0, vehicle.direction * trajectory.x_m, trajectory.time_s))


def truth_mean_speed_mps(vehicle: Vehicle, t0_s: float, t1_s: float) -> float:
    x = vehicle.trajectory.x_at(np.array([t0_s, t1_s]))
    return float((x[1] - x[0]) / (t1_s - t0_s))


def one_track_each(finished: list[VehicleTrack], expected: Iterable[int],
                   ) -> dict[int, VehicleTrack]:
    """Check every expected vehicle is exactly one track holding only its points."""
    by_vehicle: dict[int, list[VehicleTrack]] = {}
    for track in finished:
        counts = vehicles_in(track)
        assert len(counts) == 1, f'track {track.track_id} merges vehicles {dict(counts)}'
        by_vehicle.setdefault(next(iter(counts)), []).append(track)
    assert sorted(by_vehicle) == sorted(expected)
    splits = {v: [t.track_id for t in ts] for v, ts in by_vehicle.items() if len(ts) > 1}
    assert not splits, f'vehicles split into several tracks: {splits}'
    return {v: ts[0] for v, ts in by_vehicle.items()}


def seen_vehicles(frames: Sequence[Frame], min_frames: int = 3) -> set[int]:
    counts = Counter(v for f in frames for v in f.detections)
    return {v for v, n in counts.items() if n >= min_frames}


@pytest.fixture(scope='module')
def truck_scale() -> Pass:
    """30 s of the truck-scale ramp: trucks and cars slowing for the scale, one lane."""
    scenario_run = ScenarioRun(load_scenario('single_lane_truck_scale'), seed=0, duration_s=30.0)
    T = scenario_run.scenario.sensors[0].mount.T_road_sensor()
    frames = []
    for i in range(scenario_run.frame_count):
        step = scenario_run.step(i)
        sim = step.frames[0]
        frames.append(Frame(step.stamp_ns,
                            detections_of(sim.frame.points, sim.label, T, step.stamp_ns)))
    return Pass(frames, {v.vehicle_id: v for v in scenario_run.vehicles})


# --- whole passes -----------------------------------------------------------------------------

def test_every_vehicle_of_a_single_lane_scenario_is_one_track_with_true_speed_and_pass_time(
        truck_scale: Pass) -> None:
    finished, _ = run(truck_scale.frames)
    tracks = one_track_each(finished, seen_vehicles(truck_scale.frames))
    assert len(tracks) >= 4
    crossed = 0
    for vehicle_id, track in tracks.items():
        vehicle = truck_scale.vehicles[vehicle_id]
        t0, t1 = (truck_scale.scene_time_s(t) for t in track.measured_ns[[0, -1]])
        assert track.velocity_mps[0] == pytest.approx(
            truth_mean_speed_mps(vehicle, t0, t1), abs=0.5)
        assert track.direction == vehicle.direction
        assert track.length_m == pytest.approx(vehicle.shape.length_m, abs=0.5)
        if not track.pass_time_extrapolated:
            crossed += 1
            assert truck_scale.scene_time_s(track.pass_time_ns) == pytest.approx(
                truth_pass_time_s(vehicle), abs=0.1)
    assert crossed >= 3


def test_tracks_of_a_single_lane_scenario_score_high_mota_and_idf1(truck_scale: Pass) -> None:
    from lidar_fhwa.eval.metrics import MotFrame, mot_metrics

    _, outputs = run(truck_scale.frames)
    frames = []
    for frame, output in zip(truck_scale.frames, outputs, strict=True):
        t = truck_scale.scene_time_s(frame.stamp_ns) + 0.05
        ids = list(frame.detections)
        truth = [[float(truck_scale.vehicles[v].trajectory.x_at(t)),
                  truck_scale.vehicles[v].lane_y_m, truck_scale.vehicles[v].shape.length_m,
                  truck_scale.vehicles[v].shape.width_m, 0.0] for v in ids]
        live = [s for s in output.tracks if s.state == TrackState.CONFIRMED]
        frames.append(MotFrame(ids, np.reshape(truth, (-1, 5)), np.zeros((0, 5)),
                               [s.track_id for s in live],
                               np.reshape([[s.box.center_x_m, s.box.center_y_m, s.box.length_m,
                                            s.box.width_m, s.box.heading_rad] for s in live],
                                          (-1, 5))))
    result = mot_metrics(frames)
    assert result.id_switches == 0
    assert result.mota is not None and result.mota >= 0.95
    assert result.idf1 is not None and result.idf1 >= 0.95


def split_cab_and_trailer(detection: Detection, vehicle: Vehicle, t_s: float,
                          ) -> list[Detection]:
    """A long vehicle's points cut 6 m behind its front, with a 1.5 m gap: two clusters."""
    front = float(vehicle.trajectory.x_at(t_s)) + vehicle.direction * vehicle.shape.length_m / 2
    behind = vehicle.direction * (front - detection.points['x'].astype(np.float64))
    pieces = [detection.points[behind < 6.0], detection.points[behind > 7.5]]
    return [Detection(detection.stamp_ns, box_of(p), p) for p in pieces if len(p) >= MIN_POINTS]


def test_a_truck_split_into_cab_and_trailer_clusters_is_one_track(truck_scale: Pass) -> None:
    long = {v for v, vehicle in truck_scale.vehicles.items() if vehicle.shape.length_m > 15}
    assert long
    pieces_per_frame = []
    frames = []
    for frame in truck_scale.frames:
        t = truck_scale.scene_time_s(frame.stamp_ns) + 0.05
        detections: dict[int, Detection] = {}
        for v, d in frame.detections.items():
            pieces = split_cab_and_trailer(d, truck_scale.vehicles[v], t) if v in long else [d]
            pieces_per_frame.append(len(pieces))
            # Pieces go in under keys of their own; vehicles_in() reads the ring tags.
            detections.update({v * 10 + k: p for k, p in enumerate(pieces)})
        frames.append(Frame(frame.stamp_ns, detections))
    assert max(pieces_per_frame) == 2
    finished, _ = run(frames)
    tracks = one_track_each(finished, seen_vehicles(truck_scale.frames))
    for v in long:
        assert tracks[v].length_m == pytest.approx(truck_scale.vehicles[v].shape.length_m, abs=0.5)
        assert tracks[v].hits == sum(v in f.detections for f in truck_scale.frames)


def hidden(frames: Sequence[Frame], vehicle_id: int, gap: range) -> list[Frame]:
    """``frames`` without the vehicle's detection in the frames of ``gap``."""
    return [Frame(f.stamp_ns, {v: d for v, d in f.detections.items()
                               if not (v == vehicle_id and i in gap)})
            for i, f in enumerate(frames)]


@pytest.mark.parametrize('hidden_frames', [5, 10])
def test_a_vehicle_hidden_for_several_frames_keeps_its_id(truck_scale: Pass,
                                                          hidden_frames: int) -> None:
    vehicle_id = 1
    seen = [i for i, f in enumerate(truck_scale.frames) if vehicle_id in f.detections]
    first = next(i for i in seen
                 if -20.0 < truck_scale.frames[i].detections[vehicle_id].box.center_x_m)
    gap = range(first, first + hidden_frames)
    frames = hidden(truck_scale.frames, vehicle_id, gap)
    finished, outputs = run(frames)
    track = one_track_each(finished, seen_vehicles(frames))[vehicle_id]
    assert track.hits == len(seen) - hidden_frames
    during = [s.state for i in gap for s in outputs[i].tracks if s.track_id == track.track_id]
    assert during == [TrackState.LOST] * hidden_frames


def test_a_vehicle_back_after_a_longer_occlusion_in_plain_view_keeps_its_id(
        truck_scale: Pass) -> None:
    config = TrackerConfig(max_missed_frames=5)
    vehicle_id = 1
    seen = [i for i, f in enumerate(truck_scale.frames) if vehicle_id in f.detections]
    gap = range(seen[50], seen[50] + 20)
    frames = hidden(truck_scale.frames, vehicle_id, gap)
    finished, outputs = run(frames, config)
    track = one_track_each(finished, seen_vehicles(frames))[vehicle_id]
    assert track.hits == len(seen) - len(gap)
    states = [s.state for i in gap for s in outputs[i].tracks if s.track_id == track.track_id]
    assert states == [TrackState.LOST] * len(gap)


def test_without_re_identification_a_longer_occlusion_finishes_the_track_and_starts_another(
        truck_scale: Pass) -> None:
    vehicle_id = 1
    seen = [i for i, f in enumerate(truck_scale.frames) if vehicle_id in f.detections]
    gap = range(seen[50], seen[50] + 8)
    frames = hidden(truck_scale.frames, vehicle_id, gap)
    # Without the duplicate-pass rule both tracks are vehicles, the first one lost ...
    config = TrackerConfig(max_missed_frames=5, reid_window_s=0.0, duplicate_pass_s=0.0)
    finished, _ = run(frames, config)
    mine = [t for t in finished if vehicles_in(t).keys() == {vehicle_id}]
    assert len(mine) == 2
    assert mine[0].finish_reason == FinishReason.LOST
    # ... with it (the gap hides the pass), the first is a piece of the track that went on
    # past x = 0 where the first's pass lay: the vehicle is counted once.
    tracker = Tracker(TrackerConfig(max_missed_frames=5, reid_window_s=0.0))
    finished = [v for f in frames
                for v in tracker.update(f.stamp_ns, list(f.detections.values())).finished]
    finished += tracker.finish_all()
    assert len([t for t in finished if vehicles_in(t).keys() == {vehicle_id}]) == 1
    assert tracker.fragments_dropped >= 1


# --- two vehicles close together --------------------------------------------------------------

def cars_abreast() -> Pass:
    """Two sedans side by side at 15 m/s, in lanes 3.5 m apart."""
    rng = np.random.default_rng(3)
    cars = [Vehicle.constant_speed(0, draw_vehicle('sedan', rng), lane_y_m=5.5, x0_m=-45.0,
                                   speed_mps=15.0),
            Vehicle.constant_speed(1, draw_vehicle('sedan', rng), lane_y_m=9.0, x0_m=-44.5,
                                   speed_mps=15.0)]
    return ray_cast_pass(cars, 60)


def test_two_cars_side_by_side_in_adjacent_lanes_are_two_tracks() -> None:
    scene = cars_abreast()
    finished, _ = run(scene.frames)
    tracks = one_track_each(finished, [0, 1])
    for v, car in scene.vehicles.items():
        assert tracks[v].lateral_offset_m == pytest.approx(car.lane_y_m, abs=1.0)
        assert tracks[v].speed_mps == pytest.approx(15.0, abs=0.5)


def test_a_car_tailgating_a_truck_is_two_tracks() -> None:
    rng = np.random.default_rng(4)
    truck, car = draw_class(9, rng), draw_vehicle('sedan', rng)
    gap_m = 6.0  # 0.4 s behind at 15 m/s
    car_x0 = -40.0 - truck.length_m / 2 - gap_m - car.length_m / 2
    vehicles = [Vehicle.constant_speed(0, truck, lane_y_m=5.5, x0_m=-40.0, speed_mps=15.0),
                Vehicle.constant_speed(1, car, lane_y_m=5.5, x0_m=car_x0, speed_mps=15.0)]
    scene = ray_cast_pass(vehicles, 65)
    finished, _ = run(scene.frames)
    tracks = one_track_each(finished, [0, 1])
    assert tracks[0].length_m == pytest.approx(truck.length_m, abs=0.5)
    assert tracks[1].length_m == pytest.approx(car.length_m, abs=0.5)


def test_a_standing_queue_the_clustering_joins_into_one_cluster_stays_two_tracks() -> None:
    def points(v: int, lo: float, hi: float) -> npt.NDArray[np.void]:
        p = np.zeros(40, dtype=POINT_DTYPE)
        p['x'], p['y'], p['z'], p['ring'] = np.linspace(lo, hi, 40), 4.6, 1.0, v
        return p

    frames = []
    for i in range(80):
        stamp = SIM_START_NS + i * 100_000_000
        truck, car = points(0, 0.0, 10.0), points(1, -6.5, -2.0)  # 2 m apart, standing
        parts = [np.concatenate([truck, car])] if 30 <= i < 50 else [truck, car]
        frames.append(Frame(stamp, {k: Detection(stamp, box_of(p), p)
                                    for k, p in enumerate(parts)}))
    finished, _ = run(frames)
    tracks = one_track_each(finished, [0, 1])
    assert tracks[0].length_m == pytest.approx(10.0, abs=0.3)
    assert tracks[1].hits == 80


def test_cars_abreast_that_the_clustering_joins_for_a_while_stay_two_tracks() -> None:
    scene = cars_abreast()
    frames = []
    for i, frame in enumerate(scene.frames):
        if 25 <= i < 35 and len(frame.detections) == 2:
            joined = np.concatenate([d.points for d in frame.detections.values()])
            frame = Frame(frame.stamp_ns, {0: Detection(frame.stamp_ns, box_of(joined), joined)})
        frames.append(frame)
    finished, _ = run(frames)
    tracks = one_track_each(finished, [0, 1])
    for v, car in scene.vehicles.items():
        assert tracks[v].lateral_offset_m == pytest.approx(car.lane_y_m, abs=1.0)
        assert tracks[v].speed_mps == pytest.approx(15.0, abs=0.5)


# --- hard single cases ------------------------------------------------------------------------

def test_a_vehicle_entering_at_the_edge_of_range_is_confirmed_and_counted() -> None:
    car = draw_vehicle('sedan', np.random.default_rng(5))
    scene = ray_cast_pass([Vehicle.constant_speed(0, car, lane_y_m=5.5, x0_m=-75.0,
                                                  speed_mps=20.0)], 30)
    first = next(i for i, f in enumerate(scene.frames) if f.detections)
    assert scene.frames[first].detections[0].box.length_m < car.length_m - 0.5  # partial
    finished, outputs = run(scene.frames)
    (track,) = one_track_each(finished, [0]).values()
    confirmed = next(i for i, o in enumerate(outputs)
                     if any(s.state == TrackState.CONFIRMED for s in o.tracks))
    assert confirmed <= first + TrackerConfig().min_hits
    assert track.speed_mps == pytest.approx(20.0, abs=0.5)
    assert track.pass_time_extrapolated  # stopped watching at x = -15 m
    assert (track.pass_time_ns - SIM_START_NS) * 1e-9 == pytest.approx(75.0 / 20.0, abs=0.1)


def synthetic_pass(trajectory: Trajectory, duration_s: float, *, length_m: float = 20.0,
                   lane_y_m: float = 5.5, seed: int = 0,
                   visible: Callable[[float, float], tuple[float, float]] | None = None,
                   ) -> list[Frame]:
    """Boxes from the trajectory, the far end cut beyond 45 m, a few points each (cheap)."""
    rng = np.random.default_rng(seed)
    frames = []
    for i in range(round(duration_s / PERIOD_S)):
        stamp, t = SIM_START_NS + i * 100_000_000, i * PERIOD_S + 0.05
        x = float(trajectory.x_at(t))
        lo, hi = max(x - length_m / 2, -45.0), min(x + length_m / 2, 45.0)
        if visible is not None:
            lo, hi = visible(lo, hi)
        detections = {}
        if hi - lo > 0.5:
            lo, hi = lo + rng.normal(0, 0.03), hi + rng.normal(0, 0.03)
            points = np.zeros(20, dtype=POINT_DTYPE)
            points['x'] = rng.uniform(lo, hi, 20)
            points['y'] = lane_y_m - 1.2 + rng.uniform(0, 0.3, 20)
            points['z'] = rng.uniform(0.3, 4.0, 20)
            points['time'] = 0.05
            box = OrientedBox((lo + hi) / 2, lane_y_m - 1.0, hi - lo, 0.3, 0.0, 0.3, 4.0)
            detections[0] = Detection(stamp, box, points)
        frames.append(Frame(stamp, detections))
    return frames


def stop_and_go(stand_s: float) -> Trajectory:
    """10 m/s, braking at 1.5 m/s^2 to stand at x = 5 m for ``stand_s``, then away at 1 m/s^2."""
    t = np.arange(0.0, 40.0 + stand_s, 0.1)
    brake_at, start_at = 3.0, 3.0 + 10.0 / 1.5 + stand_s
    speed = np.where(t < brake_at, 10.0, np.clip(10.0 - 1.5 * (t - brake_at), 0.0, None))
    speed = np.where(t >= start_at, np.clip(t - start_at, 0.0, 15.0), speed)
    x = np.concatenate([[0.0], np.cumsum((speed[1:] + speed[:-1]) / 2 * 0.1)])
    stop_x = x[np.searchsorted(t, start_at) - 1]
    return Trajectory(t, x - stop_x + 5.0)


def test_a_truck_that_stops_for_a_minute_stays_one_live_track_and_restarts() -> None:
    trajectory = stop_and_go(stand_s=60.0)
    duration_s = float(trajectory.time_s[-1])
    frames = synthetic_pass(trajectory, duration_s)
    finished, outputs = run(frames)
    (track,) = finished
    detected = [i for i, f in enumerate(frames) if f.detections]
    assert track.hits == len(detected)
    states = {s.state for i in detected[3:] for s in outputs[i].tracks}
    assert states == {TrackState.CONFIRMED}
    # Finished only after it drove out of view, not while standing.
    assert track.finish_reason == FinishReason.LOST
    assert all(not o.finished for o in outputs[:detected[-1] + 1])
    t0, t1 = ((t - SIM_START_NS) * 1e-9 for t in track.measured_ns[[0, -1]])
    x0, x1 = trajectory.x_at(np.array([t0, t1]))
    assert track.velocity_mps[0] == pytest.approx((x1 - x0) / (t1 - t0), abs=0.5)
    assert track.centres_m[-1, 0] > 30.0


def test_a_standing_trucks_observation_carries_the_points_of_spread_frames_and_every_box(
        ) -> None:
    trajectory = stop_and_go(stand_s=20.0)
    (track,) = run(synthetic_pass(trajectory, float(trajectory.time_s[-1])))[0]
    thinned = track.with_clouds_thinned(15)
    counts = np.array([d.point_count for d in thinned.detections])
    carried = np.flatnonzero(counts)
    assert track.hits > 200 and len(carried) == 15
    # Spread over the pass, first and last frame included, each carried whole.
    assert carried[0] == 0 and carried[-1] == track.hits - 1
    assert np.diff(carried).max() - np.diff(carried).min() <= 1
    assert all(thinned.detections[k].points is track.detections[k].points for k in carried)
    # What the report and the reconstruction's motion use is all still there.
    assert [d.box for d in thinned.detections] == [d.box for d in track.detections]
    assert [d.stamp_ns for d in thinned.detections] == [d.stamp_ns for d in track.detections]
    assert np.array_equal(thinned.centres_m, track.centres_m)
    assert thinned.pass_time_ns == track.pass_time_ns
    assert thinned.speed_at_pass_mps() == track.speed_at_pass_mps()
    assert track.with_clouds_thinned(track.hits) is track
    with pytest.raises(CoreError, match='max_frames'):
        track.with_clouds_thinned(0)


def test_the_speed_at_the_pass_is_the_spot_speed_of_a_braking_truck_not_its_mean() -> None:
    # Braking from 10 m/s through x = 0 to stand at x = 5 m for 20 s, then away.
    trajectory = stop_and_go(stand_s=20.0)
    frames = synthetic_pass(trajectory, float(trajectory.time_s[-1]))
    (track,) = run(frames)[0]
    t_pass = (track.pass_time_ns - SIM_START_NS) * 1e-9
    true_speed = float(trajectory.speed_at(t_pass))
    assert track.speed_at_pass_mps() == pytest.approx(true_speed, abs=0.5)
    assert abs(track.speed_mps - true_speed) > 1.0  # the mean over the stop is off by more


def test_a_truck_pulling_away_from_a_stop_past_the_views_edge_is_placed_by_its_rear() -> None:
    # As at the inspection station (config/station_tracking.yaml: centres carried on): a 17 m
    # truck stands in the sensors' view (x from -11 to +11.3 m), then pulls away at 1 m/s^2;
    # its front end is cut by the view's edge while its rear follows it out. One line through
    # the whole frames' ends, the roadside's way, put it 16 m behind.
    t = np.arange(0.0, 40.0, 0.1)
    x = np.where(t < 10.0, 0.0, 0.5 * 1.0 * np.clip(t - 10.0, 0.0, None) ** 2) - 0.5
    trajectory = Trajectory(t, x)
    frames = synthetic_pass(trajectory, 22.0, length_m=17.0,
                            visible=lambda lo, hi: (max(lo, -11.0), min(hi, 11.3)))
    (track,) = run(frames, TrackerConfig(carry_centres=True))[0]
    measured_s = (track.measured_ns - SIM_START_NS) * 1e-9
    error = track.centres_m[:, 0] - trajectory.x_at(measured_s)
    leaving = measured_s > 12.0
    assert leaving.sum() > 30
    assert np.abs(error[leaving]).max() < 0.3


def test_a_box_truck_keeps_its_length_past_clutter_on_the_far_kerb_at_the_station() -> None:
    # The station's sensors stand beside the lane (y = -3 m), its origin on the lane's centre
    # line. With the sensor placed at the origin, inside the truck's box, both sides of the
    # truck looked near and the clutter on the far kerb, 3.5 m ahead of it, joined it as a
    # piece: the 8.81 m box truck grew to 17.1 m, its pass 1.5 s early, and its last
    # frames became a vehicle of their own.
    fixture = np.load(FIXTURES / 'station_kerb_clutter_objects.npz')
    starts = np.concatenate([[0], np.cumsum(fixture['counts'])])
    frames = [Frame(int(stamp), {}) for stamp in fixture['stamps_ns']]
    for row, (k, box) in enumerate(zip(fixture['frame_of'], fixture['boxes'], strict=True)):
        frames[k].detections[row] = Detection(
            frames[k].stamp_ns, OrientedBox(*(float(v) for v in box)),
            fixture['points'][starts[row]:starts[row + 1]])
    station = yaml.safe_load((ROOT / 'config' / 'station_tracking.yaml').read_text())
    settings = station['/**']['ros__parameters']
    config = TrackerConfig(roi_y_m=tuple(settings['roi_y_m']),
                           sensor_xy_m=tuple(settings['sensor_xy_m']),
                           carry_centres=settings['carry_centres'])
    (truck,) = run(frames, config)[0]
    assert truck.length_m == pytest.approx(9.5, abs=0.3)  # 8.81 m, its mirrors and noise
    assert truck.pass_time_ns * 1e-9 == pytest.approx(1780315217.73, abs=0.1)  # truth


def test_the_far_end_of_a_long_vehicle_coming_into_view_does_not_slow_its_track() -> None:
    trajectory = Trajectory.constant_speed(-60.0, 12.0)
    # The near (front) end is seen from 45 m; the rear only as it comes nearer.
    finished, outputs = run(synthetic_pass(trajectory, 8.0))
    (track,) = finished
    assert track.speed_mps == pytest.approx(12.0, abs=0.3)
    velocities = [s.velocity_mps[0] for o in outputs[10:40] for s in o.tracks]
    assert np.min(velocities) > 10.0


def test_a_truck_seen_past_a_slower_nearer_car_keeps_its_speed() -> None:
    # The car's shadow slides along the truck's side at the car's pace: a centre placed
    # from the shadow's edge would move at neither vehicle's speed.
    rng = np.random.default_rng(8)
    vehicles = [Vehicle.constant_speed(0, draw_vehicle('sedan', rng), lane_y_m=5.5,
                                       x0_m=-12.0, speed_mps=8.0),
                Vehicle.constant_speed(1, draw_class(9, rng), lane_y_m=9.0, x0_m=-45.0,
                                       speed_mps=15.0)]
    scene = ray_cast_pass(vehicles, 70)
    finished, _ = run(scene.frames)
    truck = one_track_each(finished, [0, 1])[1]
    assert truck.speed_at_pass_mps() == pytest.approx(15.0, abs=0.3)
    assert truck.speed_mps == pytest.approx(15.0, abs=0.3)


def test_an_empty_road_produces_nothing() -> None:
    tracker = Tracker()
    outputs = [tracker.update(SIM_START_NS + i * 100_000_000, []) for i in range(100)]
    assert all(not o.tracks and not o.finished for o in outputs)
    assert tracker.finish_all() == ()


# --- stream handling --------------------------------------------------------------------------

def frames_of(lanes: dict[int, tuple[float, int, int]], frames: int) -> list[Frame]:
    """Cars at 15 m/s: vehicle id -> (lane y, first frame, last frame), 20 points each."""
    out = []
    for i in range(frames):
        stamp = SIM_START_NS + i * 100_000_000
        detections = {}
        for v, (y, first, last) in lanes.items():
            if first <= i <= last:
                x = -30.0 + 1.5 * i
                points = np.zeros(20, dtype=POINT_DTYPE)
                points['x'] = np.linspace(x - 2.3, x + 2.3, 20)
                points['y'], points['ring'] = y, v
                detections[v] = Detection(stamp, OrientedBox(x, y, 4.6, 1.8, 0.0, 0.0, 1.5),
                                          points)
        out.append(Frame(stamp, detections))
    return out


def test_finish_all_flushes_live_confirmed_tracks_and_drops_tentative_ones() -> None:
    tracker = Tracker()
    frames = frames_of({0: (5.5, 0, 24), 1: (9.0, 23, 24)}, 25)  # 0 crosses x = 0 at 20
    for f in frames:
        assert not tracker.update(f.stamp_ns, list(f.detections.values())).finished
    (track,) = tracker.finish_all()
    assert vehicles_in(track).keys() == {0}
    assert track.finish_reason == FinishReason.END_OF_STREAM
    assert track.hits == 25 and not track.pass_time_extrapolated
    assert not tracker.update(frames[-1].stamp_ns + 100_000_000, []).tracks


def test_a_short_track_that_never_crossed_the_line_is_a_dropped_fragment() -> None:
    # 6 frames far up the road (a piece glimpsed between nearer vehicles), then gone.
    tracker = Tracker()
    outputs = [tracker.update(f.stamp_ns, list(f.detections.values()))
               for f in frames_of({0: (5.5, 0, 5)}, 60)]
    assert [v for o in outputs for v in o.finished] == [] and tracker.finish_all() == ()
    assert tracker.fragments_dropped == 1
    # Seen long enough, the same track is a vehicle with an extrapolated pass.
    tracker = Tracker(TrackerConfig(min_hits_without_pass=6))
    outputs = [tracker.update(f.stamp_ns, list(f.detections.values()))
               for f in frames_of({0: (5.5, 0, 5)}, 60)]
    (vehicle,) = [v for o in outputs for v in o.finished]
    assert vehicle.pass_time_extrapolated and tracker.fragments_dropped == 0


@pytest.mark.parametrize('duplicate_pass_s', [1.5, 0.0])
def test_a_far_lane_piece_whose_pass_another_track_saw_is_not_counted_twice(
        duplicate_pass_s: float) -> None:
    # A far-lane vehicle glimpsed up the road as a piece 1.3 m out (its roof over nearer
    # traffic), lost, and tracked across x = 0 by a track of its own that did not take the
    # piece's id (re-identification off, as where its predicted box misses).
    config = TrackerConfig(duplicate_pass_s=duplicate_pass_s, max_missed_frames=3,
                           reid_window_s=0.0)
    tracker = Tracker(config)
    outputs = [tracker.update(f.stamp_ns, list(f.detections.values()))
               for f in frames_of({0: (10.9, 0, 9), 1: (9.6, 15, 45)}, 80)]
    finished = [v for o in outputs for v in o.finished] + list(tracker.finish_all())
    if duplicate_pass_s:
        (vehicle,) = finished
        assert vehicles_in(vehicle).keys() == {1} and not vehicle.pass_time_extrapolated
        assert tracker.fragments_dropped == 1
    else:  # without the rule the piece is a second vehicle, its pass extrapolated
        assert sorted(v.pass_time_extrapolated for v in finished) == [False, True]


def test_a_track_seen_in_fewer_frames_than_min_hits_is_never_a_vehicle() -> None:
    finished, outputs = run(frames_of({0: (5.5, 3, 4)}, 30))
    assert finished == []
    assert {s.state for o in outputs for s in o.tracks} == {TrackState.TENTATIVE}


def test_repeated_or_decreasing_stamps_are_an_error() -> None:
    tracker = Tracker()
    tracker.update(SIM_START_NS, [])
    with pytest.raises(CoreError, match='not after the previous frame'):
        tracker.update(SIM_START_NS, [])
    with pytest.raises(CoreError, match='not after the previous frame'):
        tracker.update(SIM_START_NS - 1, [])
    (frame,) = frames_of({0: (5.5, 0, 0)}, 1)
    with pytest.raises(CoreError, match='carry other stamps'):
        tracker.update(SIM_START_NS + 100_000_000, list(frame.detections.values()))


def test_dt_comes_from_the_stamps_not_an_assumed_period() -> None:
    every_other = frames_of({0: (5.5, 0, 40)}, 41)[::2]  # 5 Hz: 3 m a frame, still 15 m/s
    finished, outputs = run(every_other)
    (track,) = finished
    assert track.speed_mps == pytest.approx(15.0, abs=0.05)
    assert outputs[-1].tracks[0].velocity_mps[0] == pytest.approx(15.0, abs=0.2)


def test_a_track_that_leaves_the_region_of_interest_is_finished() -> None:
    config = TrackerConfig(roi_x_m=(-40.0, 0.0))
    finished, outputs = run(frames_of({0: (5.5, 0, 40)}, 41), config)
    (track,) = finished
    assert track.finish_reason == FinishReason.LEFT_ROI
    assert track.centres_m[-1, 0] <= 0.0
    assert any(s.state == TrackState.FINISHED for o in outputs for s in o.tracks)


def test_tracker_config_rejects_bad_values_naming_the_field() -> None:
    with pytest.raises(ConfigError, match='min_hits'):
        TrackerConfig(min_hits=0)
    with pytest.raises(ConfigError, match='gate_along_m'):
        TrackerConfig(gate_along_m=-1.0)
    with pytest.raises(ConfigError, match='roi_x_m'):
        TrackerConfig(roi_x_m=(10.0, -10.0))
    with pytest.raises(ConfigError, match='max_width_m'):
        TrackerConfig(max_width_m=0.0)
    with pytest.raises(ConfigError, match='min_hits_without_pass'):
        TrackerConfig(min_hits_without_pass=-1)
    with pytest.raises(ConfigError, match='reid_window_s'):
        TrackerConfig(reid_window_s=float('nan'))


def test_join_detections_spans_every_piece_and_keeps_all_points() -> None:
    (frame,) = frames_of({0: (5.5, 0, 0), 1: (5.5, 0, 0)}, 1)
    a = frame.detections[0]
    b = Detection(a.stamp_ns, OrientedBox(a.box.center_x_m - 7.0, 5.6, 6.0, 2.0, 0.0, 0.2, 3.5),
                  a.points[:5])
    joined = join_detections([a, b])
    assert joined.box.length_m == pytest.approx(4.6 / 2 + 7.0 + 3.0)
    assert joined.box.z_max_m == 3.5
    assert joined.point_count == a.point_count + 5
    with pytest.raises(CoreError, match='one frame'):
        join_detections([a, Detection(a.stamp_ns + 1, b.box, b.points)])


def test_track_states_are_numbered_as_the_track_message() -> None:
    assert [s.value for s in TrackState] == [0, 1, 2, 3]
    assert [s.name for s in TrackState] == ['TENTATIVE', 'CONFIRMED', 'LOST', 'FINISHED']
