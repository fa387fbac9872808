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

Per step ``t`` the demonstrated states give a sample mean and the unbiased sample
covariance ``C_t``.  With few demonstrations (the thesis uses 7 for a 6-dimensional
state) ``C_t`` is noisy and can be singular, so it is regularised in two documented steps:

1. **Shrinkage toward the diagonal** (``shrinkage``): ``(1 - lam) C + lam diag(C)``, i.e.
   the correlations are shrunk toward zero while every variance is kept.  ``'oas'``
   chooses ``lam`` by the Oracle Approximating Shrinkage formula (Chen, Wiesel, Eldar and
   Hero, IEEE TSP 2010) applied to the correlation matrix, which needs only ``C`` and
   ``N``: it is ``1`` for ``N = 1`` and falls off like ``1/N``.  A float fixes ``lam``;
   ``0`` or ``'none'`` keeps the sample covariance.
2. **A variance floor**: every eigenvalue is raised to at least ``min_variance`` (1e-9)
   times the largest variance of that step, and to at least ``ABSOLUTE_MIN_VARIANCE``
   (1e-12, in squared state units: no information below numerical resolution), so that
   zero-variance dimensions (identical demonstrations, a fixed initial state) stay
   invertible with a finite precision.

:class:`TargetEstimator` keeps Welford running sums, so adding one demonstration costs
``O(T n^2)`` and never revisits earlier ones (the online inference node uses it).
"""

import numpy as np

from irl_msd_ros.core.types import as_float_array, FloatArray, GaussianSequence, symmetrize

ABSOLUTE_MIN_VARIANCE = 1e-12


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


def regularize_covariances(cov: FloatArray, count: int, *, shrinkage='oas',
                           min_variance: float = 1e-9) -> FloatArray:
    """
    Apply the shrinkage and the variance floor of the module docstring.

    :param cov: sample covariances, shape ``(T, n, n)``.
    :param count: number of demonstrations behind them.
    :param shrinkage: ``'oas'``, ``'none'`` or a float in ``[0, 1]``.
    :param min_variance: relative eigenvalue floor, ``>= 0``.
    :return: symmetric positive definite covariances, shape ``(T, n, n)``.
    """
    if not (np.isfinite(min_variance) and min_variance >= 0.0):
        raise ValueError(f'min_variance must be a non-negative number, got {min_variance}')
    cov = symmetrize(np.asarray(cov, dtype=np.float64))
    variance = np.einsum('tii->ti', cov)
    scale = np.maximum(variance.max(axis=1), 1e-300)
    if isinstance(shrinkage, str):
        if shrinkage == 'oas':
            std = np.sqrt(variance)
            std = np.where(std > 0.0, std, 1.0)  # a zero-variance dimension is uncorrelated
            correlation = cov / std[:, :, None] / std[:, None, :]
            lam = oas_shrinkage(correlation, count)
        elif shrinkage == 'none':
            lam = np.zeros(cov.shape[0])
        else:
            raise ValueError(f"shrinkage must be 'oas', 'none' or a number in [0, 1], "
                             f'got {shrinkage!r}')
    else:
        value = float(shrinkage)
        if not 0.0 <= value <= 1.0:
            raise ValueError(f'shrinkage must be in [0, 1], got {shrinkage}')
        lam = np.full(cov.shape[0], value)
    diagonal = variance[:, :, None] * np.eye(cov.shape[1])
    shrunk = (1.0 - lam)[:, None, None] * cov + lam[:, None, None] * diagonal
    eigenvalues, vectors = np.linalg.eigh(shrunk)
    floor = np.maximum(min_variance * scale, ABSOLUTE_MIN_VARIANCE)[:, None]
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

    def targets(self, *, shrinkage='oas', min_variance: float = 1e-9) -> GaussianSequence:
        """The regularised target distributions (module docstring)."""
        if self.count == 0:
            raise ValueError('no demonstrations yet')
        cov = regularize_covariances(self.sample_cov, self.count, shrinkage=shrinkage,
                                     min_variance=min_variance)
        return GaussianSequence(self._mean.copy(), cov)


def estimate_targets(states: FloatArray, *, shrinkage='oas',
                     min_variance: float = 1e-9) -> GaussianSequence:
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
    return estimator.targets(shrinkage=shrinkage, min_variance=min_variance)
