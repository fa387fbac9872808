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
MSD-REG with the covariance matched at the critical steps only (``support = 'critical'``).

Closed-form truths: the state cost is zero off the support, the mean path is the tracking
solution whatever the support, the converged state cost minimises the restricted objective
(no perturbation on the support lowers it), and on exact statistics of a task whose
thesis-style answer is biased by the soft policy's noise (docs/math.md section 3) the
restricted answer is close to the expert.
"""

from irl_msd_ros.core import extraction
from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.extraction import (
    covariance_support, critical_steps, funnel_steps, kink_steps, spread_profile,
    spread_sampling_sd, SUPPORT_MARGIN_Z, SUPPORT_SHOULDER, SUPPORT_SHOULDER_Z, SUPPORT_Z)
from irl_msd_ros.core.inference import solve, summarize, targets_from_states
from irl_msd_ros.core.irl_msd import make_problem
from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.core.results import hard_controller_scores, relative_gap
from irl_msd_ros.core.targets import reachable_targets
from irl_msd_ros.evaluation.tasks import generated_task, named_task
import numpy as np
import pytest


def gap(task, expert, result) -> float:
    value = hard_controller_scores(task.dynamics(), result.policy, [task.true_reward()],
                                   task.initial_mean, task.initial_cov)[0]
    return relative_gap(value, expert.expected_reward)


def test_support_is_the_funnel_steps_and_their_neighbours(task, expert):
    cov = expert.marginals.cov
    assert funnel_steps(spread_profile(cov, task.projection), z=SUPPORT_Z) == (25, 50)
    # without the depth tests every margin and shoulder step is matched
    weights = covariance_support(cov, task.projection, 1, 1e-3, margin_z=np.inf,
                                 shoulder_z=np.inf)
    on = np.flatnonzero(weights == 1.0) + 1
    assert tuple(on) == (1, 2, 24, 25, 26, 49, 50)
    # the shoulder: the two steps beyond the margin on either side (50 is the last step)
    shoulder = np.flatnonzero(weights == SUPPORT_SHOULDER[0]) + 1
    assert SUPPORT_SHOULDER == (0.1, 0.1) and tuple(shoulder) == (22, 23, 27, 28, 47, 48)
    rest = np.delete(weights, np.concatenate([on, shoulder]) - 1)
    assert rest.size == 50 - 13 and np.all(rest == 1e-3)
    weights = covariance_support(cov, task.projection, 0, 0.0)
    assert tuple(np.flatnonzero(weights[2:] == 1.0) + 3) == (25, 50)


def test_the_margin_is_dropped_beside_a_deep_funnel(task, expert):
    # exact statistics have no sampling noise: the spread either side of 25 and 50 lies
    # above the funnel's, so no noise moved the funnel there; the margin steps keep the
    # shoulder's weight, the shoulder's steps the off-support weight
    cov = expert.marginals.cov
    assert expert.marginals.samples is None
    weights = covariance_support(cov, task.projection, 1, 1e-3)
    assert tuple(np.flatnonzero(weights == 1.0) + 1) == (1, 2, 25, 50)
    assert tuple(np.flatnonzero(weights == SUPPORT_SHOULDER[0]) + 1) == (24, 26, 49)
    assert np.sum(weights == 1e-3) == 50 - 7
    kept = covariance_support(cov, task.projection, 1, 1e-3, shoulder_z=np.inf)
    assert tuple(np.flatnonzero(kept == SUPPORT_SHOULDER[0]) + 1) == \
        (22, 23, 24, 26, 27, 28, 47, 48, 49)
    # from samples each margin step is judged by its own rise over the funnel, in
    # sampling standard deviations: with the threshold just above the steeper side both
    # are kept, just below it the steeper side alone is dropped
    profile = spread_profile(cov, task.projection)
    rise = {t: profile[t - 1] - profile[24] for t in (24, 26)}
    steep, gentle = sorted(rise, key=rise.get, reverse=True)
    samples = 20
    depth = rise[steep] / spread_sampling_sd(samples)
    assert rise[gentle] < 0.99 * rise[steep]
    kept = covariance_support(cov, task.projection, 1, 1e-3, samples=samples,
                              margin_z=depth * 1.001)
    dropped = covariance_support(cov, task.projection, 1, 1e-3, samples=samples,
                                 margin_z=depth * 0.999)
    assert kept[steep - 1] == kept[gentle - 1] == 1.0
    assert dropped[steep - 1] == SUPPORT_SHOULDER[0] and dropped[gentle - 1] == 1.0
    # one demonstration: no evidence about the spread at all, every margin is kept
    single = covariance_support(cov, task.projection, 1, 1e-3, samples=1)
    assert tuple(np.flatnonzero(single == 1.0) + 1) == (1, 2, 24, 25, 26, 49, 50)


def test_spread_sampling_sd_is_the_log_variance_noise():
    # the log of a sample variance of N draws: variance 2 / (N - 1) asymptotically,
    # checked by drawing (the exact value at N = 5, from the trigamma function, lies 14%
    # above it; at 20 and 50 within 3%)
    rng = np.random.default_rng(0)
    for samples in (5, 20, 50):
        draws = rng.standard_normal((40000, samples))
        spread = np.log(draws.var(axis=1, ddof=1)).std()
        assert spread == pytest.approx(spread_sampling_sd(samples), rel=0.15)
    assert spread_sampling_sd(None) == 0.0 and spread_sampling_sd(1) == np.inf


def test_a_shallow_funnel_and_a_bend_keep_their_margin():
    # one joint, 20 demonstrations, a funnel at step 10 whose right neighbour lies one
    # sampling standard deviation above it and whose left one lies far above: the margin
    # at 11 is kept, the one at 9 dropped
    T, samples = 30, 20
    log_variance = np.linspace(0.0, 1.0, T) + 0.01 * np.sin(np.arange(T))
    log_variance[9] = -1.0
    log_variance[10] = -1.0 + spread_sampling_sd(samples)
    assert log_variance[8] + 1.0 > SUPPORT_MARGIN_Z * spread_sampling_sd(samples)
    cov = np.exp(log_variance)[:, None, None]
    assert funnel_steps(spread_profile(cov, np.eye(1)), z=SUPPORT_Z) == (10,)
    weights = covariance_support(cov, np.eye(1), 1, 1e-3, samples=samples)
    assert weights[10] == 1.0 and weights[8] == SUPPORT_SHOULDER[0]
    # a bend (no spread evidence about its place) keeps the margin on both sides
    mean = np.zeros((T, 1))
    mean[:, 0] = np.where(np.arange(1, T + 1) <= 20, 0.0, np.arange(1, T + 1) - 20.0)
    bend = set(kink_steps(mean, np.eye(1)))
    assert bend and not bend & {9, 10, 11}
    weights = covariance_support(cov, np.eye(1), 1, 1e-3, samples=samples, mean=mean)
    for step in bend:
        assert weights[step - 2] == weights[step] == 1.0


def test_the_shoulder_stays_on_a_plateau_and_goes_beside_a_wall():
    # 20 demonstrations, one joint: a funnel at 10, the spread rising slowly to 12 on its
    # right (a plateau a strong neighbour could sit on) and steeply everywhere else
    T, samples = 30, 20
    sd = spread_sampling_sd(samples)
    log_variance = np.ones(T)
    log_variance[9], log_variance[10], log_variance[11] = -1.0, -1.0 + 0.3 * sd, \
        -1.0 + 1.2 * sd
    cov = np.exp(log_variance)[:, None, None]
    assert funnel_steps(spread_profile(cov, np.eye(1)), z=SUPPORT_Z) == (10,)
    weights = covariance_support(cov, np.eye(1), 1, 1e-3, samples=samples)
    assert 2.0 / sd > SUPPORT_SHOULDER_Z   # the wall: 6.2 sampling sds
    # 11 (within 2 sds) stays in the margin, 12 (1.2 sds) on the shoulder, 13 beyond
    # the wall gets the off-support weight; left: 9 keeps the shoulder's weight, 8 and
    # 7 the off-support weight
    expected = {7: 1e-3, 8: 1e-3, 9: 0.1, 10: 1.0, 11: 1.0, 12: 0.1, 13: 1e-3}
    assert {t: weights[t - 1] for t in expected} == expected


def test_a_reported_funnel_that_breaks_up_at_support_z_joins_the_support():
    # a flat bottom of three steps, 0.9 noise levels apart: flat at CRITICAL_Z (2.5), a
    # funnel there; at SUPPORT_Z (1.0) the run is not flat and no shorter part of it lies
    # 1 level below its right neighbour, so the support's own funnels miss it
    # (funnel_steps is not monotone in z: gen-446's kind before the 4-step left wall)
    T = 40
    v = np.linspace(0.0, 4.0, T) + 0.05 * np.sin(np.arange(T) * 1.7)
    second = np.diff(v[1:], 2)
    level = 1.4826 * np.median(np.abs(second - np.median(second)))
    v[9:12] = -2.0 + 0.9 * level * np.arange(3)          # steps 10-12
    cov = np.exp(v)[:, None, None]
    profile = spread_profile(cov, np.eye(1))
    assert funnel_steps(profile) == (10, 11, 12)
    assert funnel_steps(profile, z=SUPPORT_Z) == ()
    weights = covariance_support(cov, np.eye(1), 1, 1e-3)
    assert weights is not None and all(weights[t - 1] == 1.0 for t in (10, 11, 12))


def test_the_margin_never_reaches_below_step_3():
    # a funnel at step 3 with a margin of 2 would reach steps 1 and 2, which keep weight 1
    # because no action reaches their positions (their match changes no policy)
    T, joints = 12, 1
    variances = np.linspace(1.0, 2.0, T)
    variances[2] = 0.01
    cov = variances[:, None, None] * np.ones((T, joints, joints))
    # (every margin and shoulder step kept: the funnel is deep enough to drop them)
    weights = covariance_support(cov, np.eye(joints), 2, 0.0, margin_z=np.inf,
                                 shoulder_z=np.inf)
    assert tuple(np.flatnonzero(weights == 1.0) + 1) == (1, 2, 3, 4, 5)
    assert tuple(np.flatnonzero(weights == 0.1) + 1) == (6, 7)


def test_no_funnel_means_every_step():
    T = 20
    cov = np.linspace(1.0, 3.0, T)[:, None, None] * np.ones((T, 2, 2))
    assert covariance_support(cov, np.eye(2), 1, 1e-3) is None


@pytest.mark.parametrize('matching', ['task', 'positions', 'full'])
def test_state_cost_vanishes_off_the_support(task, expert, matching):
    config = SolverConfig.from_mapping({'matching': matching, 'off_support_weight': 0.0})
    assert config.support == 'critical'
    result = solve(task, expert.marginals, config)
    assert result.converged
    assert result.extras['support'] == (25, 50)
    weights = covariance_support(expert.marginals.cov, task.projection, 1, 0.0)
    off = weights == 0.0
    assert off.sum() == 50 - 7
    assert np.abs(result.state_cost[off]).max() == 0.0
    assert np.all([np.abs(result.state_cost[t]).max() > 0.0
                   for t in np.flatnonzero(weights[2:] > 0) + 2])


def test_off_support_weight_scales_the_state_cost_there(task, expert):
    # at a fixed model the proposal off the support is the weight times the full one
    config = SolverConfig.from_mapping({'matching': 'positions'})
    targets = reachable_targets(expert.marginals, task.dynamics())
    weighted = make_problem(task.dynamics(), task.initial_mean, task.initial_cov, targets,
                            config, projection=task.projection)
    every = make_problem(task.dynamics(), task.initial_mean, task.initial_cov, targets,
                         SolverConfig.from_mapping({'matching': 'positions',
                                                    'support': 'all'}),
                         projection=task.projection)
    theta = np.zeros(task.horizon * weighted.k ** 2)
    a, b = weighted.evaluate(theta), every.evaluate(theta)
    shape = (task.horizon, weighted.k, weighted.k)
    np.testing.assert_array_equal(a.proposal.reshape(shape),
                                  b.proposal.reshape(shape) * weighted.support[:, None, None])
    low = weighted.support[2:][weighted.support[2:] < min(SUPPORT_SHOULDER)]
    assert low.size > 0 and np.all(low == config.off_support_weight)
    # the objective: the policy KL and the means' terms are the same, the spread terms
    # off the support count with the weight
    assert a.objective < b.objective


def test_full_matching_mean_path_is_the_same_whatever_the_support(task, expert):
    """Matching velocities too, every step's mean is matched in full (no MEAN_MATCH_FLOOR)."""
    states = sample_demonstrations(expert, 20, 3).states
    means = []
    for support in ('all', 'critical'):
        config = SolverConfig.from_mapping({'matching': 'full', 'support': support})
        result = solve(task, targets_from_states(states, config), config)
        assert result.converged
        means.append(result.marginals.mean)
    np.testing.assert_allclose(means[1], means[0], rtol=0, atol=1e-8 * np.abs(means[0]).max())


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_off_the_support_the_sampled_means_noise_is_not_tracked(task, expert, seed):
    """
    Positions matching, 20 demonstrations: the mean path pays less action for noise.

    Tracking the sampled mean at every step, the mean path's action power is 3585-4472
    (the expert's: 489); weighted by MEAN_MATCH_FLOOR off the support, 1387-1985 (seeds
    0-2, printed by a one-off run of this test's computation), while the mean at the
    support's steps stays as close to the demonstrated one.
    """
    states = sample_demonstrations(expert, 20, seed).states
    problems = {}
    for support in ('all', 'critical'):
        config = SolverConfig.from_mapping({'matching': 'positions', 'support': support})
        problems[support] = make_problem(task.dynamics(), task.initial_mean,
                                         task.initial_cov, targets_from_states(states, config),
                                         config, projection=task.projection)
    power = {k: float(np.sum(p.mean_actions ** 2)) for k, p in problems.items()}
    assert power['critical'] < 0.6 * power['all']
    weighted = problems['critical']
    on = np.flatnonzero(weighted.support == 1.0)
    on = on[on >= 2]
    deviation = {k: np.abs(p.mean_kept[on] - p.targets.mean[on]).max()
                 for k, p in problems.items()}
    assert deviation['critical'] <= 1.5 * deviation['all']


def test_converged_cost_minimises_the_restricted_objective(task, expert):
    config = SolverConfig.from_mapping({'matching': 'positions', 'support': 'critical',
                                        'tolerance': 1e-10})
    states = sample_demonstrations(expert, 20, 5).states
    targets = targets_from_states(states, config)
    result = solve(task, targets, config)
    assert result.converged
    problem = make_problem(task.dynamics(), task.initial_mean, task.initial_cov,
                           reachable_targets(targets, task.dynamics()), config,
                           projection=task.projection, spread_cov=targets.cov)
    D = problem.D
    S = D @ result.state_cost @ D.T
    best = problem.evaluate(S.ravel()).objective
    rng = np.random.default_rng(0)
    support = problem.support.astype(bool)
    for _ in range(20):
        noise = rng.standard_normal(S.shape)
        noise = 0.5 * (noise + np.swapaxes(noise, 1, 2)) * support[:, None, None]
        step = 1e-3 * np.abs(S[support]).max()
        for sign in (1.0, -1.0):
            trial = problem.evaluate((S + sign * step * noise).ravel())
            assert trial.objective >= best - 1e-9 * abs(best)


def test_removes_the_soft_policy_bias_on_exact_statistics(monkeypatch):
    # gen-01 of the suite: one via point at step 141 of 180; matching the covariance at
    # every step puts state cost everywhere to narrow the soft policy's noise
    suite_task = generated_task(1)
    task = suite_task.task
    expert = make_expert(task)
    gaps = {}
    for name, options in (('all', {'support': 'all'}), ('default', {}),
                          ('exact', {'support_margin': 0, 'off_support_weight': 0.0})):
        # 'exact': the via point's step alone, without the shoulder either
        monkeypatch.setattr(extraction, 'SUPPORT_SHOULDER', () if name == 'exact' else
                            (0.1, 0.1))
        config = SolverConfig.from_mapping({'matching': 'positions', **options})
        result = solve(task, expert.marginals, config)
        assert result.converged
        gaps[name] = gap(task, expert, result)
    assert gaps['all'] > 0.5
    # matching the via point's step alone leaves the bias of its neighbours' match out
    assert gaps['exact'] < 0.03
    # the default's margin, shoulder and floor are insurance for samples, paid for here
    assert gaps['exact'] < gaps['default'] < gaps['all'] / 4


def test_goals_exist_only_on_the_support_and_its_shoulder(task, expert):
    config = SolverConfig.from_mapping({'matching': 'positions', 'support': 'critical'})
    states = sample_demonstrations(expert, 20, 1).states
    targets = targets_from_states(states, config)
    result = solve(task, targets, config)
    goals = summarize(task, targets, result, config)
    determined = set(np.flatnonzero(goals.determined) + 1)
    weights = result.extras['support_weights']
    assert weights.shape == (task.horizon,)
    assert set(result.extras['support']) == set(np.flatnonzero(weights == 1.0) + 1) - {1, 2}
    read = set(np.flatnonzero(weights >= extraction.GOAL_READ_WEIGHT) + 1)
    assert determined <= read and {25, 50} <= determined
    # off the shoulder (weight off_support_weight) nothing is read
    assert read != set(range(1, task.horizon + 1))


def test_the_coupled_iteration_matches_every_step(task, expert):
    with pytest.raises(ValueError, match='support'):
        SolverConfig.from_mapping({'support': 'some'})
    # the thesis' coupled iteration (exact_mean false) has no support: it is ignored
    costs = []
    for support in ('all', 'critical'):
        config = SolverConfig.from_mapping({'exact_mean': False, 'support': support,
                                            'step': 'adaptive', 'sigma0_sq': 1e4})
        result = solve(task, expert.marginals, config)
        assert result.converged and 'support' not in result.extras
        costs.append(result.state_cost)
    np.testing.assert_array_equal(costs[0], costs[1])


def test_the_shoulder_keeps_a_strong_neighbour_without_a_funnel(monkeypatch):
    # gen-08 of the suite, 20 demonstrations, seed 3: via points at 66 and 68; the spread
    # stays on 66's plateau at 68, so only 66 makes a funnel
    from irl_msd_ros.evaluation.suite import demonstration_seed
    from irl_msd_ros.evaluation.tasks import suite_tasks
    task = {s.name: s for s in suite_tasks()}['gen-08'].task
    expert = make_expert(task)
    config = SolverConfig.from_mapping({'matching': 'positions'})
    states = sample_demonstrations(expert, 20, demonstration_seed('gen-08', 3)).states
    targets = targets_from_states(states, config)
    gaps = {}
    for shoulder in ((), (0.1, 0.1)):
        monkeypatch.setattr(extraction, 'SUPPORT_SHOULDER', shoulder)
        result = solve(task, targets, config)
        assert result.converged and 68 not in result.extras['support']
        gaps[shoulder] = gap(task, expert, result)
    assert gaps[()] > 0.5          # measured 63.5%
    assert gaps[(0.1, 0.1)] < 0.05  # measured 2.6%
    # and 68, on the shoulder, has its goal: as close as the demonstrated mean (1.3%)
    goals = summarize(task, targets, result, config)
    (via,) = [v for v in task.via_points if v.step == 68]
    error = np.linalg.norm(goals.goals_task[67] - via.goal) / np.linalg.norm(via.goal)
    assert goals.determined[67] == np.linalg.matrix_rank(task.projection)   # 4 of 7 joints
    assert error < 0.03   # measured 1.7%


def test_support_adds_the_bends_of_the_mean_path():
    # gen-11 of the suite, via points at 35, 36, 67 and 68; from these 5 demonstrations the
    # spread at 1 noise level has its funnels nearest them at 33-34, 65 and 67, which
    # leave 36 on the shoulder only; its bend puts it on the support
    suite_task = generated_task(11)
    task = suite_task.task
    targets = targets_from_states(
        sample_demonstrations(make_expert(task), 5, seed=4).states, SolverConfig())
    funnels = covariance_support(targets.cov, task.projection, 1, 1e-3, samples=5)
    both = covariance_support(targets.cov, task.projection, 1, 1e-3, samples=5,
                              mean=targets.mean)
    assert funnels[35] < 1.0 and all(both[t - 1] == 1.0 for t in (35, 36, 67, 68))
    assert np.all(both >= funnels)
    result = solve(task, targets, SolverConfig())
    assert {35, 36, 67, 68} <= set(result.extras['support'])
    np.testing.assert_array_equal(result.extras['support_weights'], both)
    # the solve hands the spread and bends it read to the reported critical steps
    shape = result.extras['demonstrated_shape']
    assert shape.fits(targets.mean, targets.cov, task.projection)
    assert shape.bends == kink_steps(targets.mean, task.projection)
    goals = summarize(task, targets, result, SolverConfig())
    assert goals.critical_steps == critical_steps(targets.mean, targets.cov,
                                                  task.projection)


def _suite_solve(name, count, seed, config):
    from irl_msd_ros.evaluation.suite import demonstration_seed
    from irl_msd_ros.evaluation.tasks import suite_tasks
    task = {s.name: s for s in suite_tasks()}[name].task
    expert = make_expert(task)
    targets = targets_from_states(sample_demonstrations(
        expert, count, demonstration_seed(name, seed)).states, config)
    return task, expert, solve(task, targets, config)


def test_the_margin_stays_where_the_funnel_may_sit_off_its_via_point():
    # gen-05 of the suite, 20 demonstrations, seed 0: the funnel of the via point at 9 is
    # found at 8, and 9's spread lies within SUPPORT_MARGIN_Z sampling standard
    # deviations of it, so the margin keeps 9 on the support (7, before the funnel, and
    # 89, after the one at 88, lie beyond it and are dropped)
    config = SolverConfig.from_mapping({'matching': 'positions'})
    task, expert, result = _suite_solve('gen-05', 20, 0, config)
    assert result.converged and {8, 9} <= set(result.extras['support'])
    assert 7 not in result.extras['support'] and 89 not in result.extras['support']
    assert gap(task, expert, result) < 0.03          # measured 1.4%


def test_dropping_the_margin_beside_deep_funnels_lowers_the_bias(monkeypatch):
    # gen-09 of the suite: one via point at 57 of 65, a deep funnel; its neighbours'
    # spread lies far above, so matching it there (margin and shoulder) only paid the
    # soft policy's bias
    config = SolverConfig.from_mapping({'matching': 'positions'})
    task, expert, result = _suite_solve('gen-09', 20, 0, config)
    assert result.converged and result.extras['support'] == (57,)
    new = gap(task, expert, result)
    original = extraction.covariance_support
    monkeypatch.setattr('irl_msd_ros.core.irl_msd.covariance_support',
                        lambda *args, **kwargs: original(*args, **kwargs, margin_z=np.inf,
                                                         shoulder_z=np.inf))
    task, expert, result = _suite_solve('gen-09', 20, 0, config)
    assert result.extras['support'] == (56, 57, 58)
    old = gap(task, expert, result)
    assert new < old - 0.1                            # measured 25.4% against 39.7%


def test_every_reported_funnel_is_on_the_support():
    # gen-446 (outside the suite), 20 demonstrations, seed 0: the strongest via point's
    # funnel has a flat bottom at 64-66; at SUPPORT_Z the flatness tolerance is too tight
    # for that run and each step is too shallow against its flat neighbours, so funnels at
    # SUPPORT_Z alone left the via point at 65 off the support (gap 175.7%, no goal there)
    # while the left wall was the step before alone; the four steps before the run
    # (FUNNEL_WALL) make it a funnel at SUPPORT_Z as well
    from irl_msd_ros.evaluation.suite import demonstration_seed
    suite_task = generated_task(446)
    task = suite_task.task
    expert = make_expert(task)
    config = SolverConfig.from_mapping({'matching': 'positions'})
    targets = targets_from_states(sample_demonstrations(
        expert, 20, demonstration_seed(suite_task.name, 0)).states, config)
    profile = spread_profile(targets.cov, task.projection)
    assert not {64, 65, 66} & set(funnel_steps(profile, z=SUPPORT_Z, wall=1))
    assert {65, 66} <= set(funnel_steps(profile, z=SUPPORT_Z))
    runs = funnel_steps(profile)             # the reported funnels' whole runs
    assert {64, 65, 66, 73} <= set(runs)
    weights = covariance_support(targets.cov, task.projection, config.support_margin,
                                 config.off_support_weight, samples=20, mean=targets.mean)
    assert all(weights[step - 1] == 1.0 for step in runs)
    # the run's last step is the one reported (RUN_BEND_Z): one step past the via point
    reported = critical_steps(targets.mean, targets.cov, task.projection)
    assert {66, 73} <= set(reported) and all(weights[step - 1] == 1.0 for step in reported)
    result = solve(task, targets, config)
    goals = summarize(task, targets, result, config)
    assert gap(task, expert, result) < 0.2                   # measured 12.9% (oracle 12.0%)
    assert np.isfinite(goals.goals_task[64]).all()
    # and on the suite's generated tasks and seeds: every reported step is on the support
    # or on the shoulder of a support step within the margin (the depth tests' weight)
    for seed in range(3):
        for suite_task in (generated_task(s) for s in (5, 9, 11)):
            states = sample_demonstrations(make_expert(suite_task.task), 20,
                                           demonstration_seed(suite_task.name, seed)).states
            targets = targets_from_states(states, config)
            projection = suite_task.task.projection
            weights = covariance_support(targets.cov, projection, 1, 1e-3, samples=20,
                                         mean=targets.mean)
            for step in critical_steps(targets.mean, targets.cov, projection):
                assert weights[step - 1] >= min(SUPPORT_SHOULDER), (suite_task.name, seed, step)


def test_at_100_hz_the_support_reads_funnels_in_intervals_and_keeps_its_margin_in_steps():
    task = named_task('builtin-100hz').task
    cov = make_expert(task).marginals.cov
    weights = covariance_support(cov, task.projection, 1, 1e-3, margin_z=np.inf,
                                 shoulder_z=np.inf, stride=10)
    # as at 10 Hz (the first test): the funnel, one step either side, two shoulder steps
    assert tuple(np.flatnonzero(weights == 1.0) + 1) == (1, 2, 240, 241, 242, 490, 491)
    assert tuple(np.flatnonzero(weights == SUPPORT_SHOULDER[0]) + 1) == (
        238, 239, 243, 244, 488, 489)


def test_a_problem_reads_the_demonstrations_in_intervals_of_its_dynamics_dt():
    task = named_task('builtin-100hz').task
    expert = make_expert(task)
    assert task.dynamics().dt == 0.01
    config = SolverConfig.from_mapping({'matching': 'positions'})
    targets = targets_from_states(sample_demonstrations(expert, 20, 0).states, config)
    problem = make_problem(task.dynamics(), task.initial_mean, task.initial_cov, targets,
                           config, projection=task.projection)
    assert problem.shape.stride == 10
    expected = covariance_support(targets.cov, task.projection, config.support_margin,
                                  config.off_support_weight, samples=20, mean=targets.mean,
                                  stride=10)
    np.testing.assert_array_equal(problem.support, expected)
    single = covariance_support(targets.cov, task.projection, config.support_margin,
                                config.off_support_weight, samples=20, mean=targets.mean)
    assert np.sum(single == 1.0) != np.sum(expected == 1.0)
