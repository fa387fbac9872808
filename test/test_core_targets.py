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
"""Target estimation: incremental equals batch, shrinkage and floor, the noise raise."""

from hypothesis import given, strategies as st
from irl_msd_ros.core.containers import GaussianSequence, LinearGaussianDynamics
from irl_msd_ros.core.targets import (
    estimate_targets, oas_shrinkage, reachable_targets, regularize_covariances,
    TargetEstimator)
import numpy as np
import pytest


@given(seed=st.integers(0, 2**32 - 1), count=st.integers(2, 12))
def test_incremental_equals_batch(seed, count):
    rng = np.random.default_rng(seed)
    states = rng.standard_normal((count, 5, 3)) * [1.0, 10.0, 0.1] + 3.0
    estimator = TargetEstimator(5, 3)
    for demo in states:
        estimator.add(demo)
    np.testing.assert_allclose(estimator.sample_mean, states.mean(axis=0), atol=1e-12)
    expected = np.stack([np.cov(states[:, t].T) for t in range(5)])
    np.testing.assert_allclose(estimator.sample_cov, expected, rtol=1e-9, atol=1e-12)
    # removing the first demonstration equals never having added it
    estimator.remove(states[0])
    np.testing.assert_allclose(estimator.sample_mean, states[1:].mean(axis=0), atol=1e-10)
    if count > 2:
        expected = np.stack([np.cov(states[1:, t].T) for t in range(5)])
        np.testing.assert_allclose(estimator.sample_cov, expected, rtol=1e-8, atol=1e-10)


def test_estimators_keep_variances_and_are_positive_definite():
    rng = np.random.default_rng(0)
    states = rng.standard_normal((4, 3, 6))  # fewer samples than dimensions: singular
    raw = TargetEstimator(3, 6)
    for demo in states:
        raw.add(demo)
    assert np.linalg.matrix_rank(raw.sample_cov[0]) < 6
    for covariance in ('sample', 'oas'):
        q = estimate_targets(states, covariance=covariance)
        np.testing.assert_allclose(np.einsum('tii->ti', q.cov),
                                   np.einsum('tii->ti', raw.sample_cov), rtol=1e-6)
        assert np.all(np.linalg.eigvalsh(q.cov)[:, 0] > 0)
    # the default is the unbiased sample covariance (floored only where singular)
    full = rng.standard_normal((40, 3, 6))
    plain = estimate_targets(full)
    np.testing.assert_allclose(plain.cov, np.stack([np.cov(full[:, t].T) for t in range(3)]),
                               rtol=1e-10)


def test_oas_intensity_falls_with_more_samples():
    rng = np.random.default_rng(1)
    values = []
    for count in (5, 50, 500):
        x = rng.standard_normal((count, 1, 4)) @ np.array(
            [[1, .5, 0, 0], [0, 1, .3, 0], [0, 0, 1, .2], [0, 0, 0, 1.]])
        cov = np.cov(x[:, 0].T)[None]
        sd = np.sqrt(np.diag(cov[0]))
        values.append(float(oas_shrinkage(cov / np.outer(sd, sd), count)[0]))
    assert values[0] > values[1] > values[2] >= 0


def test_variance_floor_for_identical_demonstrations():
    states = np.ones((5, 4, 2))
    q = estimate_targets(states)
    assert np.all(np.linalg.eigvalsh(q.cov) > 0)


def test_invalid_inputs():
    estimator = TargetEstimator(4, 2)
    with pytest.raises(ValueError, match='shape'):
        estimator.add(np.zeros((3, 2)))
    with pytest.raises(ValueError, match='NaN'):
        estimator.add(np.full((4, 2), np.nan))
    assert estimator.count == 0
    with pytest.raises(ValueError, match='no demonstrations'):
        estimator.targets()
    with pytest.raises(ValueError, match='covariance'):
        regularize_covariances(np.eye(2)[None], 3, covariance='lots')


@pytest.mark.parametrize('position_noise', [0.0, 0.3])
def test_reachable_targets_raise_covariances_to_the_dynamics_noise(position_noise):
    """Whitened by the noise, ``R^+ Sigma_t R^+' >= I`` from step 2 on; the rest is kept."""
    rng = np.random.default_rng(8)
    n = 4
    noise = np.diag([position_noise, position_noise, 0.5, 2.0])
    dynamics = LinearGaussianDynamics(np.eye(n), np.ones((n, 2)), np.zeros(n), noise)
    root, inverse = dynamics.noise_factor
    np.testing.assert_allclose(root @ root.T, noise, atol=1e-14)
    np.testing.assert_allclose(inverse @ root, np.eye(root.shape[1]), atol=1e-12)
    assert not root.flags.writeable and dynamics.noise_factor[0] is root   # computed once
    samples = rng.standard_normal((6, 5, n)) * np.array([1.0, 1.0, 0.1, 3.0])
    targets = estimate_targets(samples)
    raised = reachable_targets(targets, dynamics)
    np.testing.assert_array_equal(raised.mean, targets.mean)
    np.testing.assert_array_equal(raised.cov[0], targets.cov[0])
    for cov, before in zip(raised.cov[1:], targets.cov[1:]):
        # at least the noise where it has any, never below what was there
        assert np.linalg.eigvalsh(inverse @ cov @ inverse.T)[0] > 1.0 - 1e-12
        assert np.linalg.eigvalsh(cov - before)[0] > -1e-12
        if position_noise > 0:
            assert np.linalg.eigvalsh(cov - noise)[0] > -1e-12
    wide = GaussianSequence(targets.mean, targets.cov + 10.0 * np.eye(n))
    np.testing.assert_allclose(reachable_targets(wide, dynamics).cov, wide.cov, rtol=1e-14)


def test_reachable_targets_without_noise_are_the_targets():
    dynamics = LinearGaussianDynamics(np.eye(2), np.ones((2, 1)), np.zeros(2),
                                      np.zeros((2, 2)))
    assert dynamics.noise_factor is None
    targets = estimate_targets(np.random.default_rng(1).standard_normal((4, 3, 2)))
    assert reachable_targets(targets, dynamics) is targets


def test_targets_carry_how_many_demonstrations_they_come_from():
    # the covariance support weighs the spread's differences against the sampling noise
    # of this many demonstrations; every derived sequence keeps the count
    rng = np.random.default_rng(1)
    states = rng.standard_normal((7, 4, 2))
    targets = estimate_targets(states)
    assert targets.samples == 7
    estimator = TargetEstimator(4, 2)
    for demo in states:
        estimator.add(demo)
    estimator.remove(states[0])
    assert estimator.targets().samples == 6
    noise = LinearGaussianDynamics(A=np.eye(2), B=np.eye(2)[:, :1], b=np.zeros(2),
                                   noise=np.diag([1e3, 1e3]))
    assert reachable_targets(targets, noise).samples == 7
    assert targets.marginal(np.array([0])).samples == 7
    assert targets.project(np.ones((1, 2))).samples == 7
    assert GaussianSequence(targets.mean, targets.cov).samples is None
    for bad in (0, -3, 2.5, True, '7'):
        with pytest.raises(ValueError, match='samples'):
            GaussianSequence(targets.mean, targets.cov, bad)
