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

Behaviour measured here (MSD-REG, Anderson step): every case below converges with a
finite reward; the expected-reward gap is small with known statistics and grows with
what the data cannot carry (3 samples of a 24-dimensional state, identical
demonstrations, which give the 1e-12 variance floor).  A 2000-step horizon stays finite
within its iteration budget, but like T = 1000 it is not expected to converge (README).
"""

import warnings

from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.irl_msd import irl_msd, MsdOptions
from irl_msd_ros.core.targets import estimate_targets
from irl_msd_ros.core.task import default_projection, DEFAULT_TASK_DICT, task_from_dict
import numpy as np
import pytest


def task(**changes):
    data = dict(DEFAULT_TASK_DICT)
    data.update(changes)
    return task_from_dict(data)


CASES = {
    'horizon 2': dict(horizon=2, via_points=[{'step': 2, 'goal': [1, 2, 3], 'weight': 1e4}]),
    '1 joint': dict(joints=1, initial_mean=[0, 0], projection=[[1.0]],
                    via_points=[{'step': 25, 'goal': [1.0], 'weight': 1e4},
                                {'step': 50, 'goal': [2.0], 'weight': 1e4}]),
    '12 joints': dict(joints=12, initial_mean=[0] * 24,
                      projection=default_projection(12).tolist()),
    'via point only at step 1': dict(via_points=[{'step': 1, 'goal': [0.1, 0, 0],
                                                  'weight': 1e4}]),
    'via point only at T': dict(via_points=[{'step': 50, 'goal': [20, 5, -4], 'weight': 5e4}]),
    'weights 1e9': dict(via_points=[{'step': 25, 'goal': [10, -5, 3], 'weight': 1e9},
                                    {'step': 50, 'goal': [20, 5, -4], 'weight': 1e9}]),
    'noise 1e-9': dict(position_variance=1e-9, velocity_variance=1e-9, initial_variance=1e-9),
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
        result = irl_msd(t.dynamics(), t.initial_mean, t.initial_cov, targets,
                         MsdOptions(step='anderson', max_iterations=500),
                         true_reward=t.true_reward())
    assert result.converged, result.status
    assert np.all(np.isfinite(result.reward.M))
    assert np.isfinite(result.history['expected_true_reward'][-1])
    if source == 'known':
        gap = (expert.expected_reward - result.history['expected_true_reward'][-1]) / \
            abs(expert.expected_reward)
        assert gap < 0.2


def test_horizon_2000_stays_finite():
    t = task(horizon=2000, via_points=[{'step': 1000, 'goal': [10, -5, 3], 'weight': 5e4},
                                       {'step': 2000, 'goal': [20, 5, -4], 'weight': 5e4}])
    result = irl_msd(t.dynamics(), t.initial_mean, t.initial_cov, make_expert(t).marginals,
                     MsdOptions(max_iterations=20))
    assert result.status in ('converged', 'max_iterations')
    assert np.all(np.isfinite(result.reward.M))
