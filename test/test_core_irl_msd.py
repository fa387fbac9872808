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
IRL-MSD on the default task against reference numbers of an independent implementation.

The reference numbers (literal first iterate, damping threshold, stabilised fixed points)
come from an independent implementation of the same equations (``docs/math.md``); the
others are closed-form truths (the reward is a log-density difference, the split
formulation's mean path is the LQ tracking solution, both formulations share one fixed
point).
"""

from irl_msd_ros.core import irl_msd as irl_msd_module
from irl_msd_ros.core.containers import GaussianSequence
from irl_msd_ros.core.expert import sample_demonstrations
from irl_msd_ros.core.extraction import extract_goals
from irl_msd_ros.core.irl_msd import (irl_msd, make_problem, msd_reward, reference_policy,
                                      reference_terms, regulariser_terms)
from irl_msd_ros.core.lqg import soft_backward_pass, state_marginals
from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.core.targets import estimate_targets
import numpy as np
import pytest
import scipy.stats

TRUE_GOALS = {25: np.array([10.0, -5.0, 3.0]), 50: np.array([20.0, 5.0, -4.0])}


# the thesis' setting for these numbers: the full state, the coupled iteration and its
# eigenvalue floor and tolerance, every step's covariance matched (the default smooth clip
# gives the same fixed points: tested below)
THESIS = {'matching': 'full', 'exact_mean': False, 'clip': 'hard', 'clip_level': 1e-9,
          'tolerance': 1e-8, 'support': 'all', 'acl_step': 1.0}
DEFAULT_CLIP = {'clip': 'smooth', 'clip_level': 1e-3}


def solve(task, targets, **options):
    config = SolverConfig.from_mapping({**THESIS, **options})
    return irl_msd(task.dynamics(), task.initial_mean, task.initial_cov, targets, config,
                   projection=task.projection, true_reward=task.true_reward())


def gaps(result, expert):
    values = np.array(result.history['expected_true_reward'])
    return (expert.expected_reward - values) / abs(expert.expected_reward)


def goals(result, task, targets):
    return extract_goals(result.state_cost, result.state_linear, task.projection,
                         targets.mean, targets.cov)


def test_msd_reward_is_log_density_difference(task, expert):
    """Check r = alpha log q0(a|s) + log q(s) - log p(s) - 1 pointwise (eq. 4.3)."""
    rng = np.random.default_rng(0)
    dyn = task.dynamics()
    T, n, m = task.horizon, task.n_state, task.joints
    alpha = 0.7
    # a reference policy with state feedback, as in MSD-ACL
    ref = soft_backward_pass(dyn, task.true_reward(), 1.0).policy
    p = state_marginals(dyn, reference_policy(T, n, m, 10.0), task.initial_mean,
                        task.initial_cov)
    q = expert.marginals
    reward = msd_reward(q, p, ref, alpha=alpha)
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


@pytest.mark.parametrize('matching,step', [('full', 1.0), ('positions', 0.25)])
def test_msd_acl_is_the_thesis_moving_reference_iteration(task, expert, matching, step):
    """
    MSD-ACL's iterate ``i`` is the thesis' ``pi_i`` (docs/math.md section 6).

    The thesis' Algorithm 1 takes the reward ``alpha log pi_i + b F(p_i)``, the previous
    policy as reference (:func:`reference_terms`, :func:`build_reward`), here with the
    solver's clipped state terms ``F`` of the marginals ``p_i``; the solver keeps ``q0`` and
    sums the state terms.  Both rewards have the same soft policy at every iterate, and so
    the same gains, those of the hard controller too: ``alpha log pi_i`` is ``pi_i``'s own
    reward less its soft value's potential.
    """
    from irl_msd_ros.core.irl_msd import build_reward
    dyn, q, alpha = task.dynamics(), expert.marginals, 1.0
    T, n, m = task.horizon, task.n_state, task.joints
    config = SolverConfig.from_mapping({**THESIS, 'method': 'msd-acl', 'sigma0_sq': 1e3,
                                        'matching': matching, 'acl_step': step,
                                        'tolerance': 1e-300, **DEFAULT_CLIP})
    problem = make_problem(dyn, task.initial_mean, task.initial_cov, q, config)
    policy = reference_policy(T, n, m, 1e3)
    for iteration in range(1, 7):
        p = state_marginals(dyn, policy, task.initial_mean, task.initial_cov)
        S = problem.covariance_terms(p.cov)[0]
        lin = problem.linear_terms(S, p.mean @ problem.D.T)
        reward = build_reward(step * S, step * lin, np.zeros(T), problem.D,
                              reference_terms(policy, alpha, n), n)
        policy = soft_backward_pass(dyn, reward, alpha).policy
        result = irl_msd(dyn, task.initial_mean, task.initial_cov, q,
                         SolverConfig.from_mapping({'max_iterations': iteration}, base=config),
                         projection=task.projection)
        assert result.iterations == iteration
        ours_policy = soft_backward_pass(dyn, result.reward, alpha).policy
        for name in ('K', 'k', 'cov'):
            ours, thesis = getattr(ours_policy, name), getattr(policy, name)
            np.testing.assert_allclose(ours, thesis, rtol=1e-7, atol=1e-9 * np.abs(thesis).max())
        # the solver's reward keeps q0's action cost: its state terms are what is learned
        np.testing.assert_allclose(result.reward.M[:-1, n:-1, n:-1],
                                   np.broadcast_to(np.eye(m) * alpha / 2e3, (T - 1, m, m)),
                                   rtol=1e-12)


@pytest.mark.parametrize('suite_task', ['builtin', 'gen-07'])
def test_msd_acl_goals_are_its_summed_costs_at_every_via_point(suite_task):
    """
    On exact statistics MSD-ACL's goals lie within 0.01% of every via point, full state.

    Its goals are read from the summed state terms (docs/math.md section 6).  Read from
    the last update alone, as before 2026-12-24, with full matching every via-point goal
    of these tasks was undetermined (the update's weight there was rounding).
    """
    from irl_msd_ros.core.expert import make_expert
    from irl_msd_ros.core.inference import solve as solve_task, summarize
    from irl_msd_ros.evaluation.tasks import builtin_task, generated_task
    task = (builtin_task() if suite_task == 'builtin' else generated_task(7)).task
    q = make_expert(task).marginals
    config = SolverConfig(method='msd-acl', matching='full', max_iterations=30)
    found = summarize(task, q, solve_task(task, q, config), config)
    for via in task.via_points:
        error = np.linalg.norm(found.goals_task[via.step - 1] - via.goal)
        assert error < 1e-4 * np.linalg.norm(via.goal)
    assert set(found.critical_steps) == {via.step for via in task.via_points}


def test_regulariser_terms_are_computed_once_and_shared_read_only(task):
    """The cached ``alpha log q0`` of ``N(0, sigma0^2 I)`` is the uncached one, frozen."""
    T, n, m = task.horizon, task.n_state, task.joints
    cached = regulariser_terms(T, n, m, 1e3, 0.5)
    plain = reference_terms(reference_policy(T, n, m, 1e3), 0.5, n)
    assert regulariser_terms(T, n, m, 1e3, 0.5) is cached
    for name in ('M', 'M_af', 'precision', 'logdet'):
        np.testing.assert_array_equal(getattr(cached, name), getattr(plain, name))
        with pytest.raises(ValueError):
            getattr(cached, name)[0] += 1.0
    assert regulariser_terms(T, n, m, 1e5, 0.5) is not cached


@pytest.mark.parametrize('method', ['msd-reg', 'msd-acl'])
@pytest.mark.parametrize('matching', ['positions', 'full'])
def test_final_state_terms_equal_the_log_density_difference_at_the_model_mean(
        task, expert, method, matching):
    """
    ``-mu'S mu + l'mu + c = log q~(mu) - log p~(mu)`` at ``mu = mu_p~`` (math.md 4).

    MSD-REG's ``l`` and ``c`` are those of its ``S``; MSD-ACL keeps its summed ``l`` and
    sets only ``c`` (:meth:`reward_of`).
    """
    targets = estimate_targets(sample_demonstrations(expert, 12, 3).states)
    config = SolverConfig(method=method, matching=matching)
    problem = make_problem(task.dynamics(), task.initial_mean, task.initial_cov, targets,
                           config, None, task.projection)
    current = problem.evaluate(problem.initial_theta(None))
    for _ in range(3):   # an iterate with a non-zero, clipped state cost
        current = problem.evaluate(problem.damped(current, 1.0))
    cov = current.payload[0] if method == 'msd-reg' else current.payload[1]
    mean = problem.mean_path if method == 'msd-reg' else current.payload[0]
    D = problem.D
    mean_p = mean @ D.T
    logdet_p = np.linalg.slogdet(D @ cov @ D.T)[1]
    if method == 'msd-reg':
        S = problem.unpack_cost(current.theta)
        lin, c = problem.final_terms(S, mean_p, logdet_p)
    else:
        _, S, lin = problem.reward_of(current)
        c = problem.constant_terms(S, lin, mean_p, logdet_p)
    value = (-np.einsum('ti,tij,tj->t', mean_p, S, mean_p)
             + np.einsum('ti,ti->t', lin, mean_p) + c)
    q = targets.project(D)
    expected = [scipy.stats.multivariate_normal(q.mean[t], q.cov[t]).logpdf(mean_p[t])
                - scipy.stats.multivariate_normal(mean_p[t], D @ cov[t] @ D.T).logpdf(mean_p[t])
                for t in range(1, task.horizon)]
    assert c[0] == 0.0     # step 1 is fixed: its terms are constants of J
    assert np.abs(S[1:]).max() > 0
    np.testing.assert_allclose(value[1:], expected, rtol=1e-9, atol=1e-9)


def test_literal_msd_reg_first_iterate_then_divergence(task, expert):
    q = expert.marginals
    result = solve(task, q, sigma0_sq=1e3, step='literal', max_iterations=8)
    first = goals(solve(task, q, sigma0_sq=1e3, step='literal', max_iterations=1), task, q)
    assert first.goals_task[24, 0] == pytest.approx(10.00202, abs=1e-3)
    assert first.goals_task[49, 0] == pytest.approx(19.99888, abs=1e-3)
    g = gaps(result, expert)
    assert g[1] == pytest.approx(0.12325, abs=1e-4)
    # the literal map is not a contraction: from iteration 2 on the gap grows without
    # bound, every second iterate by more than 100x (measured: 0.312, 0.248, 9.25, 7.77,
    # 2938, 2407, 1.5e6, 1.2e6 at iterations 2..9; README)
    assert g[2] > 2 * g[1]
    assert np.all(g[6:] > 100 * g[4:-2])
    assert g[-1] > 1e5


@pytest.mark.parametrize('sigma0_sq,stable,unstable', [(1e4, 0.125, 0.135),
                                                       (1e3, 0.13, 0.145)])
def test_damping_threshold_matches_reference_eigenvalue(task, expert, sigma0_sq, stable,
                                                        unstable):
    """Fixed damping converges below 2/(1 - lambda_min): 0.132 (1e4), 0.139 (1e3)."""
    converging = solve(task, expert.marginals, sigma0_sq=sigma0_sq, step='fixed',
                       damping=stable, max_iterations=600, clip='hard', clip_level=1e-9)
    assert converging.converged
    oscillating = solve(task, expert.marginals, sigma0_sq=sigma0_sq, step='fixed',
                        damping=unstable, max_iterations=600, clip='hard', clip_level=1e-9)
    assert not oscillating.converged
    assert oscillating.history['residual'][-1] > 0.1


@pytest.mark.parametrize('sigma0_sq,gap,tolerance', [
    (1e3, 0.181, 0.005), (1e4, 0.0362, 0.001), (1e5, 0.0229, 0.001)])
@pytest.mark.parametrize('options', [
    {'step': 'adaptive'}, {'step': 'fixed'},
    {'exact_mean': True, 'step': 'anderson', **DEFAULT_CLIP}])
def test_stabilised_msd_reg_fixed_point(task, expert, sigma0_sq, gap, tolerance, options):
    q = expert.marginals
    result = solve(task, q, sigma0_sq=sigma0_sq, max_iterations=2000, **options)
    assert result.converged, result.status
    assert gaps(result, expert)[-1] == pytest.approx(gap, abs=0.001)
    g = goals(result, task, q)
    for step_index, true in TRUE_GOALS.items():
        np.testing.assert_allclose(g.goals_task[step_index - 1], true, rtol=tolerance)
    # sparsity: the task-space weight stands out at the via points
    others = np.delete(g.weight_trace, [24, 49])
    assert g.weight_trace[24] >= 50 * np.median(others)
    assert g.weight_trace[49] >= 50 * np.median(others)
    assert g.critical_steps == (25, 50)


def test_split_and_coupled_formulations_share_the_fixed_point(task, expert):
    """Solving the mean part exactly does not change the answer (docs/math.md section 5)."""
    for matching in ('full', 'positions', 'task'):
        coupled = solve(task, expert.marginals, matching=matching, step='fixed',
                        max_iterations=3000, tolerance=1e-10, **DEFAULT_CLIP)
        split = solve(task, expert.marginals, matching=matching, exact_mean=True,
                      tolerance=1e-10, **DEFAULT_CLIP)
        assert coupled.converged and split.converged
        assert split.iterations < coupled.iterations / 5
        for a, b in ((split.state_cost, coupled.state_cost),
                     (split.state_linear, coupled.state_linear)):
            np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-7 * np.abs(b).max())


@pytest.mark.parametrize('matching, support', [('positions', 'critical'),
                                               ('positions', 'all'), ('task', 'critical'),
                                               ('full', 'critical')])
def test_split_mean_path_is_the_tracking_solution(task, expert, matching, support):
    """
    The learned reward's soft policy has the exact LQ-tracking mean path, any S.

    With the support and positions-only matching the tracking is weighted per step
    (``MEAN_MATCH_FLOOR`` off the support), and the reward's linear terms carry the
    same weights.
    """
    targets = estimate_targets(sample_demonstrations(expert, 7, seed=2).states)
    for iterations in (1, 3, 200):
        options = {**THESIS, 'exact_mean': True, 'matching': matching, 'support': support,
                   'max_iterations': iterations, **DEFAULT_CLIP}
        result = solve(task, targets, **options)
        problem = make_problem(task.dynamics(), task.initial_mean, task.initial_cov,
                               targets, SolverConfig.from_mapping(options),
                               projection=task.projection)
        weighted = problem.mean_weight is not None
        assert weighted == (support == 'critical' and matching != 'full')
        if weighted:
            off = problem.support < irl_msd_module.MEAN_MATCH_FLOOR
            assert off.any() and np.all(problem.mean_weight[off] ==
                                        irl_msd_module.MEAN_MATCH_FLOOR)
        np.testing.assert_allclose(result.marginals.mean, problem.mean_path, rtol=1e-10,
                                   atol=1e-10 * np.abs(problem.mean_path).max())


def test_adaptive_step_never_increases_the_objective(task, expert):
    result = solve(task, expert.marginals, sigma0_sq=1e4, step='adaptive',
                   max_iterations=300)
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
    adaptive = solve(task, targets, sigma0_sq=1e4, step='adaptive', max_iterations=2000)
    fixed = solve(task, targets, sigma0_sq=1e4, step='fixed', max_iterations=2000)
    assert adaptive.converged and fixed.converged
    np.testing.assert_allclose(adaptive.state_linear, fixed.state_linear, rtol=1e-4,
                               atol=1e-5 * np.abs(fixed.state_linear).max())
    objective = np.array(adaptive.history['objective'])
    monotone = ~np.array(adaptive.history['fallback'][1:])
    assert np.all(np.diff(objective)[monotone] <= 1e-12 * np.abs(objective[1:][monotone]))


@pytest.mark.parametrize('count,matching', [(None, 'full'), (7, 'positions'), (7, 'full'),
                                            (20, 'positions')])
def test_anderson_reaches_the_same_fixed_point_faster(task, expert, count, matching):
    targets = expert.marginals if count is None else estimate_targets(
        sample_demonstrations(expert, count, seed=0).states)
    fixed = solve(task, targets, sigma0_sq=1e4, step='fixed', matching=matching,
                  max_iterations=3000)
    anderson = solve(task, targets, sigma0_sq=1e4, step='anderson', matching=matching,
                     exact_mean=True, **DEFAULT_CLIP)
    fixed = solve(task, targets, sigma0_sq=1e4, step='fixed', matching=matching,
                  max_iterations=3000, **DEFAULT_CLIP)
    assert anderson.converged and fixed.converged
    assert anderson.iterations < fixed.iterations / 3
    np.testing.assert_allclose(anderson.state_linear, fixed.state_linear, rtol=1e-5,
                               atol=1e-6 * np.abs(fixed.state_linear).max())
    with pytest.raises(ValueError, match='not available for msd-acl'):
        SolverConfig(method='msd-acl', step='anderson')


def test_first_literal_iterate_is_sparser_than_fixed_point(task, expert):
    q = expert.marginals
    literal = goals(solve(task, q, sigma0_sq=1e3, step='literal', max_iterations=1), task, q)
    ratio = literal.weight_trace[24] / np.median(np.delete(literal.weight_trace, [24, 49]))
    assert ratio < 50  # about 16x in the reference


@pytest.mark.parametrize('clip,first', [(THESIS, 20), (DEFAULT_CLIP, 24)])
def test_msd_acl_reaches_expert_within_one_percent(task, expert, clip, first):
    """Iterations to within 1% of the expert: 20 with the thesis' clip (reference: 20)."""
    result = solve(task, expert.marginals, method='msd-acl', sigma0_sq=1e3,
                   max_iterations=60, **clip)
    g = np.abs(gaps(result, expert))
    assert np.all(g[:first] >= 0.01) and g[first] < 0.01
    assert result.status in ('max_iterations', 'converged')
    # from iteration 2 on the state mismatch falls steadily
    mismatch = np.array(result.history['state_mismatch'])
    assert np.all(np.diff(mismatch[2:]) < 0)


@pytest.mark.parametrize('matching', ['full', 'positions'])
def test_msd_acl_step_is_the_proximal_weight(task, expert, matching):
    """
    ``acl_step = b`` with ``alpha`` is ``acl_step = 1`` with ``alpha / b`` (docs/math.md 6).

    The reward ``alpha log pi_i + b F`` at temperature ``alpha`` is ``b`` times
    ``alpha / b log pi_i + F`` at ``alpha / b``: the same policy at every iterate, the
    reward scaled by ``b``.  So the step weighs the new state terms against the KL to the
    previous policy, and its fixed points (``p = q``) do not depend on it (the limit the
    iterates approach can: docs/math.md section 6).
    """
    common = {'method': 'msd-acl', 'sigma0_sq': 1e3, 'max_iterations': 12,
              'tolerance': 1e-300, 'matching': matching, **DEFAULT_CLIP}
    step = solve(task, expert.marginals, alpha=1.0, acl_step=3.0, **common)
    weight = solve(task, expert.marginals, alpha=1.0 / 3.0, acl_step=1.0, **common)
    for name in ('K', 'k', 'cov'):
        a, b = getattr(step.policy, name), getattr(weight.policy, name)
        np.testing.assert_allclose(a, b, rtol=1e-7, atol=1e-9 * np.abs(b).max())
    # every entry but the constant, which is set to log q~ - log p~ at the model mean
    # whatever the scale (final_terms) and moves no policy
    scaled, reference = step.reward.M.copy(), 3.0 * weight.reward.M
    scaled[:, -1, -1] = reference[:, -1, -1] = 0.0
    np.testing.assert_allclose(scaled, reference, rtol=1e-7, atol=1e-9 * np.abs(scaled).max())
    np.testing.assert_allclose(step.history['expected_true_reward'],
                               weight.history['expected_true_reward'], rtol=1e-9)
    # and the step matters: after 12 iterations the literal thesis step is further from
    # the expert (measured: 1.03% against 1.96% full, 2.2% against 5.1% positions; the
    # step of 3 at 12 iterations is about where the literal one is at 24)
    literal = solve(task, expert.marginals, alpha=1.0, acl_step=1.0, **common)
    assert abs(gaps(step, expert)[-1]) < 0.6 * abs(gaps(literal, expert)[-1])
    # the default (acl_step 0) is the matching's step: 1 with full matching, 0.25 else
    default = solve(task, expert.marginals, alpha=1.0, acl_step=0.0, **common)
    if matching == 'full':
        assert default.history['expected_true_reward'] == \
            literal.history['expected_true_reward']
    else:
        quarter = solve(task, expert.marginals, alpha=1.0, acl_step=0.25, **common)
        assert default.history['expected_true_reward'] == \
            quarter.history['expected_true_reward']
        assert default.history['expected_true_reward'] != \
            literal.history['expected_true_reward']


def test_rate_extrapolation_bounds_the_remaining_change():
    """The stopping rule of MSD-ACL: change per iteration extrapolated with its rate."""
    from irl_msd_ros.core.irl_msd import _RateEstimate
    for rate in (0.5, 0.9, 0.99):
        estimate = _RateEstimate()
        changes = [rate ** i for i in range(40)]
        for i, change in enumerate(changes):
            distance = estimate.distance(change)
            if i >= 3:
                remaining = change / (1.0 - rate)    # the total still to come, this one included
                assert distance == pytest.approx(remaining, rel=1e-9)
    # a rate at or above 0.999 gives no finite bound: the solve does not stop
    slow = _RateEstimate()
    values = [slow.distance(0.9995 ** i) for i in range(20)]
    assert values[-1] == np.inf


def test_msd_acl_does_not_stop_while_it_still_improves(task, expert):
    """The former rule stopped MSD-ACL at sigma0^2 = 1 with a 29% gap; this one does not."""
    result = solve(task, expert.marginals, method='msd-acl', sigma0_sq=1.0,
                   tolerance=1e-3, max_iterations=800, **DEFAULT_CLIP)
    g = np.abs(gaps(result, expert))
    assert result.status == 'max_iterations'
    assert g[-1] < g[400] < g[100]


def test_warm_start_continues_where_it_stopped(task, expert):
    full = solve(task, expert.marginals, sigma0_sq=1e4, exact_mean=True, max_iterations=2000,
                 **DEFAULT_CLIP)
    part = solve(task, expert.marginals, sigma0_sq=1e4, exact_mean=True, max_iterations=5,
                 **DEFAULT_CLIP)
    assert not part.converged
    config = SolverConfig.from_mapping({**THESIS, **DEFAULT_CLIP, 'exact_mean': True,
                                        'sigma0_sq': 1e4})
    rest = irl_msd(task.dynamics(), task.initial_mean, task.initial_cov, expert.marginals,
                   config, warm_start=part.warm_start)
    assert rest.converged
    assert rest.iterations < full.iterations
    np.testing.assert_allclose(rest.state_linear, full.state_linear, rtol=1e-5,
                               atol=1e-6 * np.abs(full.state_linear).max())
    with pytest.raises(ValueError, match='warm_start does not fit'):
        irl_msd(task.dynamics(), task.initial_mean, task.initial_cov, expert.marginals,
                SolverConfig.from_mapping({**THESIS, **DEFAULT_CLIP, 'exact_mean': True,
                                           'matching': 'positions'}),
                warm_start=part.warm_start)


@pytest.mark.parametrize('matching', ['full', 'task'])
def test_an_msd_acl_warm_start_continues_the_same_iteration(task, expert, matching):
    """5 iterations, then 7 from their warm start, are the 12-iteration solve."""
    options = {'method': 'msd-acl', 'sigma0_sq': 1e3, 'matching': matching,
               'tolerance': 1e-300, **DEFAULT_CLIP}
    config = SolverConfig.from_mapping({**THESIS, **options, 'max_iterations': 7})
    part = solve(task, expert.marginals, **options, max_iterations=5)
    rest = irl_msd(task.dynamics(), task.initial_mean, task.initial_cov, expert.marginals,
                   config, projection=task.projection, warm_start=part.warm_start)
    whole = solve(task, expert.marginals, **options, max_iterations=12)
    for name in ('K', 'k'):
        expected = getattr(whole.policy, name)
        np.testing.assert_allclose(getattr(rest.policy, name), expected, rtol=1e-9,
                                   atol=1e-12 * np.abs(expected).max())
    np.testing.assert_allclose(rest.reward.M, whole.reward.M, rtol=1e-9,
                               atol=1e-12 * np.abs(whole.reward.M).max())


def test_seven_samples_positions_only_recover_goals(task, expert):
    """With 7 samples, matching positions only gives goals within 5% (>= 18 of 20 sets)."""
    good = 0
    for seed in range(20):
        targets = estimate_targets(sample_demonstrations(expert, 7, seed=seed).states)
        result = solve(task, targets, sigma0_sq=1e4, matching='positions')
        g = goals(result, task, targets)
        errors = [np.linalg.norm(g.goals_task[s - 1] - true) / np.linalg.norm(true)
                  for s, true in TRUE_GOALS.items()]
        good += max(errors) < 0.05
    assert good >= 18


@pytest.mark.parametrize('kwargs,message', [
    ({'method': 'msd-xyz'}, 'method'),
    ({'step': 'big'}, 'step'),
    ({'sigma0_sq': -1.0}, 'sigma0_sq'),
    ({'alpha': float('nan')}, 'alpha'),
    ({'damping': 2.0}, 'damping'),
    ({'max_iterations': -3}, 'max_iterations'),
    ({'matching': 'joints'}, 'matching'),
])
def test_invalid_options(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SolverConfig(**kwargs)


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
        irl_msd(dyn, task.initial_mean, task.initial_cov, GaussianSequence(q.mean, bad),
                SolverConfig(matching='full'))
    with pytest.raises(ValueError, match='shape'):
        GaussianSequence(q.mean, q.cov[:-1])
    with pytest.raises(ValueError, match='horizon'):
        irl_msd(dyn, task.initial_mean, task.initial_cov, q, SolverConfig(matching='full'),
                true_reward=_short_reward(task))
    with pytest.raises(ValueError, match='projection'):
        irl_msd(dyn, task.initial_mean, task.initial_cov, q, SolverConfig(matching='task'))


def _short_reward(task):
    from irl_msd_ros.core.task import task_from_dict, DEFAULT_TASK_DICT
    return task_from_dict(dict(DEFAULT_TASK_DICT, horizon=60)).true_reward()


@pytest.mark.parametrize('method', ['msd-reg', 'msd-acl'])
@pytest.mark.parametrize('scale', [1e-3, 1e3])
def test_the_default_answer_does_not_depend_on_the_units(method, scale):
    """
    The built-in task in other units (``x -> scale x``) gives the same controller.

    ``sigma0_sq`` 0 scales the reference policy with the dynamics noise (docs/math.md
    section 3, "Units and sampling rate").  A fixed ``sigma0^2 = 1e5`` made the built-in
    task in millimetres a controller 500x worse than the expert.
    """
    from irl_msd_ros.core.expert import make_expert
    from irl_msd_ros.core.inference import solve as solve_task, summarize, targets_from_states
    from irl_msd_ros.core.results import hard_controller_scores, relative_gap
    from irl_msd_ros.evaluation.tasks import builtin_task, rescaled
    base = builtin_task().task
    other = rescaled(base, scale)
    config = SolverConfig(method=method, matching='positions', max_iterations=50)
    answers = []
    for task in (base, other):
        expert = make_expert(task)
        q = targets_from_states(sample_demonstrations(expert, 20, 4).states, config)
        result = solve_task(task, q, config)
        value = hard_controller_scores(task.dynamics(), result.policy, [task.true_reward()],
                                       task.initial_mean, task.initial_cov)[0]
        answers.append((relative_gap(value, expert.expected_reward), result.policy.K,
                        summarize(task, q, result, config).goals_task, result.iterations))
    (gap, K, goals_found, iterations), (gap_o, K_o, goals_o, iterations_o) = answers
    assert iterations_o == iterations
    assert gap_o == pytest.approx(gap, rel=1e-6, abs=1e-9)
    # gains map positions to actions: both scale together, so K does not change
    np.testing.assert_allclose(K_o, K, rtol=1e-6, atol=1e-9 * np.abs(K).max())
    np.testing.assert_allclose(goals_o, scale * goals_found, rtol=1e-6, equal_nan=True)
    assert SolverConfig().reference_variance(other.dynamics()) == pytest.approx(
        1e5 * scale ** 2, rel=1e-11)


def test_at_100hz_the_default_stays_near_the_expert():
    """
    The built-in task at 100 Hz (T = 491), exact statistics: within 5% of the expert.

    The reference policy's velocity noise per step is ``dt^2 sigma0^2``: a fixed
    ``sigma0^2 = 1e5`` gives it a tenth of its ratio to the dynamics noise at 10 Hz, and a
    controller 45% worse than the expert (asserted below as above 30%).
    """
    from irl_msd_ros.core.expert import make_expert
    from irl_msd_ros.core.inference import solve as solve_task
    from irl_msd_ros.core.results import hard_controller_scores, relative_gap
    from irl_msd_ros.evaluation.tasks import builtin_at_100hz
    task = builtin_at_100hz().task
    expert = make_expert(task)
    found = []
    for sigma0_sq in (0.0, 1e5):
        config = SolverConfig(matching='positions', sigma0_sq=sigma0_sq)
        result = solve_task(task, expert.marginals, config)
        assert result.converged
        value = hard_controller_scores(task.dynamics(), result.policy, [task.true_reward()],
                                       task.initial_mean, task.initial_cov)[0]
        found.append(relative_gap(value, expert.expected_reward))
    assert found[0] < 0.05 < 0.3 < found[1]
