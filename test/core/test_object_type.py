"""The object-type PointNet: a cloud's pose does not change its verdict, training is
deterministic, the file round-trips without pickle, and the shipped model tells cyclists,
pedestrians and clutter from vehicles on samples it never saw."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lidar_fhwa.core.errors import ModelFileError
from lidar_fhwa.core.object_type import (
    OBJECT_TYPES,
    ObjectTypeClassifier,
    ObjectTypeConfig,
    PointNetConfig,
    canonical_cloud,
    class_weights,
    track_object_type,
    train_object_type,
)
from lidar_fhwa.eval.object_type import TEST_SEED_OFFSET, object_type_evaluation, sample_set
from lidar_fhwa.sim.road_users import object_sample

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / 'models' / 'object_type.safetensors'


@pytest.fixture(scope='module')
def shipped() -> ObjectTypeClassifier:
    return ObjectTypeClassifier.load(SHIPPED)


@pytest.fixture(scope='module')
def small_set() -> tuple[list, list]:
    return sample_set(12, seed=5)


def test_canonical_cloud_undoes_the_yaw_and_the_place_but_keeps_the_height() -> None:
    rng = np.random.default_rng(0)
    box = rng.uniform((-2.0, -0.8, 0.2), (2.0, 0.8, 1.5), (5000, 3))
    angle = 0.7
    turn = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0],
                     [0, 0, 1]])
    moved = box @ turn.T + (30.0, -12.0, 0.0)
    canonical = canonical_cloud(np.vstack([moved, [[np.nan, 0.0, 0.0]]]))
    assert canonical.shape == (5000, 3)
    assert np.ptp(canonical[:, 0]) == pytest.approx(np.ptp(box[:, 0]), abs=0.05)
    # Within the principal axis estimate of 5000 random points (about a degree).
    assert np.ptp(canonical[:, 1]) == pytest.approx(np.ptp(box[:, 1]), abs=0.1)
    assert np.allclose(canonical[:, 2], box[:, 2], atol=1e-5)
    with pytest.raises(ValueError, match='finite point'):
        canonical_cloud(np.full((4, 3), np.nan))


def test_rare_types_weigh_more_and_an_absent_type_nothing() -> None:
    weights = class_weights(np.array([0] * 8 + [1] * 2), 4)
    assert weights[1] == pytest.approx(4 * weights[0])
    assert weights[2] == weights[3] == 0


def test_training_is_deterministic_and_the_file_round_trips(small_set, tmp_path: Path) -> None:
    clouds, labels = small_set
    config = PointNetConfig(epochs=2, point_layers=(16, 32), head_layers=(16,))
    first = train_object_type(clouds, labels, config=config, seed=3, recipe={'test': 1})
    second = train_object_type(clouds, labels, config=config, seed=3)
    assert np.array_equal(first.scores(clouds), second.scores(clouds))
    path = tmp_path / 'types.safetensors'
    first.save(path)
    loaded = ObjectTypeClassifier.load(path)
    assert loaded.config == config and loaded.recipe == {'test': 1}
    # float16 weights: the same verdicts, scores within float16's precision.
    assert np.allclose(loaded.scores(clouds), first.scores(clouds), atol=0.02)
    with pytest.raises(ValueError, match='one label of'):
        train_object_type(clouds, ['truck'] * len(clouds), config=config)


def test_files_that_are_not_an_object_type_model_are_refused(tmp_path: Path) -> None:
    broken = tmp_path / 'broken.safetensors'
    broken.write_bytes(b'\x00' * 40)
    with pytest.raises(ModelFileError, match='cannot read'):
        ObjectTypeClassifier.load(broken)
    with pytest.raises(ModelFileError, match='is not a lidar_fhwa.object_type_pointnet'):
        ObjectTypeClassifier.load(ROOT / 'models' / 'fhwa_bagging.safetensors')


def test_the_shipped_model_tells_the_types_apart_on_unseen_samples(shipped) -> None:
    clouds, labels = sample_set(25, seed=TEST_SEED_OFFSET + 77)
    result = object_type_evaluation(shipped, clouds, labels)
    assert result['accuracy'] >= 0.9, result
    assert all(result['ccr'][t] >= 0.8 for t in OBJECT_TYPES), result
    assert result['vehicles_dropped'] <= 1, result
    assert result['non_vehicles_kept'] <= 0.1 * result['non_vehicles'], result


def _track(kind: str, seed: int, frames: int = 6) -> list:
    return [object_sample(kind, np.random.default_rng([seed, k])) for k in range(frames)]


def test_tracks_of_every_type_get_their_verdict_and_a_fast_one_stays_a_vehicle(
        shipped) -> None:
    for seed in range(3):
        assert track_object_type(shipped, _track('car', 900 + seed), 15.0).is_vehicle
        assert track_object_type(shipped, _track('car', 900 + seed), 3.0).is_vehicle
        for kind in ('cyclist', 'pedestrian', 'other'):
            verdict = track_object_type(shipped, _track(kind, 900 + seed), 3.0)
            assert not verdict.is_vehicle, (kind, verdict)
            assert verdict.object_type == kind
    # Faster than a cyclist can ride: kept whatever the network says.
    assert track_object_type(shipped, _track('cyclist', 950), 20.0).is_vehicle
    with pytest.raises(ValueError, match='finite point'):
        track_object_type(shipped, [np.full((3, 3), np.nan)], 1.0)
    with pytest.raises(Exception, match='min_non_vehicle_score'):
        ObjectTypeConfig(min_non_vehicle_score=0.2)
