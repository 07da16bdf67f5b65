"""The background model, measured against the simulator's ground-truth point labels."""

from __future__ import annotations

import copy
import dataclasses
import time
from collections.abc import Callable

import numpy as np
import pytest

from lidar_fhwa.core.background import BackgroundConfig, BackgroundModel
from lidar_fhwa.core.errors import ConfigError, CoreError
from lidar_fhwa.io.frame import POINT_DTYPE
from lidar_fhwa.sim.backgrounds import roadside_background, single_lane_layout
from lidar_fhwa.sim.frames import NOISE_LABEL, SimulatedFrame, simulate_frame
from lidar_fhwa.sim.library import draw_class
from lidar_fhwa.sim.scenario import load_scenario
from lidar_fhwa.sim.scene import BACKGROUND_LABEL, RoadScene
from lidar_fhwa.sim.sensors import MountingPose, make_lidar
from lidar_fhwa.sim.simulate import SIM_START_NS, ScenarioRun
from lidar_fhwa.sim.vehicles import Trajectory, Vehicle

LEARN_FRAMES = 40
"""Frames learned at the start of a run, one second apart."""
TEST_FRAMES = 30


@dataclasses.dataclass
class Score:
    """Point counts over the frames tested, by ground-truth label."""

    vehicle: int = 0
    vehicle_kept: int = 0
    background: int = 0
    background_kept: int = 0
    noise: int = 0
    noise_kept: int = 0
    seconds: float = 0.0
    frames: int = 0

    def add(self, label: np.ndarray, mask: np.ndarray) -> None:
        for name, points in (('vehicle', label >= 0), ('background', label == BACKGROUND_LABEL),
                             ('noise', label == NOISE_LABEL)):
            setattr(self, name, getattr(self, name) + int(points.sum()))
            setattr(self, f'{name}_kept', getattr(self, f'{name}_kept') + int(mask[points].sum()))

    @property
    def vehicle_kept_share(self) -> float:
        return self.vehicle_kept / max(self.vehicle, 1)

    @property
    def background_removed_share(self) -> float:
        return 1.0 - self.background_kept / max(self.background, 1)

    @property
    def noise_kept_share(self) -> float:
        return self.noise_kept / max(self.noise, 1)

    def report(self, name: str) -> str:
        return (f'{name}: vehicle points kept {100 * self.vehicle_kept_share:.2f} % of '
                f'{self.vehicle}, background removed {100 * self.background_removed_share:.3f} '
                f'% of {self.background}, noise kept {100 * self.noise_kept_share:.1f} % of '
                f'{self.noise}, {1e3 * self.seconds / max(self.frames, 1):.1f} ms a frame')


def score_run(run: ScenarioRun, config: BackgroundConfig, *, sensor: int = 0,
              learn: list[int], test: list[int]) -> Score:
    """Learn frames ``learn``, then subtract frames ``test``, freezing the cells of the
    vehicles (the tracker's live tracks, here from the ground truth)."""
    model = BackgroundModel(config)
    for index in learn:
        frame = run.step(index).frames[sensor].frame
        model.update(frame.points, stamp_ns=frame.stamp_ns)
    score = Score()
    for index in test:
        sim = run.step(index).frames[sensor]
        start = time.perf_counter()
        mask = model.subtract(sim.frame.points, stamp_ns=sim.frame.stamp_ns,
                              frozen=sim.label >= 0)
        score.seconds += time.perf_counter() - start
        score.frames += 1
        score.add(sim.label, mask)
    return score


def vlp_run(name: str, **weather: float) -> ScenarioRun:
    scenario = load_scenario(name)
    if weather:
        scenario = dataclasses.replace(scenario, weather=weather)
    return ScenarioRun(scenario, seed=0, duration_s=120.0)


def first_then_busy(period: int = 10) -> tuple[list[int], list[int]]:
    """Learn the first 40 s a frame a second; test 30 frames of the minute after, 0.5 s apart."""
    learn = list(range(0, LEARN_FRAMES * period, period))
    return learn, list(range(learn[-1] + 1, learn[-1] + 1 + 5 * TEST_FRAMES, 5))


@pytest.mark.parametrize('name', ['single_lane_truck_scale', 'multi_lane_both_ways',
                                  'stop_and_go'])
def test_background_subtraction_keeps_vehicles_and_removes_the_static_background(
        name: str) -> None:
    learn, test = first_then_busy()
    score = score_run(vlp_run(name), BackgroundConfig.for_sensor('VLP-32C'),
                      learn=learn, test=test)
    print(score.report(name))
    assert score.vehicle > 10_000
    assert score.vehicle_kept_share >= 0.95
    assert score.background_removed_share >= 0.99


def test_a_slow_truck_through_every_learning_frame_turns_foreground_once_it_has_gone() -> None:
    # The first 5 s at 10 Hz: a long truck crawls past; it is not backed by what is behind
    # it, so when the cells have seen the background it is foreground again.
    run = vlp_run('single_lane_truck_scale')
    learn = list(range(50))
    score = score_run(run, BackgroundConfig(), learn=learn, test=list(range(100, 250, 5)))
    print(score.report('learnt from 50 consecutive frames'))
    assert score.vehicle_kept_share >= 0.95
    assert score.background_removed_share >= 0.99


def test_rain_and_dust_echoes_are_mostly_not_foreground() -> None:
    learn, test = first_then_busy()
    run = vlp_run('single_lane_truck_scale', spurious_return_rate=0.02)
    score = score_run(run, BackgroundConfig(), learn=learn, test=test)
    print(score.report('single lane, 2 % dust echoes'))
    assert score.noise > 10_000
    assert score.noise_kept_share <= 0.10
    assert score.vehicle_kept_share >= 0.95
    assert score.background_removed_share >= 0.99
    without = score_run(run, BackgroundConfig(min_neighbours=0), learn=learn, test=test[:5])
    assert without.noise_kept_share >= 0.9  # the neighbour test is what removes them


@pytest.mark.parametrize('sensor', [0, 1], ids=['upper', 'lower'])
def test_a_livox_hap_subtracts_on_elevation_bands(sensor: int) -> None:
    # Its points have ring = line 0..5, a laser and not an elevation; the HAP preset bins by
    # elevation, and learns from ten consecutive frames at a time.
    run = ScenarioRun(load_scenario('inspection_station'), seed=0, duration_s=40.0)
    config = BackgroundConfig.for_sensor('HAP')
    assert config.cells == 'elevation'
    score = score_run(run, config, sensor=sensor, learn=list(range(100)),
                      test=list(range(110, 230, 6)))
    print(score.report(f'inspection station, {("upper", "lower")[sensor]} HAP'))
    assert score.vehicle > 10_000
    assert score.vehicle_kept_share >= 0.95
    assert score.background_removed_share >= 0.99


# -- a vehicle stopped for a minute --------------------------------------------------------


@pytest.fixture(scope='module')
def stopped_truck() -> Callable[[int, bool], SimulatedFrame]:
    """Frames of the truck-scale site, empty or with a truck standing in front of the sensor."""
    layout = single_lane_layout()
    background = roadside_background(layout)
    shape = draw_class(9, np.random.default_rng(4))
    truck = layout.on_ground(Vehicle(0, shape, lane_y_m=layout.lane_centers_y_m[0],
                                     trajectory=Trajectory(np.array([0.0, 1.0]),
                                                           np.array([2.0, 2.0]))))
    scenes = {False: RoadScene(background, []), True: RoadScene(background, [truck])}
    lidar = make_lidar('VLP-32C', start_azimuth_deg=-90.0)
    mount = MountingPose(height_m=2.0)

    def frame(second: int, with_truck: bool) -> SimulatedFrame:
        # One frame a second: the model follows the stamps, so 60 of them are a minute.
        return simulate_frame(lidar, mount, scenes[with_truck], sweep_index=second,
                              sweep_start_s=float(second), stamp_ns=SIM_START_NS + second * 10**9,
                              rng=np.random.default_rng([7, second]))

    return frame


def stand(frame: Callable[[int, bool], SimulatedFrame], *, seconds: int, step_s: int,
          frozen: bool) -> list[float]:
    """Learn the empty site for 30 s, then let the truck stand; its kept share each frame."""
    model = BackgroundModel()
    for second in range(30):
        sim = frame(second, False)
        model.update(sim.frame.points, stamp_ns=sim.frame.stamp_ns)
    kept = []
    for second in range(30, 31 + seconds, step_s):
        sim = frame(second, True)
        truck = sim.label >= 0
        mask = model.subtract(sim.frame.points, stamp_ns=sim.frame.stamp_ns,
                              frozen=truck if frozen else None)
        kept.append(float(mask[truck].mean()))
    return kept


def test_a_truck_stopped_for_a_minute_under_a_live_track_stays_foreground(
        stopped_truck: Callable[[int, bool], SimulatedFrame]) -> None:
    kept = stand(stopped_truck, seconds=60, step_s=1, frozen=True)
    print(f'stopped truck, frozen: kept {100 * kept[0]:.1f} % at first, {100 * min(kept):.1f} '
          f'% at worst, {100 * kept[-1]:.1f} % after 60 s')
    assert min(kept) >= 0.95


def test_a_truck_stopped_for_five_minutes_is_absorbed_only_when_its_cells_are_not_frozen(
        stopped_truck: Callable[[int, bool], SimulatedFrame]) -> None:
    # The check above can fail: unfrozen, the background behind the truck fades below
    # far_weight after adaptation_time_s * ln(1 / far_weight), 2.3 min, and the truck is
    # learnt. Frozen, it is never learnt. (Frames 2 s apart; the model follows the stamps.)
    free = stand(stopped_truck, seconds=300, step_s=2, frozen=False)
    held = stand(stopped_truck, seconds=300, step_s=2, frozen=True)
    print(f'stopped truck, not frozen: kept {100 * free[0]:.1f} % at first, '
          f'{100 * free[30]:.1f} % after 60 s, {100 * free[-1]:.1f} % after 300 s; frozen: '
          f'{100 * min(held):.1f} % at worst')
    assert free[0] >= 0.95
    assert free[30] >= 0.95  # even unfrozen, a minute is not enough to learn it
    assert free[-1] <= 0.2
    assert min(held) >= 0.95


def test_a_new_object_in_the_open_background_is_foreground(
        stopped_truck: Callable[[int, bool], SimulatedFrame]) -> None:
    model = BackgroundModel()
    for second in range(10):
        model.update(stopped_truck(second, False).frame.points)
    sim = stopped_truck(10, True)
    at = model._locate(sim.frame.points)
    truck = sim.label[at.index] >= 0
    is_open = np.isinf(model.far_limit_m[at.cell])
    assert np.isinf(model.far_limit_m).mean() > 0.3  # sky and past the ground's end
    assert (truck & is_open).sum() > 1000  # the truck's upper half stands against the sky
    mask = model.foreground(sim.frame.points)[at.index]
    assert mask[truck & is_open].mean() >= 0.99


# -- persistence, inputs, configuration -----------------------------------------------------


@pytest.fixture(scope='module')
def learnt() -> tuple[BackgroundModel, list[np.ndarray]]:
    run = vlp_run('single_lane_truck_scale')
    frames = [run.step(index).frames[0].frame.points for index in range(0, 200, 10)]
    model = BackgroundModel()
    model.learn(frames[:15])
    return model, frames[15:]


def test_a_saved_model_loads_with_identical_masks_and_goes_on_learning_alike(
        learnt: tuple[BackgroundModel, list[np.ndarray]], tmp_path) -> None:
    model, frames = learnt
    path = tmp_path / 'site.npz'
    model.save(path)
    again = BackgroundModel.load(path)
    assert again.config == model.config
    assert again.frames_learned == model.frames_learned
    for points in frames:
        np.testing.assert_array_equal(again.foreground(points), model.foreground(points))
    first, second = BackgroundModel.load(path), BackgroundModel.load(path)
    for points in frames:
        first.update(points)
        second.update(points)
    np.testing.assert_array_equal(first.foreground(frames[0]), second.foreground(frames[0]))


def test_a_site_of_two_sensors_saves_a_model_for_each_beside_the_first(
        learnt: tuple[BackgroundModel, list[np.ndarray]], tmp_path) -> None:
    model, _ = learnt
    path = tmp_path / 'station.npz'
    BackgroundModel.save_site([model, BackgroundModel()], path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ['station.npz', 'station.sensor1.npz']
    first, second = BackgroundModel.load_site(path)
    assert (first.frames_learned, second.frames_learned) == (model.frames_learned, 0)
    (path.parent / 'station.sensor1.npz').write_text('not a model')
    with pytest.raises(CoreError, match='sensor1'):
        BackgroundModel.load_site(path)


def test_loading_refuses_what_is_not_a_background_model(tmp_path) -> None:
    with pytest.raises(CoreError, match='Cannot read a background model'):
        BackgroundModel.load(tmp_path / 'missing.npz')
    np.savez(tmp_path / 'other.npz', something=np.zeros(3))
    with pytest.raises(CoreError, match='is not a background model'):
        BackgroundModel.load(tmp_path / 'other.npz')
    (tmp_path / 'text.npz').write_text('not a zip')
    with pytest.raises(CoreError, match='Cannot read a background model'):
        BackgroundModel.load(tmp_path / 'text.npz')


def test_a_saved_model_whose_arrays_do_not_fit_its_config_is_refused(tmp_path) -> None:
    model = BackgroundModel(BackgroundConfig(rings=16))
    model.save(tmp_path / 'site.npz')
    with np.load(tmp_path / 'site.npz') as data:
        arrays = dict(data)
    arrays['config'] = np.array('{"rings": 32}')
    np.savez(tmp_path / 'bad.npz', **arrays)
    with pytest.raises(CoreError, match='range_m has shape'):
        BackgroundModel.load(tmp_path / 'bad.npz')


def test_an_empty_frame_gives_an_empty_mask_and_teaches_nothing(
        learnt: tuple[BackgroundModel, list[np.ndarray]]) -> None:
    model, frames = learnt
    empty = np.zeros(0, POINT_DTYPE)
    before = model.weight.copy(), model.frames_learned
    assert model.foreground(empty).shape == (0,)
    assert model.subtract(empty).shape == (0,)
    np.testing.assert_array_equal(model.weight, before[0])
    assert model.frames_learned == before[1]


def test_non_finite_and_blind_zone_points_are_never_foreground() -> None:
    model = BackgroundModel(BackgroundConfig(min_neighbours=0))
    points = np.zeros(4, POINT_DTYPE)
    points['x'] = [np.nan, np.inf, 0.1, 10.0]
    points['ring'] = 5
    assert model.foreground(points).tolist() == [False, False, False, True]
    model.update(points)  # learns the one usable point, does not crash on the others
    assert model.observations.max() == 1
    nan_only = points[:2]
    frames_learned = model.frames_learned
    model.update(nan_only)  # no usable point: no evidence
    assert model.frames_learned == frames_learned


def points_along_x(ring: int, ranges_m: list[float]) -> np.ndarray:
    points = np.zeros(len(ranges_m), POINT_DTYPE)
    points['x'], points['ring'] = ranges_m, ring
    return points


def test_the_rows_learn_in_turns_each_over_its_own_time() -> None:
    model = BackgroundModel(BackgroundConfig(min_neighbours=0))
    assert model.config.row_turns == 2
    frame = np.concatenate([points_along_x(ring, [20.0]) for ring in (4, 5)])
    model.update(frame, stamp_ns=0)
    cells = model._locate(frame).cell
    assert model.observations[cells].tolist() == [1, 0]  # ring 4's turn first
    model.update(frame, stamp_ns=100_000_000)
    assert model.observations[cells].tolist() == [1, 1]
    assert model.foreground(points_along_x(5, [10.0])).tolist() == [True]
    assert model.foreground(points_along_x(5, [20.0])).tolist() == [False]
    assert BackgroundConfig.for_sensor('HAP').row_turns == 1  # one observation a second


def test_what_a_vehicle_hid_as_the_model_started_becomes_and_stays_background() -> None:
    # A vehicle crosses the cell in the first frames, one range a frame: more ranges than
    # slots, each seen once. The wall it hid must get a slot when it shows: else its share
    # is lost, the vehicle's ranges fade below min_weight, and the cell turns open (every
    # return foreground) until one of them has faded out of its slot.
    model = BackgroundModel(BackgroundConfig(min_neighbours=0, row_turns=1))
    for k in range(8):
        model.update(points_along_x(5, [9.4 - 0.6 * k]))
    wall = points_along_x(5, [16.0])
    foreground = []
    for _ in range(40):
        model.update(wall)
        foreground.append(model.foreground(wall).item())
    assert not any(foreground[1:]), foreground
    assert model.foreground(points_along_x(5, [12.0])).tolist() == [True]


def test_a_ring_the_model_does_not_have_is_refused_with_its_value() -> None:
    points = np.zeros(2, POINT_DTYPE)
    points['x'] = 5.0
    points['ring'] = [3, 40]
    with pytest.raises(CoreError, match='ring 40 is out of range for a model of 32 rings'):
        BackgroundModel().foreground(points)


@pytest.mark.parametrize('points', [np.zeros((3, 2), POINT_DTYPE), np.zeros(3, np.float32),
                                    np.zeros(3, [('x', 'f4'), ('y', 'f4'), ('z', 'f4')])])
def test_points_without_the_fields_or_not_one_dimensional_are_refused(points) -> None:
    with pytest.raises(CoreError, match='1-D structured array with fields'):
        BackgroundModel().foreground(points)


def test_elevation_cells_need_no_ring_field() -> None:
    points = np.zeros(3, [('x', 'f4'), ('y', 'f4'), ('z', 'f4')])
    points['x'] = [2.0, 5.0, 8.0]
    model = BackgroundModel(BackgroundConfig.for_sensor('HAP', min_neighbours=0))
    assert model.foreground(points).all()  # nothing learned yet: everything is foreground


def test_points_beyond_the_elevation_bands_warn_that_they_are_not_in_the_sensor_frame(
        ) -> None:
    # A HAP tilted 45 deg down, given in road axes: every point falls below its bands.
    points = np.zeros(100, POINT_DTYPE)
    points['x'], points['z'] = 5.0, -5.0
    model = BackgroundModel(BackgroundConfig.for_sensor('HAP'))
    with pytest.warns(RuntimeWarning, match='100 of 100 points lie beyond the elevation bands'):
        model.foreground(points)


def test_a_frozen_mask_of_the_wrong_shape_or_type_is_refused() -> None:
    points = np.zeros(3, POINT_DTYPE)
    points['x'] = 5.0
    with pytest.raises(CoreError, match=r'frozen must be a \(3,\) bool mask'):
        BackgroundModel().update(points, frozen=np.zeros(2, bool))
    with pytest.raises(CoreError, match='frozen must be'):
        BackgroundModel().subtract(points, frozen=np.zeros(3, np.int64))


@pytest.mark.parametrize(('field', 'value'), [
    ('cells', 'range'), ('rings', 0), ('azimuth_bin_deg', 0.0), ('azimuth_bin_deg', np.nan),
    ('modes', 0), ('far_weight', 1.5), ('backed_weight', 0.0), ('frames_per_observation', 0),
    ('elevation_min_deg', 20.0), ('margin_m', -0.1), ('min_neighbours', -1), ('rings', 2.5),
    ('row_turns', 0), ('row_turns', 33),
])
def test_a_bad_config_value_is_refused_naming_the_field(field: str, value: object) -> None:
    with pytest.raises(ConfigError, match=f'BackgroundConfig.{field} is out of range'):
        BackgroundConfig(**{field: value})


def test_sensor_presets_know_their_models_and_fields() -> None:
    assert BackgroundConfig.for_sensor('VLP-16').rows == 16
    assert BackgroundConfig.for_sensor('HAP', modes=6).modes == 6
    with pytest.raises(ConfigError, match="No background cells for sensor model 'OS1'"):
        BackgroundConfig.for_sensor('OS1')
    with pytest.raises(ConfigError, match="no field"):
        BackgroundConfig.for_sensor('VLP-32C', ring=3)


def test_a_frame_costs_a_few_milliseconds(
        learnt: tuple[BackgroundModel, list[np.ndarray]]) -> None:
    model, frames = copy.deepcopy(learnt[0]), learnt[1]
    times = []
    for points in frames:
        start = time.process_time()
        model.subtract(points)
        times.append(time.process_time() - start)
    median_ms = 1e3 * float(np.median(times))
    print(f'subtract: {median_ms:.1f} ms CPU a frame of {np.mean([len(p) for p in frames]):.0f} '
          f'points')
    assert median_ms < 50.0  # generous: a shared CI machine; about 5 ms here
