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
"""LQG passes against closed-form truths: DARE, entropy identity, Monte Carlo."""

from hypothesis import given, strategies as st
from irl_msd_ros.core import kernels
from irl_msd_ros.core.containers import LinearGaussianDynamics, QuadraticReward
from irl_msd_ros.core.expert import simulate
from irl_msd_ros.core.lqg import (
    expected_return, expected_rewards, expected_value, hard_backward_pass, policy_entropies,
    soft_backward_pass, state_marginals)
import numpy as np
import pytest
import scipy.linalg


def random_system(rng, n, m):
    A = np.eye(n) + 0.1 * rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))
    b = 0.1 * rng.standard_normal(n)
    X = rng.standard_normal((n, n))
    return LinearGaussianDynamics(A, B, b, 0.01 * (X @ X.T) + 0.01 * np.eye(n))


def double_integrator(rng, n, m):
    """``n = 2m``: mostly zeros, which the kernels skip (positions, then velocities)."""
    eye, zero = np.eye(m), np.zeros((m, m))
    A = np.block([[eye, 0.1 * eye], [zero, eye]])
    B = np.vstack([zero, 0.1 * eye])
    X = rng.standard_normal((n, n))
    return LinearGaussianDynamics(A, B, np.zeros(n), 0.01 * (X @ X.T) + 0.01 * np.eye(n))


SYSTEMS = {'dense': random_system, 'double integrator': double_integrator}


def random_reward(rng, T, n, m, cross=True):
    X = rng.standard_normal((T, n, n))
    R = X @ np.swapaxes(X, 1, 2) + 0.1 * np.eye(n)
    Y = rng.standard_normal((T - 1, m, m))
    H = Y @ np.swapaxes(Y, 1, 2) + np.eye(m)
    # a cross term small enough to keep the joint (s, a) quadratic concave
    F = 0.1 * rng.standard_normal((T - 1, n, m)) if cross else None
    return QuadraticReward.from_terms(R, rng.standard_normal((T, n)), H, F=F,
                                      h=rng.standard_normal((T - 1, m)),
                                      c=rng.standard_normal(T))


@pytest.mark.parametrize('system', SYSTEMS)
@pytest.mark.parametrize('n,m', [(2, 1), (4, 2), (6, 3)])
def test_long_horizon_gains_match_dare(n, m, system):
    rng = np.random.default_rng(n)
    dyn = SYSTEMS[system](rng, n, m)
    X = rng.standard_normal((n, n))
    Q = X @ X.T + np.eye(n)
    Rc = np.eye(m) * 0.5
    T = 400
    reward = QuadraticReward.from_terms(np.broadcast_to(Q, (T, n, n)), np.zeros((T, n)),
                                        np.broadcast_to(Rc, (T - 1, m, m)))
    result = hard_backward_pass(
        LinearGaussianDynamics(dyn.A, dyn.B, np.zeros(n), dyn.noise), reward)
    P = scipy.linalg.solve_discrete_are(dyn.A, dyn.B, Q, Rc)
    K = -np.linalg.solve(Rc + dyn.B.T @ P @ dyn.B, dyn.B.T @ P @ dyn.A)
    np.testing.assert_allclose(result.P[0], P, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(result.policy.K[0], K, rtol=1e-7, atol=1e-9)
    # Riccati residual of the returned value matrix
    residual = dyn.A.T @ P @ dyn.A - P + Q - dyn.A.T @ P @ dyn.B @ np.linalg.solve(
        Rc + dyn.B.T @ P @ dyn.B, dyn.B.T @ P @ dyn.A)
    assert np.abs(residual).max() < 1e-8 * np.abs(P).max()


@given(seed=st.integers(0, 2**32 - 1), alpha=st.floats(0.1, 10.0))
def test_soft_and_hard_gains_are_equal(seed, alpha):
    rng = np.random.default_rng(seed)
    dyn = random_system(rng, 4, 2)
    reward = random_reward(rng, 6, 4, 2)
    hard = hard_backward_pass(dyn, reward)
    soft = soft_backward_pass(dyn, reward, alpha)
    np.testing.assert_allclose(soft.policy.K, hard.policy.K, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(soft.policy.k, hard.policy.k, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(soft.policy.cov, 0.5 * alpha * np.linalg.inv(soft.Q_aa),
                               rtol=1e-12)
    assert np.all(hard.policy.cov == 0.0)


@pytest.mark.parametrize('alpha', [0.5, 1.0, 3.0])
def test_soft_value_is_expected_reward_plus_causal_entropy(alpha):
    rng = np.random.default_rng(7)
    dyn = random_system(rng, 4, 2)
    reward = random_reward(rng, 8, 4, 2)
    m1, S1 = rng.standard_normal(4), 0.1 * np.eye(4)
    soft = soft_backward_pass(dyn, reward, alpha)
    marginals = state_marginals(dyn, soft.policy, m1, S1)
    returns = expected_rewards(reward, marginals, soft.policy).sum()
    entropy = policy_entropies(soft.policy).sum()
    np.testing.assert_allclose(expected_value(soft, m1, S1), returns + alpha * entropy,
                               rtol=1e-10)
    # and the hard value is the expected return of the hard controller
    hard = hard_backward_pass(dyn, reward)
    hard_marginals = state_marginals(dyn, hard.policy, m1, S1)
    np.testing.assert_allclose(expected_value(hard, m1, S1),
                               expected_rewards(reward, hard_marginals, hard.policy).sum(),
                               rtol=1e-10)
    np.testing.assert_allclose(expected_return(dyn, reward, hard.policy, m1, S1),
                               expected_value(hard, m1, S1), rtol=1e-10)


@pytest.mark.parametrize('system', SYSTEMS)
def test_forward_pass_and_expected_reward_match_monte_carlo(system):
    rng = np.random.default_rng(3)
    dyn = SYSTEMS[system](rng, 4, 2)
    reward = random_reward(rng, 10, 4, 2)
    m1, S1 = np.array([1.0, -1.0, 0.5, 0.0]), 0.2 * np.eye(4)
    policy = soft_backward_pass(dyn, reward, 1.0).policy
    marginals = state_marginals(dyn, policy, m1, S1)
    N = 40000
    demos = simulate(dyn, policy, m1, S1, N, np.random.default_rng(11))
    mean = demos.states.mean(axis=0)
    centred = demos.states - mean
    cov = np.einsum('nti,ntj->tij', centred, centred) / (N - 1)
    sd = np.sqrt(np.einsum('tii->ti', marginals.cov))
    # 5 standard errors of the mean / of a variance
    assert np.all(np.abs(mean - marginals.mean) < 5 * sd / np.sqrt(N))
    scale = sd[:, :, None] * sd[:, None, :]
    assert np.all(np.abs(cov - marginals.cov) < 5 * scale * np.sqrt(2.0 / N))
    sampled = reward.evaluate(demos.states, demos.actions).sum(axis=1)
    closed = expected_rewards(reward, marginals, policy).sum()
    assert abs(sampled.mean() - closed) < 5 * sampled.std() / np.sqrt(N)


@pytest.mark.parametrize('system', SYSTEMS)
@pytest.mark.parametrize('n, m', [(4, 2), (14, 7)])
def test_forward_pass_settles_at_the_stationary_lyapunov_solution(system, n, m):
    """A fixed stabilising gain: the marginals approach the closed-loop fixed point."""
    rng = np.random.default_rng(n)
    dyn = SYSTEMS[system](rng, n, m)
    P = scipy.linalg.solve_discrete_are(dyn.A, dyn.B, np.eye(n), np.eye(m))
    K = -np.linalg.solve(np.eye(m) + dyn.B.T @ P @ dyn.B, dyn.B.T @ P @ dyn.A)
    Acl = dyn.A + dyn.B @ K
    T = 3000
    k = 0.3 * np.ones(m)
    Y = rng.standard_normal((m, m))
    policy_cov = 0.01 * (Y @ Y.T)
    mean, cov, power = kernels.propagate(
        dyn.A, dyn.B, dyn.b, dyn.noise, np.repeat(K[None], T - 1, axis=0),
        np.repeat(k[None], T - 1, axis=0), np.repeat(policy_cov[None], T - 1, axis=0),
        rng.standard_normal(n), np.eye(n))
    stationary = scipy.linalg.solve_discrete_lyapunov(
        Acl, dyn.B @ policy_cov @ dyn.B.T + dyn.noise)
    fixed_point = np.linalg.solve(np.eye(n) - Acl, dyn.B @ k + dyn.b)
    assert np.abs(np.linalg.eigvals(Acl)).max() ** T < 1e-14   # transients have died out
    np.testing.assert_allclose(cov[-1], stationary, rtol=1e-9,
                               atol=1e-12 * np.abs(stationary).max())
    np.testing.assert_allclose(mean[-1], fixed_point, rtol=1e-9, atol=1e-12)
    assert np.array_equal(cov, np.swapaxes(cov, 1, 2))
    np.testing.assert_allclose(power[-1], np.trace(K @ stationary @ K.T), rtol=1e-9)


def test_rejects_reward_not_concave_in_action():
    rng = np.random.default_rng(0)
    dyn = random_system(rng, 2, 1)
    T = 3
    reward = QuadraticReward.from_terms(np.zeros((T, 2, 2)), np.zeros((T, 2)),
                                        -np.ones((T - 1, 1, 1)))
    with pytest.raises(ValueError, match='not positive definite'):
        hard_backward_pass(dyn, reward)


def test_rejects_mismatched_sizes():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match='dynamics'):
        hard_backward_pass(random_system(rng, 4, 2), random_reward(rng, 5, 4, 1))
