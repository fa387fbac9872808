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
"""benchmarks/acl_integrators.py: MSD-ACL's flow integrated by other schemes."""

import importlib
from pathlib import Path
import sys

from irl_msd_ros.core.expert import make_expert
from irl_msd_ros.core.inference import solve
from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.core.results import relative_gap
from irl_msd_ros.evaluation.tasks import builtin_task
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
acl_integrators = importlib.import_module('acl_integrators')


def test_euler_is_msd_acl_and_heun_spends_two_evaluations_per_step():
    suite_task = builtin_task()
    task, expert = suite_task.task, make_expert(suite_task.task)
    euler = acl_integrators.integrate(acl_integrators.Flow(suite_task, 0, 1e3), 'euler',
                                      0.25, [0.5, 1.0])
    assert [evaluations for _, evaluations in euler.values()] == [3, 5]
    # the same iterates as the solver's MSD-ACL at acl_step 0.25 (2 and 4 iterations)
    config = SolverConfig(method='msd-acl', sigma0_sq=1e3, acl_step=0.25, max_iterations=4,
                          tolerance=1e-300)
    history = solve(task, expert.marginals, config,
                    true_reward=task.true_reward()).history['expected_true_reward']
    for s, iteration in ((0.5, 2), (1.0, 4)):
        expected = relative_gap(history[iteration], expert.expected_reward)
        assert euler[s][0] == pytest.approx(expected, rel=1e-9)
    heun = acl_integrators.integrate(acl_integrators.Flow(suite_task, 0, 1e3), 'heun',
                                     0.5, [1.0])
    assert heun[1.0][1] == 5 and heun[1.0][0] != euler[1.0][0]
    text = acl_integrators.table([('builtin', 'euler 0.25', euler)], [0.5, 1.0, 2.0])
    assert text.splitlines()[0] == '| task | scheme | s = 0.5 | s = 1 | s = 2 |'
    assert text.splitlines()[2].endswith(f'{100 * euler[1.0][0]:.2f}% (5) | - |')


def test_the_adaptive_step_shrinks_where_the_slopes_disagree():
    flow = acl_integrators.Flow(builtin_task(), 0, 1e3)
    out = acl_integrators.integrate(flow, 'adaptive', 1e-3, [0.25])
    # a tolerance this tight rejects the first step of 0.25 and takes smaller ones
    assert out and out[0.25][1] > 3
