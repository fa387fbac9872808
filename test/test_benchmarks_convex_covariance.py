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
benchmarks/convex_covariance.py: the fixed point is the optimum of the convex program.

An interior-point solver (Clarabel through cvxpy) minimises MSD-REG's covariance part
independently of the fixed-point iteration; on the built-in task with exact statistics
both must give the same policy and objective, and a fixed point stopped early must be
measurably worse than the program's optimum.
"""

import sys

from conftest import ROOT
import numpy as np
import pytest

sys.path.insert(0, str(ROOT / 'benchmarks'))
convex_covariance = pytest.importorskip('convex_covariance')

from irl_msd_ros.core.expert import make_expert  # noqa: E402,I100
from irl_msd_ros.core.inference import solve  # noqa: E402
from irl_msd_ros.core.irl_msd import make_problem  # noqa: E402
from irl_msd_ros.core.options import SolverConfig  # noqa: E402
from irl_msd_ros.core.targets import reachable_targets  # noqa: E402
from irl_msd_ros.core.task import DEFAULT_TASK  # noqa: E402


@pytest.fixture(scope='module')
def program():
    config = SolverConfig(support='all')     # the program matches every step
    given = make_expert(DEFAULT_TASK).marginals
    # the targets solve() works on; the solves below get the given ones, as in the product
    targets = reachable_targets(given, DEFAULT_TASK.dynamics())
    problem = make_problem(DEFAULT_TASK.dynamics(), DEFAULT_TASK.initial_mean,
                           DEFAULT_TASK.initial_cov, targets, config, None,
                           DEFAULT_TASK.projection)
    return problem, convex_covariance.solve_program(problem, targets.cov), given


def objective_of(problem, targets, **options):
    result = solve(DEFAULT_TASK, targets, SolverConfig.from_mapping({'support': 'all',
                                                                     **options}))
    policy = result.policy
    return convex_covariance.covariance_objective(problem, np.asarray(policy.K),
                                                  np.asarray(policy.cov)), result


def test_the_converged_fixed_point_is_the_programs_optimum(program):
    problem, answer, targets = program
    assert answer.status == 'optimal'
    optimum = convex_covariance.covariance_objective(problem, answer.K, answer.policy_cov)
    fixed, result = objective_of(problem, targets)
    assert result.status == 'converged'
    # neither is lower than the other beyond the solvers' tolerances
    assert abs(fixed - optimum) <= 1e-7 * abs(optimum), (fixed, optimum)
    K = np.asarray(result.policy.K)
    assert np.linalg.norm(answer.K - K) <= 1e-3 * np.linalg.norm(K)
    # the offsets put the mean on the exact mean part's path, as the product's do
    np.testing.assert_allclose(answer.k, result.policy.k, rtol=1e-3,
                               atol=1e-3 * np.abs(result.policy.k).max())


def test_a_fixed_point_stopped_early_is_worse_than_the_optimum(program):
    problem, answer, targets = program
    optimum = convex_covariance.covariance_objective(problem, answer.K, answer.policy_cov)
    early, result = objective_of(problem, targets, max_iterations=2)
    assert result.status == 'max_iterations'
    assert early - optimum > 1e-4 * abs(optimum), (early, optimum)


def test_the_summary_takes_the_worst_gap_and_counts_what_did_not_converge():
    def answer(gap, iterations, status='converged', objective=0.0):
        return {'gap': gap, 'iterations': iterations, 'status': status,
                'objective': objective}

    first = {'fixed': answer(0.5, 20), 'dual': answer(0.4, 60, 'stalled', -1.0)}
    second = {'fixed': answer(1.2, 30, 'max_iterations'), 'dual': answer(1.3, 50)}
    sets = [('gen-01', [], [first]), ('gen-01', [], [second])]
    table = convex_covariance.summary(sets, [0.1])
    assert table.splitlines()[-1] == \
        '| gen-01 | 0.1 | 120.0% | 20-30 | 1 | 130.0% | 50-60 | 1 | 1/2 |'
