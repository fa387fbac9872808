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
IRL-MSD against the reference numbers of irl-msd-math.md sections 6 and 7.

The numbers come from an independent reference implementation of the math file.
"""

from irl_msd_ros.core.expert import sample_demonstrations
from irl_msd_ros.core.extraction import extract_goals
from irl_msd_ros.core.irl_msd import (
    irl_msd, msd_reward, MsdOptions, reference_policy)
from irl_msd_ros.core.lqg import soft_backward_pass, state_marginals
from irl_msd_ros.core.targets import estimate_targets
from irl_msd_ros.core.types import GaussianSequence
import numpy as np
import pytest
import scipy.stats

TRUE_GOALS = {25: np.array([10.0, -5.0, 3.0]), 50: np.array([20.0, 5.0, -4.0])}


def solve(task, targets, **options):
    return irl_msd(task.dynamics(), task.initial_mean, task.initial_cov, targets,
                   MsdOptions(**options), true_reward=task.true_reward())


def gaps(result, expert):
    values = np.array(result.history['expected_true_reward'])
    return (expert.expected_reward - values) / abs(expert.expected_reward)


def goals(result, task):
    return extract_goals(result.state_cost, result.state_linear, task.projection)


def test_msd_reward_is_log_density_difference(task, expert):
    """r = alpha log q0(a|s) + log q(s) - log p(s) - 1, pointwise (eq. 4.3)."""
    rng = np.random.default_rng(0)
    dyn = task.dynamics()
    T, n, m = task.horizon, task.n_state, task.joints
    alpha = 0.7
    # a reference policy with state feedback, as in MSD-ACL
    ref = soft_backward_pass(dyn, task.true_reward(), 1.0).policy
    p = state_marginals(dyn, reference_policy(T, n, m, 10.0), task.initial_mean,
                        task.initial_cov)
    q = expert.marginals
    reward = msd_reward(q, p, ref, alpha=alpha, clip=False)
    states = q.mean + rng.standard_normal((5, T, n))
    actions = rng.standard_normal((5, T - 1, m))
    expected = np.zeros((5, T))
    for t in range(T):
        expected[:, t] = (scipy.stats.multivariate_normal(q.mean[t], q.cov[t]).logpdf(states[:, t])
                          - scipy.stats.multivariate_normal(p.mean[t], p.cov[t]).logpdf(
                              states[:, t]) - 1.0)
        if t < T - 1:
            mean_a = states[:, t] @ ref.K[t].T + ref.k[t]
            expected[:, t] += alpha * np.array([
                scipy.stats.multivariate_normal(mean_a[i], ref.cov[t]).logpdf(actions[i, t])
                for i in range(5)])
    np.testing.assert_allclose(reward.evaluate(states, actions), expected, rtol=1e-9,
                               atol=1e-6)


def test_literal_msd_reg_first_iterate_then_divergence(task, expert):
    first = goals(solve(task, expert.marginals, sigma0_sq=1e3, step='literal',
                        max_iterations=1), task)
    assert first.goals_task[24, 0] == pytest.approx(10.00202, abs=1e-3)
    assert first.goals_task[49, 0] == pytest.approx(19.99888, abs=1e-3)
    result = solve(task, expert.marginals, sigma0_sq=1e3, step='literal', max_iterations=8)
    g = gaps(result, expert)
    assert g[1] == pytest.approx(0.12325, abs=1e-4)
    # iteration 2 is already several times worse, and the error then grows without bound
    # (the reference reports ~2.3e3 at iteration 2 itself: see README)
    assert g[2] > 4 * g[1]
    assert g[-1] > 1e6


@pytest.mark.parametrize('sigma0_sq,stable,unstable', [(1e4, 0.125, 0.135),
                                                       (1e3, 0.13, 0.145)])
def test_damping_threshold_matches_reference_eigenvalue(task, expert, sigma0_sq, stable,
                                                        unstable):
    """Fixed damping converges below 2/(1 - lambda_min): 0.132 (1e4), 0.139 (1e3)."""
    converging = solve(task, expert.marginals, sigma0_sq=sigma0_sq, step='fixed',
                       damping=stable, max_iterations=600)
    assert converging.converged
    oscillating = solve(task, expert.marginals, sigma0_sq=sigma0_sq, step='fixed',
                        damping=unstable, max_iterations=600)
    assert not oscillating.converged
    assert oscillating.history['residual'][-1] > 0.1


@pytest.mark.parametrize('sigma0_sq,gap,tolerance', [
    (1e3, 0.181, 0.005), (1e4, 0.0362, 0.001), (1e5, 0.0229, 0.001)])
@pytest.mark.parametrize('step', ['adaptive', 'fixed'])
def test_stabilised_msd_reg_fixed_point(task, expert, sigma0_sq, gap, tolerance, step):
    result = solve(task, expert.marginals, sigma0_sq=sigma0_sq, step=step,
                   max_iterations=2000)
    assert result.converged, result.status
    assert gaps(result, expert)[-1] == pytest.approx(gap, abs=0.001)
    g = goals(result, task)
    for step_index, true in TRUE_GOALS.items():
        np.testing.assert_allclose(g.goals_task[step_index - 1], true, rtol=tolerance)
    # sparsity: the task-space weight stands out at the via points
    others = np.delete(g.weight_trace, [24, 49])
    assert g.weight_trace[24] >= 50 * np.median(others)
    assert g.weight_trace[49] >= 50 * np.median(others)
    assert g.critical_steps == (25, 50)


def test_adaptive_step_never_increases_the_objective(task, expert):
    result = solve(task, expert.marginals, sigma0_sq=1e4, max_iterations=300)
    objective = np.array(result.history['objective'])
    assert not any(result.history['fallback'])
    assert np.all(np.diff(objective) <= 1e-12 * np.abs(objective[1:]))
    # and it ends where the fixed damping ends (the fixed point does not depend on beta)
    fixed = solve(task, expert.marginals, sigma0_sq=1e4, step='fixed', max_iterations=2000)
    np.testing.assert_allclose(result.state_linear, fixed.state_linear, rtol=1e-5,
                               atol=1e-6 * np.abs(fixed.state_linear).max())


@pytest.mark.parametrize('seed', [0, 1])
def test_adaptive_step_on_sampled_full_state_targets(task, expert, seed):
    """Clipping acts at this fixed point: the rule falls back to damping and still converges."""
    targets = estimate_targets(sample_demonstrations(expert, 7, seed=seed).states)
    adaptive = solve(task, targets, sigma0_sq=1e4, max_iterations=2000)
    fixed = solve(task, targets, sigma0_sq=1e4, step='fixed', max_iterations=2000)
    assert adaptive.converged and fixed.converged
    np.testing.assert_allclose(adaptive.state_linear, fixed.state_linear, rtol=1e-4,
                               atol=1e-5 * np.abs(fixed.state_linear).max())
    objective = np.array(adaptive.history['objective'])
    monotone = ~np.array(adaptive.history['fallback'][1:])
    assert np.all(np.diff(objective)[monotone] <= 1e-12 * np.abs(objective[1:][monotone]))


@pytest.mark.parametrize('count,ignore_velocities', [(None, False), (7, True), (7, False),
                                                     (20, True)])
def test_anderson_reaches_the_same_fixed_point_faster(task, expert, count,
                                                      ignore_velocities):
    targets = expert.marginals if count is None else estimate_targets(
        sample_demonstrations(expert, count, seed=0).states)
    fixed = solve(task, targets, sigma0_sq=1e4, step='fixed',
                  ignore_velocities=ignore_velocities, max_iterations=3000)
    anderson = solve(task, targets, sigma0_sq=1e4, step='anderson',
                     ignore_velocities=ignore_velocities)
    assert anderson.converged and fixed.converged
    assert anderson.iterations < fixed.iterations / 3
    np.testing.assert_allclose(anderson.state_linear, fixed.state_linear, rtol=1e-5,
                               atol=1e-6 * np.abs(fixed.state_linear).max())
    with pytest.raises(ValueError, match='msd-reg only'):
        MsdOptions(method='msd-acl', step='anderson')


def test_first_literal_iterate_is_sparser_than_fixed_point(task, expert):
    literal = goals(solve(task, expert.marginals, sigma0_sq=1e3, step='literal',
                          max_iterations=1), task)
    ratio = literal.weight_trace[24] / np.median(np.delete(literal.weight_trace, [24, 49]))
    assert ratio < 50  # about 16x in the reference


def test_msd_acl_reaches_expert_within_one_percent(task, expert):
    result = solve(task, expert.marginals, method='msd-acl', sigma0_sq=1e3,
                   max_iterations=50)
    g = gaps(result, expert)
    assert np.any(np.abs(g) < 0.01)
    assert int(np.argmax(np.abs(g) < 0.01)) <= 50
    assert result.status in ('max_iterations', 'converged')
    # from iteration 2 on the state mismatch falls steadily
    mismatch = np.array(result.history['state_mismatch'])
    assert np.all(np.diff(mismatch[2:]) < 0)


def test_warm_start_continues_where_it_stopped(task, expert):
    full = solve(task, expert.marginals, sigma0_sq=1e4, max_iterations=2000)
    part = solve(task, expert.marginals, sigma0_sq=1e4, max_iterations=20)
    assert not part.converged
    rest = irl_msd(task.dynamics(), task.initial_mean, task.initial_cov, expert.marginals,
                   MsdOptions(sigma0_sq=1e4, max_iterations=2000), warm_start=part.state)
    assert rest.converged
    assert rest.iterations < full.iterations
    np.testing.assert_allclose(rest.state_linear, full.state_linear, rtol=1e-5,
                               atol=1e-6 * np.abs(full.state_linear).max())


def test_seven_samples_positions_only_recover_goals(task, expert):
    """With 7 samples, matching positions only gives goals within 5% (>= 18 of 20 sets)."""
    good = 0
    for seed in range(20):
        demos = sample_demonstrations(expert, 7, seed=seed)
        result = solve(task, estimate_targets(demos.states), sigma0_sq=1e4,
                       ignore_velocities=True)
        g = goals(result, task)
        errors = [np.linalg.norm(g.goals_task[s - 1] - true) / np.linalg.norm(true)
                  for s, true in TRUE_GOALS.items()]
        good += max(errors) < 0.05
    assert good >= 18


@pytest.mark.parametrize('kwargs,message', [
    ({'method': 'msd-xyz'}, 'unknown method'),
    ({'step': 'big'}, 'unknown step rule'),
    ({'sigma0_sq': -1.0}, 'sigma0_sq'),
    ({'alpha': float('nan')}, 'alpha'),
    ({'damping': 2.0}, 'damping'),
    ({'max_iterations': -3}, 'max_iterations'),
])
def test_invalid_options(kwargs, message):
    with pytest.raises(ValueError, match=message):
        MsdOptions(**kwargs)


def test_invalid_targets(task, expert):
    q = expert.marginals
    dyn = task.dynamics()
    with pytest.raises(ValueError, match='dimension'):
        irl_msd(dyn, task.initial_mean, task.initial_cov, q.marginal(np.arange(3)))
    with pytest.raises(ValueError, match='NaN'):
        GaussianSequence(np.where(np.arange(6) == 2, np.nan, q.mean), q.cov)
    bad = q.cov.copy()
    bad[10] = -np.eye(6)
    with pytest.raises(ValueError, match='positive definite'):
        irl_msd(dyn, task.initial_mean, task.initial_cov, GaussianSequence(q.mean, bad))
    with pytest.raises(ValueError, match='shape'):
        GaussianSequence(q.mean, q.cov[:-1])
    with pytest.raises(ValueError, match='horizon'):
        irl_msd(dyn, task.initial_mean, task.initial_cov, q,
                true_reward=_short_reward(task))


def _short_reward(task):
    from irl_msd_ros.core.task import task_from_dict, DEFAULT_TASK_DICT
    return task_from_dict(dict(DEFAULT_TASK_DICT, horizon=60)).true_reward()
