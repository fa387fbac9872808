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
"""The task model, the default task and the expert."""

import json
from pathlib import Path

from irl_msd_ros.core.containers import LinearGaussianDynamics
from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.matching import influenced_coordinates
from irl_msd_ros.core.task import (
    DEFAULT_TASK, DEFAULT_TASK_DICT, load_task, task_from_dict)
import numpy as np
import pytest

PACKAGE_TASK = Path(__file__).resolve().parents[1] / 'irl_msd_ros' / 'tasks' / 'default.yaml'


def test_default_expert_expected_reward(expert):
    # docs/math.md section 12
    assert expert.expected_reward == pytest.approx(-66129.52, rel=1e-6)


def test_default_expert_reaches_the_via_points(task, expert):
    means = task.task_positions(expert.marginals.mean)
    np.testing.assert_allclose(means[24], [10, -5, 3], atol=1e-4)
    np.testing.assert_allclose(means[49], [20, 5, -4], atol=1e-4)


def test_shipped_task_file_equals_builtin_default():
    shipped = load_task(PACKAGE_TASK)
    for field in ('joints', 'dt', 'horizon'):
        assert getattr(shipped, field) == getattr(DEFAULT_TASK, field)
    for field in ('action_cost', 'position_variance', 'velocity_variance', 'initial_mean',
                  'initial_variance', 'projection'):
        np.testing.assert_array_equal(getattr(shipped, field), getattr(DEFAULT_TASK, field))
    assert make_expert(shipped).expected_reward == make_expert(DEFAULT_TASK).expected_reward


def test_json_task_file(tmp_path):
    path = tmp_path / 'task.json'
    path.write_text(json.dumps(DEFAULT_TASK_DICT))
    assert load_task(path).horizon == 50


def test_general_task_shapes():
    data = dict(DEFAULT_TASK_DICT, joints=2, horizon=10, projection=[[1, 0.5]],
                initial_mean=[0, 0, 0, 0], action_cost=[0.1, 0.2],
                via_points=[{'step': 10, 'goal': [1.0], 'weight': [[100.0]]}])
    task = task_from_dict(data)
    expert = make_expert(task)
    assert expert.marginals.mean.shape == (10, 4)
    demos = sample_demonstrations(expert, 3, seed=1)
    assert demos.states.shape == (3, 10, 4) and demos.actions.shape == (3, 9, 2)


def test_sampling_is_seeded_and_prefix_stable(expert):
    a = sample_demonstrations(expert, 5, seed=3)
    b = sample_demonstrations(expert, 7, seed=3)
    np.testing.assert_array_equal(a.states, b.states[:5])
    assert not np.array_equal(a.states, sample_demonstrations(expert, 5, seed=4).states)


@pytest.mark.parametrize('change,message', [
    ({'joints': 0}, 'joints'),
    ({'horizon': 1}, 'horizon'),
    ({'dt': -0.1}, 'dt'),
    ({'dt': 'fast'}, 'dt'),
    ({'action_cost': [0.1, 0.1]}, 'action_cost'),
    ({'action_cost': 0.0}, 'action_cost'),
    ({'position_variance': float('nan')}, 'position_variance'),
    ({'projection': [[1, 2]]}, 'projection'),
    ({'initial_mean': [0, 0]}, 'initial_mean'),
    ({'via_points': [{'step': 60, 'goal': [1, 2, 3], 'weight': 1}]}, 'beyond the horizon'),
    ({'via_points': [{'step': 5, 'goal': [1, 2], 'weight': 1}]}, 'goal'),
    ({'via_points': [{'step': 5, 'goal': [1, 2, 3], 'weight': -1}]}, 'positive definite'),
    ({'via_points': [{'step': 5, 'goal': [1, 2, 3]}]}, 'via_points'),
    ({'speed': 3}, 'unknown field'),
])
def test_invalid_task_fields(change, message):
    with pytest.raises(ValueError, match=message):
        task_from_dict(dict(DEFAULT_TASK_DICT, **change))


def test_missing_field():
    data = dict(DEFAULT_TASK_DICT)
    del data['dt']
    with pytest.raises(ValueError, match="missing field 'dt'"):
        task_from_dict(data)


def test_bad_files(tmp_path):
    with pytest.raises(ValueError, match='No such file'):
        load_task(tmp_path / 'missing.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('joints: [1, 2\n')
    with pytest.raises(ValueError, match='cannot parse'):
        load_task(bad)
    listing = tmp_path / 'list.yaml'
    listing.write_text('- 1\n- 2\n')
    with pytest.raises(ValueError, match='mapping'):
        load_task(listing)


def test_dynamics_are_built_once_and_cannot_be_changed_through_a_caller():
    task = task_from_dict(DEFAULT_TASK_DICT)
    dynamics = task.dynamics()
    assert task.dynamics() is dynamics
    for array in (dynamics.A, dynamics.B, dynamics.b, dynamics.noise):
        with pytest.raises(ValueError, match='read-only'):
            array[...] = 0.0


def test_reachable_positions_are_read_once_per_task(task):
    """Steps 1 and 2 of the double integrator: no action reaches the positions yet."""
    reachable = task.reachable_positions
    positions = np.eye(task.n_state)[:task.joints]
    np.testing.assert_array_equal(
        reachable, influenced_coordinates(task.dynamics(), task.horizon, positions).all(axis=1))
    assert not reachable[0] and not reachable[1] and reachable[2:].all()
    assert task.reachable_positions is reachable and not reachable.flags.writeable


def test_the_dynamics_carry_the_tasks_seconds_per_step():
    task = task_from_dict(dict(DEFAULT_TASK_DICT, dt=0.02))
    dynamics = task.dynamics()
    assert dynamics.dt == 0.02
    assert LinearGaussianDynamics(dynamics.A, dynamics.B, dynamics.b, dynamics.noise).dt is None
    for bad in (0.0, -0.1, float('nan'), float('inf'), True, '0.1'):
        with pytest.raises(ValueError, match='dt'):
            LinearGaussianDynamics(dynamics.A, dynamics.B, dynamics.b, dynamics.noise, dt=bad)
