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
"""The concave dual of MSD-REG's covariance part: duality, gradient, the ascent."""

from irl_msd_ros.core.covariance_dual import (
    covariance_dual, covariance_objective, maximise_covariance_dual)
from irl_msd_ros.core.expert import make_expert
from irl_msd_ros.core.inference import solve
from irl_msd_ros.core.irl_msd import make_problem
from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.core.targets import reachable_targets
from irl_msd_ros.core.task import DEFAULT_TASK
import numpy as np
import pytest

TASK = DEFAULT_TASK


def solved(**options):
    """Return the product's solve, its problem, and its state cost whitened (steps 2..T)."""
    config = SolverConfig.from_mapping({'support': 'all', **options})
    given = make_expert(TASK).marginals
    result = solve(TASK, given, config)
    # the targets solve() works on
    targets = reachable_targets(given, TASK.dynamics())
    problem = make_problem(TASK.dynamics(), TASK.initial_mean, TASK.initial_cov, targets,
                           config, None, TASK.projection)
    S = problem.initial_theta(result.warm_start).reshape(problem.T, problem.k, problem.k)
    chol = problem.targets.chol[1:]
    return result, problem, np.swapaxes(chol, 1, 2) @ S[1:] @ chol


def objective_of(problem, S):
    policy, error = problem.soft_policy(problem.reference_af, S, problem.zero_linear)
    assert policy is not None, error
    return covariance_objective(problem, policy[0], policy[2])


@pytest.fixture(scope='module')
def default():
    return solved()


def symmetric(rng, shape):
    X = rng.standard_normal(shape)
    return 0.5 * (X + np.swapaxes(X, 1, 2))


def test_strong_duality_at_the_converged_fixed_point(default):
    result, problem, X = default
    assert result.status == 'converged'
    value, gradient, _ = covariance_dual(problem, X)
    primal = covariance_objective(problem, np.asarray(result.policy.K),
                                  np.asarray(result.policy.cov))
    assert abs(value - primal) <= 1e-9 * abs(primal), (value, primal)
    # stationary: the whitened gradient is at the fixed point's residual level, except at
    # step 2, whose positions no action reaches: the smooth clip holds its cost at the clip
    # level there, where the unconstrained optimum is zero (it moves nothing)
    assert np.abs(gradient[1:]).max() <= 1e-5 * np.abs(X).max()
    assert np.abs(gradient[0]).max() > 1e-3 * np.abs(X).max()


def test_weak_duality_every_state_cost_bounds_every_policy_from_below(default):
    result, problem, X = default
    primal = covariance_objective(problem, np.asarray(result.policy.K),
                                  np.asarray(result.policy.cov))
    rng = np.random.default_rng(3)
    for scale in (1e-3, 1e-2, 1e-1):
        value, gradient, _ = covariance_dual(problem, X + scale * symmetric(rng, X.shape))
        if gradient is not None:
            assert value < primal


def test_gradient_against_central_differences(default):
    _, problem, X = default
    rng = np.random.default_rng(0)
    point = X + 1e-3 * symmetric(rng, X.shape)
    direction = symmetric(rng, X.shape)
    _, gradient, _ = covariance_dual(problem, point)
    h = 1e-6
    numeric = (covariance_dual(problem, point + h * direction)[0] -
               covariance_dual(problem, point - h * direction)[0]) / (2 * h)
    assert numeric == pytest.approx(float(np.sum(gradient * direction)), rel=1e-5)


def test_only_the_split_formulation_has_this_dual():
    config = SolverConfig.from_mapping({'exact_mean': False})
    targets = make_expert(TASK).marginals
    problem = make_problem(TASK.dynamics(), TASK.initial_mean, TASK.initial_cov, targets,
                           config, None, TASK.projection)
    with pytest.raises(ValueError, match='split formulation'):
        maximise_covariance_dual(problem)


def test_outside_the_domain_is_minus_infinity(default):
    _, problem, X = default
    value, gradient, proposal = covariance_dual(problem, np.broadcast_to(
        np.eye(problem.k), X.shape).copy())
    assert value == -np.inf and gradient is None and proposal is None


def test_the_ascent_finds_the_fixed_point_where_no_clip_acts(default):
    result, problem, X = default
    ascent = maximise_covariance_dual(problem)
    assert ascent.status == 'converged' and ascent.residual < 1e-6
    S = problem.initial_theta(result.warm_start).reshape(problem.T, problem.k, problem.k)
    # from step 3 on (step 2: the clip, above) the same state cost, and the same gains
    assert np.linalg.norm(ascent.S[2:] - S[2:]) <= 1e-5 * np.linalg.norm(S[2:])
    assert np.abs(ascent.S[1]).max() <= 1e-9 * np.abs(S[1]).max()
    policy, _ = problem.soft_policy(problem.reference_af, ascent.S, problem.zero_linear)
    K = np.asarray(result.policy.K)
    assert np.linalg.norm(policy[0] - K) <= 1e-6 * np.linalg.norm(K)
    assert ascent.value == pytest.approx(objective_of(problem, ascent.S), rel=1e-9)


def test_the_ascent_certifies_its_optimum_where_the_fixed_point_is_slow():
    # alpha = 0.01 at the default action cost: the fixed point needs about 1900 iterations
    result, problem, _ = solved(alpha=0.01, sigma0_sq=1e3, max_iterations=3000)
    assert result.status == 'converged' and result.iterations > 1000
    ascent = maximise_covariance_dual(problem, max_iterations=1000)
    assert ascent.status == 'converged' and ascent.iterations < result.iterations
    primal = objective_of(problem, ascent.S)
    # zero duality gap: the policy of the ascent's S is optimal, and no worse than the
    # product's answer
    assert primal - ascent.value <= 1e-9 * abs(primal)
    fixed = covariance_objective(problem, np.asarray(result.policy.K),
                                 np.asarray(result.policy.cov))
    assert primal <= fixed + 1e-12 * abs(fixed)


def test_the_line_search_judges_by_the_slope_where_g_is_rounding(monkeypatch):
    # a suite set on which the ascent stalled before the residual reached 1e-6 while it
    # judged steps by the value of g alone
    from irl_msd_ros.core import covariance_dual as module
    from irl_msd_ros.core.expert import sample_demonstrations
    from irl_msd_ros.core.inference import targets_from_states
    from irl_msd_ros.evaluation.suite import demonstration_seed
    from irl_msd_ros.evaluation.tasks import suite_tasks
    task = {s.name: s for s in suite_tasks()}['gen-00'].task
    config = SolverConfig.from_mapping({'matching': 'positions', 'alpha': 0.1,
                                        'sigma0_sq': 1e4, 'support': 'all'})
    states = sample_demonstrations(make_expert(task), 20,
                                   demonstration_seed('gen-00', 0)).states
    targets = reachable_targets(targets_from_states(states, config), task.dynamics())
    problem = make_problem(task.dynamics(), task.initial_mean, task.initial_cov, targets,
                           config, None, task.projection)
    ascent = maximise_covariance_dual(problem)
    assert ascent.status == 'converged' and ascent.residual < 1e-6
    monkeypatch.setattr(module, 'ROUNDING', 0.0)
    assert maximise_covariance_dual(problem).status == 'stalled'
