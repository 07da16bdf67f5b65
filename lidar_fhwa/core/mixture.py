"""One-dimensional Gaussian mixtures by EM, as scikit-learn fits them, at a tenth of the cost.

The tie-bar search (`lidar_fhwa.core.inspection.find_tie_bars`) fits up to fifteen mixtures
of 1-12 components to 500-4000 values a carriage. scikit-learn's ``GaussianMixture`` spends
about 1 ms an EM iteration on its input checks and array-API dispatch for arrays this small,
70 ms a carriage here of the issue's 0.5 s budget. This is its EM (``covariance_type='diag'``,
``init_params='k-means++'``, its ``tol``, ``reg_covar`` and ``max_iter``), step for step on
plain numpy, from the seeds its ``kmeans_plusplus`` draws: the same fits to rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

TOLERANCE = 1e-3
"""EM stops when the mean log-likelihood changes less than this (scikit-learn's ``tol``)."""
REG_COVAR = 1e-6
"""Added to each variance, so none collapses onto one value (``reg_covar``)."""
MAX_ITERATIONS = 100
"""EM stops after this many iterations (``max_iter``)."""


@dataclass(frozen=True)
class Mixture1D:
    """A fitted one-dimensional Gaussian mixture.

    Attributes:
        weights: (K,) the components' shares, summing to 1.
        means: (K,) their means.
        variances: (K,) their variances.
        iterations: EM iterations run.
        converged: Whether EM stopped on ``TOLERANCE`` rather than ``MAX_ITERATIONS``.

    """

    weights: FloatArray
    means: FloatArray
    variances: FloatArray
    iterations: int
    converged: bool

    def weighted_log_densities(self, values: FloatArray) -> FloatArray:
        """(K, N) log of each component's weight times its density at each value."""
        return _weighted_log_densities(values, self.weights, self.means, self.variances)

    def predict(self, values: FloatArray) -> npt.NDArray[np.intp]:
        """(N,) the most probable component of each value."""
        return np.argmax(self.weighted_log_densities(values), axis=0)

    def bic(self, values: FloatArray) -> float:
        """Bayesian information criterion on ``values``: lower is better."""
        log_likelihood = float(np.mean(_e_step(values, self.weights, self.means,
                                               self.variances)[0]))
        parameters = 3 * len(self.means) - 1
        return -2 * log_likelihood * len(values) + parameters * math.log(len(values))


def fit_mixture_1d(values: npt.ArrayLike, components: int, seed: int) -> Mixture1D:
    """A ``components``-component mixture fitted to ``values`` by EM from k-means++ seeds.

    Raises:
        ValueError: If ``values`` is not one-dimensional and finite, or holds fewer values
            than ``components``.

    """
    x = np.asarray(values, dtype=np.float64)
    if x.ndim != 1 or not np.isfinite(x).all() or not 1 <= components <= len(x):
        msg = (f'a mixture of {components} component(s) needs at least as many finite values '
               f'in one dimension, got shape {x.shape!r}')
        raise ValueError(msg)
    seeds = _kmeans_plusplus_seeds(x, components, np.random.RandomState(seed))
    responsibilities = np.zeros((components, len(x)))
    responsibilities[np.arange(components), seeds] = 1.0
    weights, means, variances = _component_moments(x, responsibilities)
    weights = weights / len(x)  # scikit-learn's first E step uses these unnormalised
    bound, converged, iteration = -math.inf, False, 0
    for iteration in range(1, MAX_ITERATIONS + 1):  # noqa: B007 (returned)
        log_norm, responsibilities = _e_step(x, weights, means, variances)
        weights, means, variances = _component_moments(x, responsibilities)
        weights = weights / weights.sum()
        previous, bound = bound, float(np.mean(log_norm))
        if abs(bound - previous) < TOLERANCE:
            converged = True
            break
    return Mixture1D(weights, means, variances, iteration, converged)


def _kmeans_plusplus_seeds(x: FloatArray, count: int,
                           random_state: np.random.RandomState) -> npt.NDArray[np.intp]:
    """Indices of ``count`` seeds: scikit-learn's greedy k-means++ (``kmeans_plusplus``)
    draw for draw, with its squared distances as it computes them, so the same seeds. Its
    public function checks its input for 0.6-1.7 ms a call, as long as the EM after it."""
    n = len(x)
    # Unit sample weights as scikit-learn has them: its potentials are dot products with
    # them, which round otherwise than np.sum, and a draw on the edge would pick another seed.
    ones = np.ones(n)
    squares = x * x
    trials = 2 + int(np.log(count))
    seeds = np.full(count, -1, dtype=np.intp)
    seeds[0] = random_state.choice(n, p=ones / ones.sum())
    closest = _squared_distances(x[seeds[:1]], x, squares)[0]
    potential = closest @ ones
    for c in range(1, count):
        draws = random_state.uniform(size=trials) * potential
        candidates = np.searchsorted(np.cumsum(closest), draws)
        np.clip(candidates, None, n - 1, out=candidates)
        to_candidates = _squared_distances(x[candidates], x, squares)
        np.minimum(closest, to_candidates, out=to_candidates)
        potentials = to_candidates @ ones
        best = int(np.argmin(potentials))
        potential, closest = potentials[best], to_candidates[best]
        seeds[c] = candidates[best]
    return seeds


def _squared_distances(centres: FloatArray, x: FloatArray, squares: FloatArray) -> FloatArray:
    """(C, N) squared distances as scikit-learn expands them: -2 c x + c^2 + x^2, >= 0."""
    distances = -2 * np.outer(centres, x)
    distances += (centres * centres)[:, None]
    distances += squares
    return np.maximum(distances, 0.0, out=distances)


def _component_moments(x: FloatArray, responsibilities: FloatArray,
                       ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Each component's total responsibility, weighted mean and variance (the M step) from
    (K, N) responsibilities."""
    totals = responsibilities.sum(axis=1) + 10 * np.finfo(np.float64).eps
    means = (responsibilities @ x) / totals
    variances = (responsibilities @ (x * x)) / totals - means ** 2 + REG_COVAR
    return totals, means, variances


def _weighted_log_densities(x: FloatArray, weights: FloatArray, means: FloatArray,
                            variances: FloatArray) -> FloatArray:
    # Components along the rows: numpy's reductions across (K, N) rows run element-wise,
    # where along the rows of an (N, K) array they ran several times slower.
    precisions = 1.0 / variances
    offset = (np.log(weights) - 0.5 * (math.log(2 * math.pi) + np.log(variances)
                                       + means ** 2 * precisions))
    log_densities = np.outer(means * precisions, x)
    log_densities -= np.outer(0.5 * precisions, x * x)
    log_densities += offset[:, None]
    return log_densities


def _e_step(x: FloatArray, weights: FloatArray, means: FloatArray, variances: FloatArray,
            ) -> tuple[FloatArray, FloatArray]:
    """(N,) each value's log-likelihood and (K, N) the components' responsibilities for it.

    One exponential serves both (log-sum-exp about each column's greatest term), where
    scikit-learn takes a second for the responsibilities: they cost most of an iteration.
    """
    log_densities = _weighted_log_densities(x, weights, means, variances)
    top = log_densities.max(axis=0)
    log_densities -= top
    densities = np.exp(log_densities, out=log_densities)
    total = densities.sum(axis=0)
    densities /= total
    return np.log(total) + top, densities
