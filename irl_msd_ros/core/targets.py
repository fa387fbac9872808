# Copyright 2026 The irl_msd_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.
"""
Target state distributions ``q_t`` estimated from demonstrations.

Per step ``t`` the demonstrated states give a sample mean and a covariance estimate
(``covariance``, the estimators of :data:`ESTIMATORS`):

- ``'sample'`` (the default): the unbiased sample covariance ``C_t``.  The evaluation
  suite chose it: it is as good or better than shrinkage on every cell.
- ``'oas'``: the correlations shrunk toward zero, every variance kept,
  ``(1 - lam) C + lam diag(C)`` with ``lam`` from the Oracle Approximating Shrinkage
  formula (Chen, Wiesel, Eldar and Hero, IEEE TSP 2010) on the correlation matrix.  On
  arms with more joints than the built-in task it breaks the joint-space structure a via
  point imposes and the learned controllers are far worse (README, evaluation suite).

Then a variance floor keeps zero-variance dimensions (identical demonstrations, a fixed
initial state) invertible: every eigenvalue is raised to at least ``min_variance``
(1e-9) times the largest variance of that step, and to at least ``ABSOLUTE_MIN_VARIANCE``
(1e-12, in squared state units: nothing is resolved below that).

Finally, what the dynamics imply (:func:`reachable_targets`, applied by every solver
through :func:`~irl_msd_ros.core.inference.solve`): from step 2 on, no state covariance
is below the per-step noise ``Sigma_dyn`` the model adds, so a sample covariance below it
(few or identical demonstrations) is raised to it.  On real statistics it changes
nothing; it keeps MaxCausalEnt-IRL's dual bounded and IRL-MSD's target precisions within
what double precision can solve against the action cost.

:class:`TargetEstimator` keeps Welford running sums, so adding one demonstration costs
``O(T n^2)`` and never revisits earlier ones (the online inference node uses it).
"""

from irl_msd_ros.core import kernels
from irl_msd_ros.core.containers import (
    as_float_array, FloatArray, GaussianSequence, LinearGaussianDynamics, symmetrize)
import numpy as np

ABSOLUTE_MIN_VARIANCE = 1e-12
MIN_VARIANCE = 1e-9


def oas_shrinkage(correlation: FloatArray, count: int) -> FloatArray:
    """
    Oracle Approximating Shrinkage intensity toward the identity, per step.

    :param correlation: sample correlation matrices, shape ``(T, n, n)``.
    :param count: number of samples ``N``.
    :return: ``lam`` in ``[0, 1]``, shape ``(T,)``.
    """
    n = correlation.shape[-1]
    if count <= 1 or n == 1:
        return np.full(correlation.shape[0], 1.0 if count <= 1 else 0.0)
    trace = np.einsum('tii->t', correlation)
    trace_sq = np.einsum('tij,tji->t', correlation, correlation)
    numerator = (1.0 - 2.0 / n) * trace_sq + trace ** 2
    denominator = (count + 1.0 - 2.0 / n) * (trace_sq - trace ** 2 / n)
    with np.errstate(divide='ignore', invalid='ignore'):
        lam = np.where(denominator > 0.0, numerator / denominator, 1.0)
    return np.clip(lam, 0.0, 1.0)


def _sample(cov: FloatArray, count: int) -> FloatArray:
    del count
    return cov


def _oas(cov: FloatArray, count: int) -> FloatArray:
    variance = np.einsum('tii->ti', cov)
    std = np.sqrt(variance)
    std = np.where(std > 0.0, std, 1.0)  # a zero-variance dimension is uncorrelated
    lam = oas_shrinkage(cov / std[:, :, None] / std[:, None, :], count)
    diagonal = variance[:, :, None] * np.eye(cov.shape[1])
    return (1.0 - lam)[:, None, None] * cov + lam[:, None, None] * diagonal


ESTIMATORS = {'sample': _sample, 'oas': _oas}
"""Covariance estimators by name (the ``covariance`` option)."""


def regularize_covariances(cov: FloatArray, count: int, *, covariance: str = 'sample',
                           min_variance: float = MIN_VARIANCE) -> FloatArray:
    """
    Apply the estimator and the variance floor of the module docstring.

    :param cov: unbiased sample covariances, shape ``(T, n, n)``.
    :param count: number of demonstrations behind them.
    :param covariance: a name in :data:`ESTIMATORS`.
    :param min_variance: relative eigenvalue floor, ``>= 0``.
    :return: symmetric positive definite covariances, shape ``(T, n, n)``.
    """
    if covariance not in ESTIMATORS:
        raise ValueError(f'covariance: {covariance!r} is not one of '
                         f'{", ".join(map(repr, ESTIMATORS))}')
    if not (np.isfinite(min_variance) and min_variance >= 0.0):
        raise ValueError(f'min_variance must be a non-negative number, got {min_variance}')
    cov = ESTIMATORS[covariance](symmetrize(np.asarray(cov, dtype=np.float64)), count)
    scale = np.maximum(np.einsum('tii->ti', cov).max(axis=1), 1e-300)
    floor = np.maximum(min_variance * scale, ABSOLUTE_MIN_VARIANCE)[:, None]
    eigenvalues, vectors = np.linalg.eigh(cov)
    if np.all(eigenvalues >= floor):
        return cov
    eigenvalues = np.maximum(eigenvalues, floor)
    return symmetrize((vectors * eigenvalues[:, None, :]) @ np.swapaxes(vectors, 1, 2))


class TargetEstimator:
    """
    Running per-step Gaussian estimate of demonstrated states.

    :param horizon: ``T``.
    :param n_state: ``n``.
    """

    def __init__(self, horizon: int, n_state: int):
        if horizon < 2 or n_state < 1:
            raise ValueError(f'need horizon >= 2 and n_state >= 1, got {horizon}, {n_state}')
        self.horizon = horizon
        self.n_state = n_state
        self.reset()

    def reset(self) -> None:
        """Forget all demonstrations."""
        self.count = 0
        self._mean = np.zeros((self.horizon, self.n_state))
        self._scatter = np.zeros((self.horizon, self.n_state, self.n_state))

    def add(self, states: FloatArray) -> None:
        """
        Add one demonstration (Welford update; earlier data are not revisited).

        :param states: shape ``(T, n)``.
        :raises ValueError: on a wrong shape or non-finite values (nothing is changed).
        """
        states = as_float_array(states, 'demonstration', (self.horizon, self.n_state))
        self.count += 1
        delta = states - self._mean
        self._mean += delta / self.count
        self._scatter += delta[:, :, None] * (states - self._mean)[:, None, :]

    def remove(self, states: FloatArray) -> None:
        """
        Remove a demonstration that was added before (for a ring buffer).

        :param states: shape ``(T, n)``, exactly as it was added.
        """
        states = as_float_array(states, 'demonstration', (self.horizon, self.n_state))
        if self.count == 0:
            raise ValueError('no demonstration to remove')
        if self.count == 1:
            self.reset()
            return
        old_mean = (self.count * self._mean - states) / (self.count - 1)
        self._scatter -= (states - old_mean)[:, :, None] * (states - self._mean)[:, None, :]
        self._scatter = symmetrize(self._scatter)
        self._mean = old_mean
        self.count -= 1

    @property
    def sample_mean(self) -> FloatArray:
        """Shape ``(T, n)``."""
        return self._mean.copy()

    @property
    def sample_cov(self) -> FloatArray:
        """Unbiased sample covariance, shape ``(T, n, n)`` (zeros for one sample)."""
        return symmetrize(self._scatter / max(self.count - 1, 1))

    def targets(self, *, covariance: str = 'sample',
                min_variance: float = MIN_VARIANCE) -> GaussianSequence:
        """Return the regularised target distributions (module docstring)."""
        if self.count == 0:
            raise ValueError('no demonstrations yet')
        cov = regularize_covariances(self.sample_cov, self.count, covariance=covariance,
                                     min_variance=min_variance)
        return GaussianSequence(self._mean.copy(), cov, self.count)


def estimate_targets(states: FloatArray, *, covariance: str = 'sample',
                     min_variance: float = MIN_VARIANCE) -> GaussianSequence:
    """
    Target Gaussians from a batch of demonstrations.

    :param states: shape ``(N, T, n)``, ``N >= 1``.
    :return: ``q_t`` for ``t = 1..T``.
    """
    states = as_float_array(states, 'states', (None, None, None))
    if states.shape[0] < 1:
        raise ValueError('states: need at least one demonstration')
    estimator = TargetEstimator(states.shape[1], states.shape[2])
    for demo in states:
        estimator.add(demo)
    return estimator.targets(covariance=covariance, min_variance=min_variance)


def reachable_targets(targets: GaussianSequence,
                      dynamics: LinearGaussianDynamics) -> GaussianSequence:
    """
    Raise each covariance of steps ``t >= 2`` to at least the per-step noise ``Sigma_dyn``.

    In ``Sigma_dyn``-whitened coordinates every eigenvalue below 1 becomes 1 (directions
    without noise are left as they are); means are unchanged.
    """
    factor = dynamics.noise_factor
    if factor is None:
        return targets
    root, inverse = factor                                      # noise = root root'
    cov = targets.cov.copy()
    whitened = symmetrize(inverse @ cov[1:] @ inverse.T)        # (T-1, r, r)
    lift = kernels.noise_floor_lift(whitened)
    cov[1:] = symmetrize(cov[1:] + root @ lift @ root.T)
    # a positive definite covariance plus a positive semi-definite lift: no check needed
    return GaussianSequence.trusted(targets.mean, cov, targets.samples)
