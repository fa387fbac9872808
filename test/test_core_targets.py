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
"""Target estimation: incremental equals batch, shrinkage and floor."""

from hypothesis import given, strategies as st
from irl_msd_ros.core.targets import (
    estimate_targets, oas_shrinkage, regularize_covariances, TargetEstimator)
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
