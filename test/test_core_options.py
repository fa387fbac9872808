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
"""The solver configuration: one home for every option's default, range and validation."""

from dataclasses import replace

from irl_msd_ros.core.containers import LinearGaussianDynamics
from irl_msd_ros.core.options import (
    BY_NAME, DEFAULT_ACL_STEP, DEFAULT_MAX_ITERATIONS, MATCHINGS, METHODS, PARAMETERS,
    SIGMA0_NOISE_RATIO, SolverConfig, STEP_RULES)
from irl_msd_ros.core.steps import RULES
from irl_msd_ros.core.task import DEFAULT_TASK, task_from_dict
import numpy as np
import pytest


def test_defaults_are_the_parameters_defaults():
    config = SolverConfig()
    for parameter in PARAMETERS:
        assert getattr(config, parameter.name) == parameter.default
    assert config.to_mapping() == {p.name: p.default for p in PARAMETERS}
    assert SolverConfig.from_mapping(config.to_mapping()) == config


def test_step_rules_are_the_registry():
    assert STEP_RULES == tuple(RULES)
    assert set(BY_NAME['step'].choices) == {''} | set(RULES)


@pytest.mark.parametrize('name,value', [
    ('method', 'magic'), ('matching', 'velocities'),
    ('sigma0_sq', -1.0), ('sigma0_sq', float('nan')), ('sigma0_sq', float('inf')),
    ('alpha', 'one'), ('damping', 1.5), ('min_step', 0.0), ('anderson_depth', 0),
    ('anderson_depth', 2.5), ('anderson_mixing', 0.0), ('max_iterations', -1),
    ('tolerance', 0.0), ('clip', 'soft'), ('clip_level', 0.5), ('covariance', 'ledoit'),
    ('goal_threshold', 2.0), ('exact_mean', 1), ('step', 'newton'), ('basis', -3),
    ('learning_rate', True), ('acl_step', -0.5), ('acl_step', 1e4)])
def test_invalid_values_name_the_parameter(name, value):
    with pytest.raises(ValueError, match=name):
        SolverConfig.from_mapping({name: value})


def test_unknown_names_and_incompatible_steps():
    with pytest.raises(ValueError, match='unknown option.*ignore_velocity'):
        SolverConfig.from_mapping({'ignore_velocity': True})
    with pytest.raises(ValueError, match='not available for msd-acl'):
        SolverConfig.from_mapping({'method': 'msd-acl', 'step': 'anderson'})


def test_from_mapping_is_atomic_over_its_base():
    base = SolverConfig.from_mapping({'sigma0_sq': 10.0})
    with pytest.raises(ValueError, match='tolerance'):
        SolverConfig.from_mapping({'alpha': 0.5, 'tolerance': -1.0}, base=base)
    assert base.alpha == 1.0 and base.sigma0_sq == 10.0   # frozen, untouched
    changed = SolverConfig.from_mapping({'alpha': 0.5}, base=base)
    assert (changed.alpha, changed.sigma0_sq) == (0.5, 10.0)


def test_integers_are_accepted_for_floats_and_coerced():
    config = SolverConfig.from_mapping({'sigma0_sq': 1000, 'max_iterations': 20.0})
    assert isinstance(config.sigma0_sq, float) and config.sigma0_sq == 1000.0
    assert isinstance(config.max_iterations, int) and config.max_iterations == 20


@pytest.mark.parametrize('method', METHODS)
def test_effective_step_and_iteration_limit(method):
    config = SolverConfig(method=method)
    assert config.iteration_limit == DEFAULT_MAX_ITERATIONS[method]
    assert replace(config, max_iterations=7).iteration_limit == 7
    expected = {'msd-reg': 'anderson', 'msd-acl': 'literal', 'maxcausalent': ''}[method]
    assert config.step_rule == expected
    assert config.uses_exact_mean == (method == 'msd-reg')


def test_every_parameter_describes_itself():
    for parameter in PARAMETERS:
        text = parameter.help_text()
        assert parameter.description in text and 'default' in text
        if parameter.low is not None:
            assert parameter.range_text() in ('> 0', '>= 0') or \
                parameter.range_text().startswith('in ')


def test_acl_step_in_effect_is_the_matchings_default_unless_set():
    assert set(DEFAULT_ACL_STEP) == set(MATCHINGS)
    for matching in MATCHINGS:
        config = SolverConfig.from_mapping({'method': 'msd-acl', 'matching': matching})
        assert config.acl_step == 0.0
        assert config.acl_step_in_effect == DEFAULT_ACL_STEP[matching]
        chosen = SolverConfig.from_mapping({'acl_step': 3.0}, base=config)
        assert chosen.acl_step_in_effect == 3.0
    # the suite's choice (README, "Defaults chosen on the suite"); the thesis' 1 for full
    assert (DEFAULT_ACL_STEP['task'], DEFAULT_ACL_STEP['full']) == (0.25, 1.0)


def test_sigma0_sq_in_effect_follows_the_dynamics_noise_unless_set():
    config = SolverConfig()
    assert config.sigma0_sq == 0.0
    # the built-in task: velocity variance 1 per step, dt 0.1: 100 in action units, and
    # the thesis-task default 1e5 to the bit
    assert DEFAULT_TASK.dynamics().action_noise == pytest.approx(100.0, rel=1e-12)
    assert config.reference_variance(DEFAULT_TASK.dynamics()) == 1e5
    # per joint noise and another rate: the mean of velocity_variance / dt^2
    task = task_from_dict({'joints': 2, 'dt': 0.01, 'horizon': 5, 'action_cost': 0.01,
                           'position_variance': 0.0, 'velocity_variance': [1e-4, 3e-4],
                           'initial_variance': 0.0, 'projection': [[1.0, 0.0]]})
    assert task.dynamics().action_noise == pytest.approx(2.0, rel=1e-12)
    assert config.reference_variance(task.dynamics()) == pytest.approx(
        SIGMA0_NOISE_RATIO * 2.0, rel=1e-11)
    assert SolverConfig(sigma0_sq=7.0).reference_variance(task.dynamics()) == 7.0


def test_action_noise_is_the_noise_through_the_pseudo_inverse_of_B():
    rng = np.random.default_rng(3)
    A, B = rng.standard_normal((4, 4)), rng.standard_normal((4, 2))
    root = rng.standard_normal((4, 4))
    dynamics = LinearGaussianDynamics(A, B, np.zeros(4), root @ root.T)
    # a = B^+ eps is the action that moves the state along eps' actuated part
    actions = rng.standard_normal((200000, 4)) @ root.T @ np.linalg.pinv(B).T
    assert dynamics.action_noise == pytest.approx(actions.var(axis=0).mean(), rel=0.02)


def test_sigma0_sq_0_without_actuated_noise_names_the_parameter():
    task = task_from_dict({'joints': 1, 'dt': 0.1, 'horizon': 5, 'action_cost': 0.01,
                           'position_variance': 0.05, 'velocity_variance': 0.0,
                           'initial_variance': 0.0, 'projection': [[1.0]]})
    with pytest.raises(ValueError, match='sigma0_sq: 0 takes the reference variance'):
        SolverConfig().reference_variance(task.dynamics())
    assert SolverConfig(sigma0_sq=1e5).reference_variance(task.dynamics()) == 1e5
