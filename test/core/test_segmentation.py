"""One frame from points to detections, then tracks: the segmentation and tracking cores
together on simulated VLP-32C frames of the truck-scale site, as the nodes run them, and on
the merged frames of the two-HAP inspection station."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pytest

from lidar_fhwa.core.background import BackgroundConfig
from lidar_fhwa.core.errors import ConfigError, CoreError
from lidar_fhwa.core.ingest import FrameMerger, points_to_road_in_place
from lidar_fhwa.core.segmentation import Segmentation, SegmentationConfig, Segmenter
from lidar_fhwa.core.tracking import Tracker
from lidar_fhwa.io.frame import to_point_frame
from lidar_fhwa.sim.backgrounds import roadside_background, single_lane_layout
from lidar_fhwa.sim.frames import simulate_frame
from lidar_fhwa.sim.library import draw_class
from lidar_fhwa.sim.scenario import load_scenario
from lidar_fhwa.sim.scene import RoadScene
from lidar_fhwa.sim.sensors import MountingPose, make_lidar
from lidar_fhwa.sim.simulate import SIM_START_NS, ScenarioRun
from lidar_fhwa.sim.vehicles import Vehicle

PERIOD_S = 0.1


@dataclass(frozen=True)
class RoadFrame:
    """A simulated sweep in the road frame, with each point's true vehicle id."""

    stamp_ns: int
    points: npt.NDArray[np.void]
    label: npt.NDArray[np.int32]


@pytest.fixture(scope='module')
def car_pass() -> tuple[list[RoadFrame], npt.NDArray[np.float64]]:
    """4 s of a car at 12 m/s past the sensor, from a road with a rich roadside."""
    layout = single_lane_layout()
    car = layout.on_ground(Vehicle.constant_speed(
        0, draw_class(2, np.random.default_rng(1)), lane_y_m=layout.lane_centers_y_m[0],
        x0_m=-30.0, speed_mps=12.0))
    scene = RoadScene(roadside_background(layout), [car])
    lidar, mount = make_lidar('VLP-32C', start_azimuth_deg=-90.0), MountingPose(height_m=2.0)
    T = mount.T_road_sensor()
    frames = []
    for i in range(40):
        sim = simulate_frame(lidar, mount, scene, sweep_index=i, sweep_start_s=i * PERIOD_S,
                             stamp_ns=SIM_START_NS + i * 100_000_000,
                             rng=np.random.default_rng(i))
        points, _ = to_point_frame(sim.frame.points)
        keep = np.isfinite(sim.frame.points['x'])
        xyz = np.stack([points[k].astype(np.float64) for k in 'xyz'], axis=1)
        xyz = xyz @ T[:3, :3].T + T[:3, 3]
        points['x'], points['y'], points['z'] = xyz.T
        frames.append(RoadFrame(sim.frame.stamp_ns, points, sim.label[keep]))
    return frames, T


def segment_all(frames: list[RoadFrame], T: npt.NDArray[np.float64],
                config: SegmentationConfig | None = None) -> list[Segmentation]:
    segmenter = Segmenter(config)
    return [segmenter.segment(f.stamp_ns, f.points, T_road_sensor=T) for f in frames]


def test_no_detection_while_the_background_learns_its_first_frames(car_pass) -> None:
    frames, T = car_pass
    results = segment_all(frames, T, SegmentationConfig(warmup_frames=10))
    assert [r.warming_up for r in results[:10]] == [True] * 10
    assert all(not r.detections for r in results[:10])
    assert not any(r.warming_up for r in results[10:])
    # The car is in view throughout, so it is found once the model has learned.
    assert sum(bool(r.detections) for r in results[10:]) >= 25


def test_without_a_warm_up_the_unlearned_site_comes_out_as_objects(car_pass) -> None:
    frames, T = car_pass
    first = segment_all(frames[:1], T, SegmentationConfig(warmup_frames=0))[0]
    car_points = frames[0].label == 0
    clutter = [d for d in first.detections
               if not car_points[np.isin(frames[0].points['x'], d.points['x'])].any()]
    assert clutter, 'an empty model should make the roadside foreground'


def test_the_car_is_one_detection_holding_its_points(car_pass) -> None:
    frames, T = car_pass
    results = segment_all(frames, T)
    for frame, result in zip(frames[15:], results[15:], strict=True):
        car = frame.points[frame.label == 0]
        if len(car) < 100:
            continue
        assert len(result.detections) == 1
        detected = result.detections[0].points
        # The car's returns, not the ground under it or the roadside beside it.
        assert np.isin(detected['x'], car['x']).mean() >= 0.95
        assert np.isin(car['x'], detected['x']).mean() >= 0.9


def test_a_frame_of_only_nans_is_empty_and_the_track_goes_on(car_pass) -> None:
    frames, T = car_pass
    segmenter, tracker = Segmenter(), Tracker()
    nan_at = 25
    finished = []
    for i, frame in enumerate(frames):
        points = frame.points
        if i == nan_at:
            raw = frame.points.copy()
            raw['x'] = raw['y'] = raw['z'] = np.nan
            points, dropped = to_point_frame(raw)
            assert (len(points), dropped) == (0, len(raw))
        result = segmenter.segment(frame.stamp_ns, points, T_road_sensor=T)
        if i == nan_at:
            assert result.detections == () and result.foreground_points == 0
        finished += tracker.update(frame.stamp_ns, result.detections).finished
    finished += tracker.finish_all()
    assert len(finished) == 1
    assert finished[0].hits >= len(frames) - segmenter.config.warmup_frames - 5
    assert finished[0].speed_mps == pytest.approx(12.0, abs=0.3)


def test_segmentation_config_rejects_a_bad_warm_up() -> None:
    for bad in (-1, 1.5, True):
        with pytest.raises(ConfigError, match='warmup_frames'):
            SegmentationConfig(warmup_frames=bad)


# -- a merged frame of the two-HAP inspection station -----------------------------------------


def test_each_sensor_of_a_merged_frame_meets_its_own_background() -> None:
    """On the upper sensor's scan surface alone, the lower sensor's view of a truck's wheels
    and underside fell below the lowest elevation band and was binned into it. That band then
    held every elevation below it, had learnt a vehicle from an earlier pass, and took
    30-50 % of the next truck's points for background."""
    run = ScenarioRun(load_scenario('inspection_station'), seed=1, duration_s=40.0)
    T = np.stack([sensor.mount.T_road_sensor() for sensor in run.scenario.sensors])
    segmenter = Segmenter(SegmentationConfig(background=BackgroundConfig.for_sensor('HAP')))
    share = []
    for index in range(220):  # the second truck passes from frame 170
        step = run.step(index)
        merger = FrameMerger(sensors=2, window_s=0.05)
        for sensor, sim in enumerate(step.frames):
            points = sim.frame.points.copy()
            points_to_road_in_place(points, T[sensor])
            merged = merger.add(sensor, step.stamp_ns, points)
        result = segmenter.segment(merged.stamp_ns, merged.points, T_road_sensor=T,
                                   sensor=merged.sensor)
        truck = sum(np.count_nonzero(sim.label >= 0) for sim in step.frames)
        if truck > 20_000:
            share.append(sum(len(d.points) for d in result.detections) / truck)
    assert len(share) >= 10 and min(share) > 0.97, np.round(share, 2)


def test_sensor_indices_that_name_no_pose_are_refused(car_pass) -> None:
    frames, T = car_pass
    frame = frames[0]
    with pytest.raises(CoreError, match='sensor indices'):
        Segmenter().segment(frame.stamp_ns, frame.points, T_road_sensor=T,
                            sensor=np.ones(len(frame.points), np.uint8))


def test_a_cloud_that_does_not_say_its_sensor_meets_the_first_sensors_background(
        car_pass) -> None:
    frames, T = car_pass
    other = T.copy()
    other[:3, 3] += 5.0
    alone, first = Segmenter(), Segmenter()
    for frame in frames[:12]:
        expected = alone.segment(frame.stamp_ns, frame.points, T_road_sensor=T)
        result = first.segment(frame.stamp_ns, frame.points, T_road_sensor=np.stack([T, other]))
    assert result.foreground_points == expected.foreground_points
    assert len(first.backgrounds) == 1
