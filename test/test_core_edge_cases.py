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
Numerical edge cases: the solver returns finite results (or a clear error), documented.

Behaviour measured here (the default configuration): every case below converges with a
finite reward; the expected-reward gap is small with known statistics and grows with
what the data cannot carry (3 samples of a 24-dimensional state, identical
demonstrations, which give the 1e-12 variance floor).  Long horizons converge too
(``test_long_horizons_converge``).
"""

import warnings

from irl_msd_ros.core import irl_msd as irl_msd_module
from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.inference import solve
from irl_msd_ros.core.irl_msd import irl_msd
from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.core.targets import estimate_targets
from irl_msd_ros.core.task import (
    default_projection, DEFAULT_TASK, DEFAULT_TASK_DICT, task_from_dict)
import numpy as np
import pytest


def task(**changes):
    data = dict(DEFAULT_TASK_DICT)
    data.update(changes)
    return task_from_dict(data)


CASES = {
    'horizon 2': {'horizon': 2, 'via_points': [{'step': 2, 'goal': [1, 2, 3], 'weight': 1e4}]},
    '1 joint': {'joints': 1, 'initial_mean': [0, 0], 'projection': [[1.0]],
                'via_points': [{'step': 25, 'goal': [1.0], 'weight': 1e4},
                               {'step': 50, 'goal': [2.0], 'weight': 1e4}]},
    '12 joints': {'joints': 12, 'initial_mean': [0] * 24,
                  'projection': default_projection(12).tolist()},
    'via point only at step 1': {'via_points': [{'step': 1, 'goal': [0.1, 0, 0],
                                                 'weight': 1e4}]},
    'via point only at T': {'via_points': [{'step': 50, 'goal': [20, 5, -4], 'weight': 5e4}]},
    'weights 1e9': {'via_points': [{'step': 25, 'goal': [10, -5, 3], 'weight': 1e9},
                                   {'step': 50, 'goal': [20, 5, -4], 'weight': 1e9}]},
    'noise 1e-9': {'position_variance': 1e-9, 'velocity_variance': 1e-9,
                   'initial_variance': 1e-9},
}


@pytest.mark.parametrize('source', ['known', '3 samples', '7 identical'])
@pytest.mark.parametrize('case', sorted(CASES))
def test_edge_case_gives_finite_result(case, source):
    t = task(**CASES[case])
    expert = make_expert(t)
    if source == 'known':
        targets = expert.marginals
    elif source == '3 samples':
        targets = estimate_targets(sample_demonstrations(expert, 3, seed=0).states)
    else:
        one = sample_demonstrations(expert, 1, seed=0).states
        targets = estimate_targets(np.repeat(one, 7, axis=0))
    with warnings.catch_warnings():
        warnings.simplefilter('error')  # an overflow anywhere fails the test
        # the product path: targets lifted to the dynamics noise, then the solver
        result = solve(t, targets, SolverConfig(max_iterations=500),
                       true_reward=t.true_reward())
    assert result.converged, result.status
    assert np.all(np.isfinite(result.reward.M))
    assert np.isfinite(result.history['expected_true_reward'][-1])
    if source == 'known' and case != 'via point only at step 1':
        # (at step 1 nothing can be influenced: the expert takes no action at all, while
        # the soft model behind MSD-REG has to explain its spread with state weights that
        # make the learned controller act; measured gap 32% of a return of -300)
        gap = (expert.expected_reward - result.history['expected_true_reward'][-1]) / \
            abs(expert.expected_reward)
        assert gap < 0.2


def long_task(horizon: int):
    """Return the benchmark's long task: 7 joints, via points at T/2 and T."""
    return task(joints=7, initial_mean=[0] * 14, projection=default_projection(7).tolist(),
                horizon=horizon,
                via_points=[{'step': horizon // 2, 'goal': [10, -5, 3], 'weight': 5e4},
                            {'step': horizon, 'goal': [20, 5, -4], 'weight': 5e4}])


@pytest.mark.parametrize('horizon', [200, 500, 1000, 2000])
@pytest.mark.parametrize('matching', ['task', 'positions'])
def test_long_horizons_converge(horizon, matching):
    """7 joints, via points at T/2 and T (the benchmark's long tasks), default solver."""
    t = long_task(horizon)
    result = irl_msd(t.dynamics(), t.initial_mean, t.initial_cov, make_expert(t).marginals,
                     SolverConfig(matching=matching), projection=t.projection)
    assert result.converged, (result.status, result.history['residual'][-3:])
    assert np.all(np.isfinite(result.reward.M))


def test_a_stalled_solve_stops_at_the_maps_rounding(monkeypatch):
    """
    T = 2000, 7 joints, task matching: the map's rounding (4.7e-6) lies above tolerance.

    The residual falls to 1e-6 in 16 iterations and then wanders at 1e-6 to 5e-6 whatever
    the step; before the stall rule the solve ended when the wandering happened to dip
    below tolerance (266 iterations).  The rule stops it at its rounding level, and the
    answer is the long solve's within that level.
    """
    t = long_task(2000)
    targets = make_expert(t).marginals
    result = solve(t, targets, SolverConfig())
    level = result.extras['rounding_level']
    assert result.converged
    assert level > SolverConfig().tolerance
    assert result.iterations <= 2 * irl_msd_module.STALL_ITERATIONS + 20
    assert result.history['residual'][-1] <= irl_msd_module.ROUNDING_MARGIN * level
    assert result.convergence == f"converged at the map's rounding level {level:.2g}"
    monkeypatch.setattr(irl_msd_module, 'STALL_ITERATIONS', 10 ** 9)   # the rule off
    reference = solve(t, targets, SolverConfig())
    assert reference.converged and 'rounding_level' not in reference.extras
    assert reference.iterations > result.iterations
    difference = np.linalg.norm(result.state_cost - reference.state_cost) / \
        np.linalg.norm(reference.state_cost)
    assert difference <= irl_msd_module.ROUNDING_MARGIN * level


@pytest.mark.parametrize('unevaluable', [False, True])
def test_a_stall_above_the_rounding_does_not_stop(monkeypatch, unevaluable):
    """
    A fixed step that oscillates (residual 0.1) measures a rounding level of ~1e-13.

    A level that could not be measured (``inf``: the perturbed iterate failed) stops
    nothing either.
    """
    levels = []
    measure = irl_msd_module._MsdProblem.rounding_level

    def recorded(problem, ev):
        levels.append(measure(problem, ev))
        return np.inf if unevaluable else levels[-1]

    monkeypatch.setattr(irl_msd_module._MsdProblem, 'rounding_level', recorded)
    result = solve(DEFAULT_TASK, make_expert(DEFAULT_TASK).marginals,
                   SolverConfig(step='fixed', damping=0.7, alpha=0.01, sigma0_sq=1e3,
                                max_iterations=60))
    assert result.status == 'max_iterations'
    assert min(result.history['residual']) > 1e-2
    assert levels and max(levels) < 1e-10
    assert 'rounding_level' not in result.extras
    assert result.convergence == 'not converged (max_iterations)'
