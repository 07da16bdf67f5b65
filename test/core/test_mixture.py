"""One-dimensional Gaussian mixtures: scikit-learn's fits, replayed on plain numpy."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.mixture import GaussianMixture

from lidar_fhwa.core.mixture import fit_mixture_1d


def bar_layer_x(seed: int) -> np.ndarray:
    """x of a tie-bar layer's points: bars a few cm deep at random places, a heap's top."""
    rng = np.random.default_rng(seed)
    bars = [rng.normal(x, 0.02, rng.integers(40, 200)) for x in rng.uniform(0.5, 12.5, 4)]
    heap = rng.uniform(3.0, 6.0, rng.integers(0, 400))
    return rng.permutation(np.concatenate([*bars, heap]))[:1000]


@pytest.mark.parametrize('seed', range(6))
def test_each_fit_is_scikit_learns_to_rounding(seed: int) -> None:
    # The tie bars were tuned on scikit-learn's fits; the replay must not move a bar.
    x = bar_layer_x(seed)
    for components in range(1, 13):
        theirs = GaussianMixture(components, covariance_type='diag', init_params='k-means++',
                                 random_state=seed).fit(x[:, None])
        ours = fit_mixture_1d(x, components, seed)
        assert ours.iterations == theirs.n_iter_
        assert ours.converged == theirs.converged_
        np.testing.assert_allclose(ours.means, theirs.means_[:, 0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(ours.weights, theirs.weights_, rtol=0, atol=1e-9)
        np.testing.assert_allclose(ours.variances, theirs.covariances_[:, 0], rtol=1e-7)
        assert ours.bic(x) == pytest.approx(theirs.bic(x[:, None]), rel=0, abs=1e-6)
        np.testing.assert_array_equal(ours.predict(x), theirs.predict(x[:, None]))


def test_two_bars_are_found_where_they_lie() -> None:
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.normal(2.0, 0.02, 300), rng.normal(7.5, 0.03, 200)])
    fits = [fit_mixture_1d(x, k, 0) for k in range(1, 6)]
    best = min(fits, key=lambda m: m.bic(x))
    assert len(best.means) == 2
    np.testing.assert_allclose(np.sort(best.means), [2.0, 7.5], atol=0.01)
    np.testing.assert_allclose(best.weights[np.argsort(best.means)], [0.6, 0.4], atol=1e-6)
    assert best.converged


@pytest.mark.parametrize(('values', 'components'), [
    (np.zeros(3), 4), (np.array([0.0, np.nan, 1.0]), 1), (np.zeros((5, 1)), 1),
    (np.zeros(5), 0)])
def test_values_that_cannot_hold_the_mixture_are_a_clear_error(values: np.ndarray,
                                                                components: int) -> None:
    with pytest.raises(ValueError, match='needs at least as many finite values'):
        fit_mixture_1d(values, components, 0)
