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
"""benchmarks/goal_extraction_ab.py: the velocity-thresholded goal rule that was tried."""

from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import goal_extraction_ab  # noqa: E402
from irl_msd_ros.core.extraction import extract_goals  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402


def _random_reward(rng, T: int, joints: int):
    n = 2 * joints
    factors = rng.standard_normal((T, n, n))
    S = factors @ np.swapaxes(factors, 1, 2) + 0.5 * np.eye(n)
    return S, rng.standard_normal((T, n)), rng.standard_normal((T, n))


def test_without_weak_velocities_it_is_the_products_rule():
    """Expanded at any mean, the Schur complement's goals are the same (closed form)."""
    rng = np.random.default_rng(4)
    T, joints = 6, 3
    S, lin, mean = _random_reward(rng, T, joints)
    projection = rng.standard_normal((2, joints))
    cov = np.tile(np.eye(2 * joints), (T, 1, 1))
    reachable = np.ones(T)
    product = extract_goals(S, lin, projection, mean[:, :joints], cov, reachable=reachable)
    alternative = goal_extraction_ab.velocity_thresholded_goals(
        S, lin, projection, mean, cov, 1e-3, reachable)
    np.testing.assert_allclose(alternative.goals_task, product.goals_task, rtol=1e-9)
    np.testing.assert_allclose(alternative.weights_task, product.weights_task, rtol=1e-9)


def test_a_weak_reward_on_the_predicted_position_becomes_a_goal():
    """
    Why the rule was not adopted: ``-(c'(x + dt v) - b)^2`` alone has no position goal.

    Its velocity weight is judged against the strongest velocity weight (step 1), the
    position weight that holding ``v`` uncovers against the via point's (step 2).
    """
    T, joints, dt = 3, 2, 0.1
    c = np.array([1.0, 0.5])
    u = np.concatenate([c, dt * c])
    S = np.zeros((T, 4, 4))
    lin = np.zeros((T, 4))
    S[0, 2:, 2:] = np.eye(2)                           # a velocity weight only
    S[1, :2, :2] = np.eye(2)                           # a via point at (1, -1)
    lin[1, :2] = 2.0 * np.array([1.0, -1.0])
    S[2] = 0.05 * np.outer(u, u)                       # on x + dt v, weak
    lin[2] = 2.0 * 0.05 * 3.0 * u
    mean = np.zeros((T, 4))
    cov = np.tile(np.eye(4), (T, 1, 1))
    product = extract_goals(S, lin, np.eye(joints), mean, cov)
    alternative = goal_extraction_ab.velocity_thresholded_goals(
        S, lin, np.eye(joints), mean, cov, 1e-3, np.ones(T))
    np.testing.assert_allclose(product.goals_task[1], [1.0, -1.0])
    np.testing.assert_allclose(alternative.goals_task[1], [1.0, -1.0])
    assert np.all(np.isnan(product.goals_task[2]))     # v maximised out: W = 0
    # v held at the mean: a position goal on c'x = 3 appears
    assert alternative.determined[2] == 1
    assert alternative.goals_task[2] @ c == pytest.approx(3.0)


def test_one_solve_is_scored_with_both_rules(capsys):
    assert goal_extraction_ab.main(['--tasks', 'builtin', '--counts', '0', '--methods',
                                    'maxcausalent', '--jobs', '1']) == 0
    out = capsys.readouterr().out
    # MaxCausalEnt-IRL with full matching on the built-in task: the product finds no
    # goal at a via point (measured), the alternative one within 5%
    assert 'maxcausalent: 1 solves' in out and 'finite 0 -> 1, within 5% 0 -> 1' in out


def test_unknown_task_is_refused():
    with pytest.raises(SystemExit) as refused:
        goal_extraction_ab.main(['--tasks', 'nope'])
    assert refused.value.code == 2
