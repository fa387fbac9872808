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
"""MaxCausalEnt-IRL: gradient vs finite differences, dual vs expert log-likelihood."""

from irl_msd_ros.core.expert import sample_demonstrations
from irl_msd_ros.core.maxent_irl import maxent_irl, MaxEntProblem, time_basis
from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.core.targets import estimate_targets, reachable_targets
import numpy as np
import pytest


def config(**options):
    return SolverConfig.from_mapping({'method': 'maxcausalent', 'matching': 'full',
                                      **options})


def problem(task, expert, **options):
    return MaxEntProblem(task.dynamics(), task.initial_mean, task.initial_cov,
                         expert.marginals, np.diag(task.action_cost), config(**options),
                         projection=task.projection)


def random_parameters(prob, rng):
    L, g = prob.initial_parameters(1.0)
    L = np.tril(L + 0.1 * rng.standard_normal(L.shape))
    return L, g + rng.standard_normal(g.shape)


@pytest.mark.parametrize('options', [{}, {'matching': 'positions'}, {'matching': 'task'},
                                     {'basis': 8}])
def test_gradient_matches_finite_differences(task, expert, options):
    rng = np.random.default_rng(1)
    prob = problem(task, expert, **options)
    L, g = random_parameters(prob, rng)
    ev = prob.evaluate(L, g)
    for _ in range(6):
        dL = np.tril(rng.standard_normal(L.shape))
        dg = rng.standard_normal(g.shape)
        eps = 1e-6
        plus = prob.evaluate(L + eps * dL, g + eps * dg, gradient=False).dual
        minus = prob.evaluate(L - eps * dL, g - eps * dg, gradient=False).dual
        numeric = (plus - minus) / (2 * eps)
        analytic = np.sum(ev.grad_L * dL) + np.sum(ev.grad_g * dg)
        assert analytic == pytest.approx(numeric, rel=1e-5, abs=1e-6 * abs(ev.dual))


def expert_log_likelihood(policy, expert):
    """E_q[sum_t log pi_t(a_t | s_t)] under the expert's exact joint distribution."""
    q, E = expert.marginals, expert.policy
    total = 0.0
    for t in range(q.horizon - 1):
        dK = E.K[t] - policy.K[t]
        dk = E.k[t] - policy.k[t]
        precision = np.linalg.inv(policy.cov[t])
        mean = dK @ q.mean[t] + dk
        quad = mean @ precision @ mean + np.trace(precision @ dK @ q.cov[t] @ dK.T)
        m = precision.shape[0]
        total += -0.5 * (m * np.log(2 * np.pi) + np.linalg.slogdet(policy.cov[t])[1] + quad)
    return total


def expert_action_cost(task, expert):
    q, E = expert.marginals, expert.policy
    H = np.diag(task.action_cost)
    total = 0.0
    for t in range(q.horizon - 1):
        mean = E.K[t] @ q.mean[t] + E.k[t]
        total += mean @ H @ mean + np.trace(H @ E.K[t] @ q.cov[t] @ E.K[t].T)
    return total


def test_dual_is_negative_expert_log_likelihood(task, expert):
    rng = np.random.default_rng(2)
    prob = problem(task, expert)
    constant = expert_action_cost(task, expert)
    for _ in range(3):
        L, g = random_parameters(prob, rng)
        ev = prob.evaluate(L, g)
        likelihood = expert_log_likelihood(ev.policy, expert)
        assert ev.dual == pytest.approx(-likelihood - constant, rel=1e-9)


def test_descent_improves_and_step_rule(task, expert):
    result = maxent_irl(task.dynamics(), task.initial_mean, task.initial_cov,
                        expert.marginals, np.diag(task.action_cost),
                        config(max_iterations=300), true_reward=task.true_reward())
    dual = np.array(result.history['dual'])
    assert np.all(np.diff(dual) <= 0)
    rates = np.array(result.history['step_size'])
    accepted = np.array(result.history['accepted'][1:])
    ratio = rates[1:] / rates[:-1]
    np.testing.assert_allclose(ratio[accepted], 1.01)
    np.testing.assert_allclose(ratio[~accepted], 0.5)
    reward = np.array(result.history['expected_true_reward'])
    assert reward[-1] > reward[0]
    assert np.all(result.state_cost[0] == 0) and np.all(result.state_linear[0] == 0)


def test_time_basis_is_normalised_and_skips_step_one():
    phi = time_basis(50, 6)
    assert phi.shape == (50, 6)
    np.testing.assert_allclose(phi.sum(axis=0), 1.0)
    assert np.all(phi[0] == 0)
    plain = time_basis(5, 0)
    np.testing.assert_array_equal(plain[1:], np.eye(4))


@pytest.mark.parametrize('seed', [0, 2])
@pytest.mark.parametrize('matching', ['full', 'positions'])
def test_from_samples_the_solution_stays_finite(task, expert, seed, matching):
    """
    Keep the dual bounded and the controller finite from 20 samples.

    The uninfluenced features are dropped and the targets lifted to the dynamics noise
    (README, suite).
    """
    samples = estimate_targets(sample_demonstrations(expert, 20, seed=seed).states)
    dynamics = task.dynamics()
    result = maxent_irl(dynamics, task.initial_mean, task.initial_cov,
                        reachable_targets(samples, dynamics), np.diag(task.action_cost),
                        config(matching=matching, max_iterations=2000),
                        true_reward=task.true_reward())
    assert result.status in ('max_iterations', 'converged')
    assert np.all(np.isfinite(result.reward.M))
    dual = np.array(result.history['dual'])
    assert np.all(np.diff(dual) <= 0) and dual[-1] > -1e6
    gap = (expert.expected_reward - result.history['expected_true_reward'][-1]) / \
        abs(expert.expected_reward)
    assert 0 <= gap < 1.0


def test_uninfluenced_features_are_dropped(task, expert):
    """Step 1, and the positions at step 2, carry no MaxCausalEnt features."""
    prob = problem(task, expert)
    assert np.all(prob.mask[0] == 0)
    np.testing.assert_array_equal(prob.mask[1], [0, 0, 0, 1, 1, 1])
    assert np.all(prob.mask[2:] == 1)
    R, r = prob.reward_terms(*prob.initial_parameters())
    assert np.all(R[1, :3, :] == 0) and np.all(R[1, :, :3] == 0) and np.all(r[1, :3] == 0)


def test_reachable_targets_floor_at_the_dynamics_noise(task, expert):
    samples = estimate_targets(sample_demonstrations(expert, 5, seed=1).states)
    dynamics = task.dynamics()
    lifted = reachable_targets(samples, dynamics)
    root = np.linalg.cholesky(dynamics.noise)
    inverse = np.linalg.inv(root)
    whitened = inverse @ lifted.cov[1:] @ inverse.T
    assert np.linalg.eigvalsh(whitened).min() >= 1.0 - 1e-9
    np.testing.assert_array_equal(lifted.mean, samples.mean)
    np.testing.assert_array_equal(lifted.cov[0], samples.cov[0])
    # known statistics are reachable already: (almost) unchanged
    known = reachable_targets(expert.marginals, dynamics)
    np.testing.assert_allclose(known.cov, expert.marginals.cov, rtol=1e-6, atol=1e-9)


def test_invalid_options():
    with pytest.raises(ValueError, match='learning_rate'):
        config(learning_rate=0.0)
    with pytest.raises(ValueError, match='basis'):
        config(basis=-1)
