"""Axles read from vehicle models: simulated passes reconstructed, and hand-made shapes."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from lidar_fhwa.core.axles import AxleConfig, Axles, detect_axles, lower_envelope, near_side
from lidar_fhwa.core.errors import AxleError, ConfigError
from lidar_fhwa.core.reconstruction import VehicleModel, VehiclePass, reconstruct
from lidar_fhwa.sim.dataset import DatasetConfig, SimulatedPass, simulate_pass

SEED = 0


@cache
def simulated(fhwa_class: int, index: int) -> SimulatedPass:
    return simulate_pass(DatasetConfig(), SEED, 1000 * fhwa_class + index, fhwa_class)


def reconstructed(sim: SimulatedPass, index: int) -> VehicleModel:
    truth = sim.truth
    # The tracker's speed is about 1 % off.
    velocity = (truth.direction * truth.speed_mps * 1.01, 0.0)
    return reconstruct(VehiclePass(index, tuple(sim.frames), velocity, 0, truth.direction,
                                   truth.lateral_m))


@cache
def model(fhwa_class: int, index: int) -> VehicleModel:
    return reconstructed(simulated(fhwa_class, index), index)


def axles_of(m: VehicleModel, points: np.ndarray | None = None) -> Axles:
    return detect_axles(m.points if points is None else points,
                        near=near_side(m.lateral_offset_m, m.direction))


@pytest.mark.parametrize(('fhwa_class', 'index'), [
    (9, 2),   # tractor and 53 ft van: 1-2-2
    (14, 1),  # tandem truck and full trailer: 1-2-1-1
    (2, 0),   # sedan: wheel bottoms a hand's width below the sills
    (2, 1),   # car and trailer: 1-1-2, the trailer's pair 0.92 m apart
])
def test_a_reconstructed_vehicle_has_its_axles_at_their_spacings(
        fhwa_class: int, index: int) -> None:
    truth = simulated(fhwa_class, index).truth
    axles = axles_of(model(fhwa_class, index))
    assert axles.count == len(truth.axle_positions_m), (axles, truth.axle_spacings_m)
    np.testing.assert_allclose(axles.spacings_m, truth.axle_spacings_m, atol=0.15)
    assert list(axles.positions_m) == sorted(axles.positions_m, reverse=True)


def test_axles_survive_the_lowest_tenth_of_a_metre_lost_to_the_background() -> None:
    # In the graph the background model takes the points nearest the road with the road.
    m = model(9, 2)
    truth = simulated(9, 2).truth
    axles = axles_of(m, m.points[m.points[:, 2] > 0.1])
    assert axles.count == 5
    np.testing.assert_allclose(axles.spacings_m, truth.axle_spacings_m, atol=0.15)


def test_wheels_whose_bottoms_no_scan_line_reached_are_found_from_their_floors() -> None:
    # A 5-axle double: under its last two axles the envelope stays above contact_m, and
    # read from its drops to the road alone it had 3 axles.
    truth = simulated(11, 0).truth
    m = model(11, 0)
    config = AxleConfig()
    x0, envelope = lower_envelope(m.points, config.bin_m)
    x = x0 + (np.arange(len(envelope)) + 0.5) * config.bin_m
    for axle in truth.axle_positions_m[3:]:
        assert np.nanmin(envelope[np.abs(x - axle) < 0.5]) > config.contact_m
    axles = axles_of(m)
    assert axles.count == 5
    np.testing.assert_allclose(axles.spacings_m, truth.axle_spacings_m, atol=0.15)


def box(x: tuple[float, float], y: tuple[float, float], z: tuple[float, float],
        step: float = 0.05) -> np.ndarray:
    grid = np.mgrid[x[0]:x[1]:step, y[0]:y[1]:step, z[0]:z[1]:step].reshape(3, -1).T
    return grid[(np.isclose(grid[:, 1], y[0]) | (grid[:, 2] <= z[0] + step / 2))]


def wheel(x: float, radius: float, y: float = -1.2) -> np.ndarray:
    """The near face of a wheel: a disc of points."""
    r, a = np.meshgrid(np.linspace(0, radius, 12), np.linspace(0, 2 * np.pi, 90))
    return np.stack([x + (r * np.cos(a)).ravel(), np.full(r.size, y),
                     radius + (r * np.sin(a)).ravel()], axis=1)


def test_wheels_under_a_box_body_are_found_where_they_are() -> None:
    body = box((-6.0, 6.0), (-1.25, 1.25), (1.1, 3.5))
    points = np.concatenate([body, wheel(4.5, 0.5), wheel(-3.0, 0.5), wheel(-4.3, 0.5)])
    axles = detect_axles(points, near=-1)
    np.testing.assert_allclose(axles.positions_m, [4.5, -3.0, -4.3], atol=0.05)
    np.testing.assert_allclose(axles.spacings_m, [7.5, 1.3], atol=0.05)


def test_a_car_sill_close_to_the_road_is_no_wheel() -> None:
    body = box((-2.3, 2.3), (-0.9, 0.9), (0.2, 1.4))
    points = np.concatenate([body, wheel(1.4, 0.32, -0.9), wheel(-1.4, 0.32, -0.9)])
    axles = detect_axles(points, near=-1)
    np.testing.assert_allclose(axles.positions_m, [1.4, -1.4], atol=0.05)


def test_low_hanging_parts_and_a_stray_point_are_no_wheels() -> None:
    body = box((-6.0, 6.0), (-1.25, 1.25), (1.1, 3.5))
    mud_flap = box((-5.0, -4.95), (-1.25, 1.25), (0.3, 1.1))
    fuel_tank = box((0.0, 1.5), (-1.25, -0.7), (0.45, 1.1))
    stray = np.array([[2.0, 0.0, 0.02]])
    points = np.concatenate([body, mud_flap, fuel_tank, stray, wheel(4.5, 0.5),
                             wheel(-3.0, 0.5)])
    assert detect_axles(points, near=-1).count == 2


def test_a_floor_as_long_as_a_tyre_is_a_wheel_but_landing_gear_and_a_skirt_are_not() -> None:
    body = box((-6.0, 6.0), (-1.25, 1.25), (1.1, 3.5))
    unseen_bottom = wheel(-3.0, 0.5)
    unseen_bottom = unseen_bottom[unseen_bottom[:, 2] > 0.2]  # no scan line reached lower
    landing_gear = box((1.0, 1.3), (-1.25, 1.25), (0.25, 1.1))
    skirt = box((-1.8, 0.5), (-1.25, -1.2), (0.28, 1.1))
    points = np.concatenate([body, wheel(4.5, 0.5), unseen_bottom, landing_gear, skirt])
    np.testing.assert_allclose(detect_axles(points, near=-1).positions_m, [4.5, -3.0],
                               atol=0.05)


def tank(x: tuple[float, float], y: float, z: float, radius: float) -> np.ndarray:
    """A round tank along the vehicle: points on its surface."""
    along, around = np.meshgrid(np.arange(x[0], x[1], 0.05), np.linspace(0, 2 * np.pi, 60))
    return np.stack([along.ravel(), y + radius * np.cos(around).ravel(),
                     z + radius * np.sin(around).ravel()], axis=1)


def test_a_tyre_no_scan_line_crossed_below_0_38_m_is_told_by_its_round_face() -> None:
    # A far-lane truck's lowest scan line may cross its tyres this high. A flush cab step
    # and a round fuel tank leave floors as long and as high, but the step's face and the
    # tank's flank fill the square around a tyre's disc too. The body stands clear of that
    # square, as a trailer's floor does (1.2-1.3 m up).
    body = box((-6.0, 6.0), (-1.25, 1.25), (1.2, 3.5))
    high = wheel(-3.0, 0.5)
    high = high[high[:, 2] > 0.38]
    step = box((1.0, 2.0), (-1.25, 1.25), (0.38, 1.2))
    fuel_tank = tank((-1.5, -0.3), -0.9, 0.7, 0.3)
    points = np.concatenate([body, wheel(4.5, 0.5), high, step, fuel_tank])
    axles = detect_axles(points, near=-1)
    np.testing.assert_allclose(axles.positions_m, [4.5, -3.0], atol=0.05)
    # Without the face test (max_face_floor_m at max_floor_m) the high floor is no wheel.
    assert detect_axles(points, near=-1, config=AxleConfig(max_face_floor_m=0.3)).count == 1


@pytest.mark.parametrize(('seed', 'index', 'fhwa_class'), [
    (14, 470, 9),  # tractor and tanker: the first drive axle's lowest line 0.31 m up
    (11, 75, 6),   # concrete mixer: the rear axle's 0.33 m up, its floor 1.4 m long
])
def test_simulated_trucks_whose_tyres_show_no_point_below_0_3_m_keep_their_axles(
        seed: int, index: int, fhwa_class: int) -> None:
    # Passes of the balanced test sets (simulate-dataset --seed 14 and 11) that the floor
    # test alone read an axle short: Class 8 and Class 5.
    sim = simulate_pass(DatasetConfig(), seed, index, fhwa_class)
    truth = sim.truth
    m = reconstructed(sim, index)
    near = near_side(m.lateral_offset_m, m.direction)
    axles = detect_axles(m.points, near=near)
    assert axles.count == len(truth.axle_positions_m)
    np.testing.assert_allclose(axles.spacings_m, truth.axle_spacings_m, atol=0.25)
    floors_alone = AxleConfig(max_face_floor_m=AxleConfig().max_floor_m)
    assert detect_axles(m.points, near=near, config=floors_alone).count == axles.count - 1


@pytest.mark.parametrize(('seed', 'index', 'fhwa_class', 'wrong_with'), [
    # Tractor and 53 ft van: its second drive axle's floor 1.25 m long, lost without.
    (17, 24, 9, {'max_face_run_m': AxleConfig().floor_width_m[1]}),
    # Motorcycle: its underside a floor 2.25 m long 0.18 m up, a third axle with no limit.
    (14, 350, 1, {'max_face_run_m': 10.0}),
])
def test_simulated_floors_longer_than_a_chord_are_judged_by_their_faces_if_not_too_long(
        seed: int, index: int, fhwa_class: int, wrong_with: dict) -> None:
    # Passes of the held-out sets (simulate-dataset --seed 17 and 14).
    sim = simulate_pass(DatasetConfig(), seed, index, fhwa_class)
    m = reconstructed(sim, index)
    near = near_side(m.lateral_offset_m, m.direction)
    axles = detect_axles(m.points, near=near)
    assert axles.count == len(sim.truth.axle_positions_m)
    np.testing.assert_allclose(axles.spacings_m, sim.truth.axle_spacings_m, atol=0.25)
    wrong = detect_axles(m.points, near=near, config=AxleConfig(**wrong_with))
    assert wrong.count != axles.count


def test_a_high_tyre_whose_floor_a_low_rear_overhang_lengthens_is_found() -> None:
    # As under a concrete mixer's rear axle: the overhang behind the tyre, set in from the
    # side, as low as the tyre's lowest scan line, runs the floor to 1.7 m.
    body = box((-4.2, 6.0), (-1.25, 1.25), (1.2, 3.5))
    high = wheel(-3.0, 0.5)
    high = high[high[:, 2] > 0.38]
    overhang = box((-4.2, -3.6), (-0.9, 0.9), (0.42, 1.2))
    points = np.concatenate([body, wheel(4.5, 0.5), high, overhang])
    np.testing.assert_allclose(detect_axles(points, near=-1).positions_m, [4.5, -3.0],
                               atol=0.05)


def test_a_tandem_whose_floors_a_low_chassis_part_joins_is_two_wheels() -> None:
    # As under a concrete mixer: neither wheel's bottom seen, and between them a part low
    # enough that the loose floor band runs over both (2.1 m, no tyre's chord).
    body = box((-6.0, 6.0), (-1.25, 1.25), (1.1, 3.5))
    floors = [w[w[:, 2] > 0.2] for w in (wheel(-2.5, 0.5), wheel(-3.8, 0.5))]
    chassis = box((-3.45, -2.85), (-1.25, 1.25), (0.38, 1.1))
    points = np.concatenate([body, wheel(4.5, 0.5), *floors, chassis])
    np.testing.assert_allclose(detect_axles(points, near=-1).positions_m, [4.5, -2.5, -3.8],
                               atol=0.05)
    # A bus's belly as low, ridged, is no wheel: measured within the tighter band it breaks
    # into chord-long pieces, but nothing beside them rises to a tyre's edge.
    belly = [box((x, x + 0.8), (-1.25, 1.25), (0.3, 1.1)) for x in (0.6, 1.6)]
    ridges = [box(x, (-1.25, 1.25), (0.45, 1.1)) for x in ((0.0, 0.6), (1.4, 1.6), (2.4, 3.0))]
    points = np.concatenate([body, wheel(4.5, 0.5), *floors, chassis, *belly, *ridges])
    np.testing.assert_allclose(detect_axles(points, near=-1).positions_m, [4.5, -2.5, -3.8],
                               atol=0.05)


def test_a_tandem_wheel_whose_floor_a_chassis_part_beside_it_lengthens_is_found() -> None:
    # As under a tractor's drive tandem: neither wheel's bottom seen, and ahead of the
    # first a part set in from the side as low as its lowest scan line, which runs that
    # wheel's floor to 1.35 m, in either band no tyre's chord. The wheel's face tells it.
    body = box((-6.0, 6.0), (-1.25, 1.25), (1.2, 3.5))
    floors = [w[w[:, 2] > 0.2] for w in (wheel(-3.0, 0.5), wheel(-4.3, 0.5))]
    chassis = box((-2.5, -2.15), (-0.9, 0.9), (0.3, 1.2))
    points = np.concatenate([body, wheel(4.5, 0.5), *floors, chassis])
    np.testing.assert_allclose(detect_axles(points, near=-1).positions_m, [4.5, -3.0, -4.3],
                               atol=0.05)
    no_face_run = AxleConfig(max_face_run_m=AxleConfig().floor_width_m[1])
    assert detect_axles(points, near=-1, config=no_face_run).count == 2


def test_a_tyre_whose_low_floor_is_broken_up_is_told_by_its_face() -> None:
    # Below 0.5 m only a strip 0.1 m long of its face was crossed by a scan line: a floor
    # 0.2 m up, too short for a chord.
    body = box((-6.0, 6.0), (-1.25, 1.25), (1.2, 3.5))
    rear = wheel(-3.0, 0.5)
    rear = rear[(rear[:, 2] > 0.2) & ((rear[:, 2] > 0.5) | (np.abs(rear[:, 0] + 3.0) < 0.05))]
    points = np.concatenate([body, wheel(4.5, 0.5), rear])
    np.testing.assert_allclose(detect_axles(points, near=-1).positions_m, [4.5, -3.0],
                               atol=0.05)


def test_dual_tyres_show_as_a_contact_wide_across_the_vehicle() -> None:
    body = box((-6.0, 6.0), (-1.25, 1.25), (1.1, 3.5))
    # The tread of two tyres side by side where they meet the road, 0.6 m across.
    x, y = np.meshgrid(np.linspace(-3.2, -2.8, 9), np.linspace(-1.25, -0.65, 13))
    tread = np.stack([x.ravel(), y.ravel(), np.full(x.size, 0.03)], axis=1)
    points = np.concatenate([body, wheel(4.5, 0.5), wheel(-3.0, 0.5), tread])
    assert detect_axles(points, near=-1).dual_tires == (False, True)


@pytest.mark.parametrize(('fhwa_class', 'index'), [(9, 2), (14, 1), (2, 0)])
def test_no_single_tyre_reads_as_dual(fhwa_class: int, index: int) -> None:
    # Seen from the side, 2 in 3 dual axles look single (README); a single one never
    # looked dual, so the evidence can be trusted when it is there.
    truth = simulated(fhwa_class, index).truth
    axles = axles_of(model(fhwa_class, index))
    assert not any(seen for seen, dual in zip(axles.dual_tires, truth.dual_tires, strict=True)
                   if not dual)


def test_the_near_side_faces_the_sensor_in_both_directions() -> None:
    # Road y = 0 is the sensor; vehicle-frame y is road y turned with the heading.
    assert near_side(6.0, 1) == -1
    assert near_side(6.0, -1) == 1
    assert near_side(-6.0, 1) == 1


def test_a_model_without_wheels_near_the_road_has_no_axles() -> None:
    floating = box((-2.0, 2.0), (-1.0, 1.0), (0.6, 1.6))
    axles = detect_axles(floating, near=-1)
    assert (axles.count, axles.spacings_m) == (0, ())


@pytest.mark.parametrize('points', [
    np.zeros((0, 3)), np.zeros((10, 2)), np.array([[0.0, 0.0, np.nan]] * 10)])
def test_malformed_points_are_a_clear_error(points: np.ndarray) -> None:
    with pytest.raises(AxleError, match='axles need'):
        detect_axles(points, near=1)


@pytest.mark.parametrize('change', [{'bin_m': 0.0}, {'contact_m': -0.1},
                                    {'max_floor_m': 0.1}, {'floor_width_m': (1.2, 0.5)},
                                    {'min_spacing_m': 0.0}, {'dual_width_m': float('nan')},
                                    {'max_face_floor_m': 0.2}, {'tyre_margin_m': 0.6},
                                    {'min_face_fill': 1.5}, {'max_face_run_m': 1.0}])
def test_settings_out_of_range_are_refused(change: dict) -> None:
    with pytest.raises(ConfigError, match='AxleConfig'):
        AxleConfig(**change)
