"""The articulated pass's outline: the truth a curve's model is measured against."""

from __future__ import annotations

import numpy as np
import pytest

from lidar_fhwa.sim.articulated import articulated_outline, articulated_pass


def test_the_outline_of_a_straight_rig_is_its_standing_size_where_its_kingpin_is() -> None:
    sim, kingpins = articulated_pass(0, 0, radius_m=1e9)
    stamp_s = sim.frames[10].stamp_ns * 1e-9
    outline = articulated_outline(0, 0, radius_m=1e9, stamp_s=stamp_s)
    extent = np.ptp(outline, axis=0)
    assert extent[0] == pytest.approx(sim.truth.length_m, abs=1e-3)
    assert extent[1] == pytest.approx(sim.truth.width_m, abs=1e-3)
    assert extent[2] == pytest.approx(sim.truth.height_m, abs=1e-3)
    # The kingpin's track runs through the outline, on its centre line.
    assert outline[:, 0].min() < kingpins[10, 0] < outline[:, 0].max()
    middle = (outline[:, 1].min() + outline[:, 1].max()) / 2
    assert middle == pytest.approx(kingpins[10, 1], abs=0.05)


def test_on_a_curve_the_units_stand_apart_and_the_rig_is_wider_than_either() -> None:
    sim, _ = articulated_pass(0, 0, radius_m=300.0)
    stamp_s = sim.frames[len(sim.frames) // 2].stamp_ns * 1e-9
    outline = articulated_outline(0, 0, radius_m=300.0, stamp_s=stamp_s)
    # Across the lane's heading where the vehicle stands (x about 0 at mid-pass): the
    # trailer 2 degrees off the tractor swings its rear half a metre aside.
    heading = np.arctan(np.median(outline[:, 0]) / 300.0)
    across = -np.sin(heading) * outline[:, 0] + np.cos(heading) * outline[:, 1]
    assert sim.truth.width_m + 0.2 < np.ptp(across) < sim.truth.width_m + 0.8
