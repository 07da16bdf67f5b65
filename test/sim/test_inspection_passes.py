"""Trucks driven through the simulated inspection station: shapes, truth and what the two
Livox HAPs see of them."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pytest
import yaml

from lidar_fhwa.sim.errors import SimConfigError
from lidar_fhwa.sim.inspection_passes import (
    PAPER_VEHICLES,
    STATION_RECONSTRUCTION,
    CarriageSpec,
    InspectionPass,
    PassOptions,
    carriage_truck,
    evenly_spaced_bars,
    random_carriage_spec,
    simulate_inspection_pass,
)
from lidar_fhwa.sim.vehicles import passenger_car

SHORT = CarriageSpec(5.0, tie_bars_x_m=(2.5,))


@cache
def simulated(direction: int = 1, sensors: tuple[str, ...] = ('upper', 'lower'),
              dust_rate: float = 0.0) -> InspectionPass:
    options = PassOptions(speed_mps=5.5, direction=direction, sensors=sensors,
                          dust_rate=dust_rate)
    return simulate_inspection_pass(carriage_truck(SHORT), options, seed=1)


def xyz(inspection: InspectionPass) -> np.ndarray:
    return np.concatenate([f.xyz() for f in inspection.frames])


def drift_mps(inspection: InspectionPass) -> float:
    """How fast the middle of the points seen moves along x [m/s]."""
    times = [f.stamp_ns * 1e-9 for f in inspection.frames]
    centres = [f.xyz()[:, 0].mean() for f in inspection.frames]
    return float(np.polyfit(times, centres, 1)[0])


def test_the_papers_four_carriages_are_rebuilt_with_their_tie_bars() -> None:
    sizes = {name: (round(s.length_m * 100), round(s.width_m * 100), round(s.wall_height_m * 100),
                    len(s.tie_bars_x_m)) for name, s in PAPER_VEHICLES.items()}
    assert sizes == {'paper_1': (1295, 258, 155, 3), 'paper_2': (804, 255, 136, 2),
                     'paper_3': (1150, 255, 150, 4), 'paper_4': (1297, 255, 155, 6)}
    truth = carriage_truck(PAPER_VEHICLES['paper_3']).carriage
    assert truth is not None
    assert truth.tie_bars_x_m == evenly_spaced_bars(11.5, 4) == (2.3, 4.6, 6.9, 9.2)


@pytest.mark.parametrize('spec', [PAPER_VEHICLES['paper_1'], SHORT,
                                  CarriageSpec(7.0, open_top=False, wall_height_m=2.4)])
def test_the_truth_matches_the_carriages_mesh(spec: CarriageSpec) -> None:
    shape = carriage_truck(spec)
    truth = shape.carriage
    assert truth is not None
    vertices = np.concatenate([p.mesh.vertices for p in shape.parts
                               if p.name.startswith('carriage')])
    assert np.isclose(vertices[:, 0].min(), truth.rear_x_m)
    assert np.isclose(np.ptp(vertices[:, 0]), truth.length_m)
    assert np.isclose(np.ptp(vertices[:, 1]), truth.width_m)
    assert np.isclose(vertices[:, 2].min(), truth.floor_height_m)
    assert np.isclose(vertices[:, 2].max(), truth.height_m)


def test_random_carriages_stay_in_the_stations_range() -> None:
    rng = np.random.default_rng(0)
    specs = [random_carriage_spec(rng) for _ in range(50)]
    assert all(4.5 <= s.length_m <= 13.0 for s in specs)
    assert {s.open_top for s in specs} == {True, False}
    assert any(s.cargo_fill > 1.0 for s in specs)  # heaped over the walls


def test_a_pass_holds_the_trucks_points_in_the_station_frame_moving_along_x() -> None:
    inspection = simulated()
    assert len(inspection.frames) > 20
    assert drift_mps(inspection) > 0
    points = xyz(inspection)
    half = inspection.shape.width_m / 2
    assert np.abs(points[:, 1]).max() <= half + 0.1  # 2 cm range noise: 5 sigma
    assert points[:, 2].max() <= inspection.shape.height_m + 0.1


def test_a_reversed_pass_drives_towards_minus_x_and_turns_the_near_side() -> None:
    inspection = simulated(direction=-1)
    assert drift_mps(inspection) < 0
    assert inspection.near == 1
    assert simulated().near == -1


def test_the_true_rear_corner_is_at_the_right_rear_top_at_the_pass_time() -> None:
    forward, reverse = simulated(), simulated(direction=-1)
    truth = forward.carriage
    # The footprint centre crosses x = 0 at the pass time; the right side faces the sensors.
    assert np.allclose(forward.true_rear_corner(),
                       [truth.rear_x_m, -truth.width_m / 2, truth.height_m])
    assert np.allclose(reverse.true_rear_corner(),
                       [-truth.rear_x_m, truth.width_m / 2, truth.height_m])


def test_one_sensor_sees_less_and_the_lower_one_hardly_the_top() -> None:
    both, lower = xyz(simulated()), xyz(simulated(sensors=('lower',)))
    assert len(lower) < 0.7 * len(both)
    high = simulated().carriage.height_m - 0.3
    assert (lower[:, 2] > high).sum() < 0.2 * (both[:, 2] > high).sum()


def test_dust_adds_echoes_near_the_truck() -> None:
    # Between the truck's side and the sensors there is only dust.
    def in_the_air(points: np.ndarray) -> int:
        return int((points[:, 1] < -simulated().carriage.width_m / 2 - 0.1).sum())

    assert in_the_air(xyz(simulated())) == 0
    assert in_the_air(xyz(simulated(dust_rate=0.05))) > 1000


def test_bad_options_and_shapes_without_a_carriage_are_refused() -> None:
    with pytest.raises(SimConfigError, match=r'PassOptions\.speed_mps'):
        PassOptions(speed_mps=6.0)  # over 20 km/h
    with pytest.raises(SimConfigError, match=r'PassOptions\.sensors'):
        PassOptions(sensors=('middle',))
    with pytest.raises(SimConfigError, match=r'CarriageSpec\.tie_bars_x_m'):
        CarriageSpec(5.0, tie_bars_x_m=(6.0,))
    with pytest.raises(SimConfigError, match='no carriage'):
        simulate_inspection_pass(passenger_car())


def test_the_station_graph_reconstructs_as_the_simulated_passes_do() -> None:
    """``config/station_reconstruction.yaml`` gives the station's reconstruction node the
    settings the benchmarks measure carriages with; a change to one must reach the other."""
    station = Path(__file__).resolve().parents[2] / 'config' / 'station_reconstruction.yaml'
    params = yaml.safe_load(station.read_text())['/**']['ros__parameters']
    registration = params.pop('registration')
    assert params == {k: getattr(STATION_RECONSTRUCTION, k) for k in params}
    assert registration == {k: getattr(STATION_RECONSTRUCTION.registration, k)
                            for k in registration}
    assert params and registration


def test_tie_bars_buried_in_the_heap_are_told_from_those_standing_clear() -> None:
    bars = (0.6, 2.5, 4.4)
    assert CarriageSpec(5.0, tie_bars_x_m=bars).visible_tie_bars_x_m == bars
    # Heaped level with the walls over the middle half: the middle bar is inside the load.
    heaped = CarriageSpec(5.0, tie_bars_x_m=bars, cargo_fill=1.0)
    assert heaped.visible_tie_bars_x_m == (0.6, 4.4)
    outline = heaped.heap_outline_m
    assert outline[1, 1] == pytest.approx(heaped.top_m)
    assert CarriageSpec(5.0, tie_bars_x_m=bars, cargo_fill=0.5).visible_tie_bars_x_m == bars
