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
The shipped demonstration bags against independent truths.

Each bag holds the seeded expert demonstrations its README names (compared with a fresh
simulation, to rounding); ``irl-msd infer BAG`` equals the offline solve on those
simulated states; and the learned goals sit at the true via points within the sampling error of the
demonstrated means (which no method that reads goals from demonstrations escapes).
"""

import json
from pathlib import Path

from irl_msd_ros.cli import main
from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.inference import solve, summarize, targets_from_states
from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.core.task import DEFAULT_TASK
import numpy as np
import pytest

pytest.importorskip('rclpy.serialization')
BAGS = Path(__file__).resolve().parents[1] / 'bags'
SHIPPED = [('demonstrations_7', 7, 0), ('demonstrations_20', 20, 1)]   # bags/README.md


def bag_states(path: Path) -> np.ndarray:
    from irl_msd_ros.bag_io import BagReader, deserialize
    from irl_msd_ros.conversions import msg_to_demonstration
    task = DEFAULT_TASK
    reader = BagReader(path)
    return np.array([msg_to_demonstration(deserialize(m), joints=task.joints,
                                          horizon=task.horizon, dt=task.dt)[0]
                     for m in reader.messages({'/demonstrations'})])


@pytest.mark.parametrize('name,count,seed', SHIPPED)
def test_bag_holds_the_seeded_expert_demonstrations(name, count, seed):
    expected = sample_demonstrations(make_expert(DEFAULT_TASK), count, seed=seed).states
    # equal up to the rounding of the expert's gains, which are recomputed (the compiled
    # backward pass sums in another order than the code that recorded the bags)
    np.testing.assert_allclose(bag_states(BAGS / name), expected, rtol=0,
                               atol=1e-9 * np.abs(expected).max())


@pytest.mark.parametrize('name,count,seed', SHIPPED)
def test_infer_on_the_bag_equals_the_offline_solve(tmp_path, name, count, seed):
    out = tmp_path / 'result.json'
    assert main(['infer', str(BAGS / name), '--quiet', '--json', str(out)]) == 0
    got = json.loads(out.read_text())
    assert got['source']['demonstrations'] == count and got['converged']
    task, config = DEFAULT_TASK, SolverConfig()
    states = sample_demonstrations(make_expert(task), count, seed=seed).states
    targets = targets_from_states(states, config)
    result = solve(task, targets, config)
    goals = summarize(task, targets, result, config)
    assert got['iterations'] == result.iterations
    assert got['critical_steps'] == list(goals.critical_steps)
    np.testing.assert_allclose(np.array(got['weights_task']), goals.weights_task,
                               rtol=1e-9, atol=1e-12 * np.abs(goals.weights_task).max())
    for via in task.via_points:
        np.testing.assert_allclose(got['goals_task'][via.step - 1],
                                   goals.goals_task[via.step - 1], rtol=1e-9)

    # the goals: at the true via points up to the demonstrated mean's own error
    expert = make_expert(task)
    for via in task.via_points:
        true = via.goal
        learned = np.array(got['goals_task'][via.step - 1])
        demonstrated = task.task_positions(targets.mean[via.step - 1])
        floor = np.linalg.norm(demonstrated - true) / np.linalg.norm(true)
        error = np.linalg.norm(learned - true) / np.linalg.norm(true)
        assert error <= floor + 0.01, (via.step, error, floor)
    # and the learned controller is worse than the expert, but not by more than 15%
    gap = (expert.expected_reward - got['expected_reward']['learned_controller']) / \
        abs(expert.expected_reward)
    assert 0 < gap < 0.15
