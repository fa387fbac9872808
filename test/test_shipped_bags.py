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
"""The shipped demonstration bags still give their recorded inference results."""

import json
from pathlib import Path

from irl_msd_ros.cli import main
import numpy as np
import pytest

pytest.importorskip('rclpy.serialization')
BAGS = Path(__file__).resolve().parents[1] / 'bags'


@pytest.mark.parametrize('name,count', [('demonstrations_7', 7), ('demonstrations_20', 20)])
def test_shipped_bag_gives_recorded_result(tmp_path, capsys, name, count):
    out = tmp_path / 'result.json'
    argv = ['infer', str(BAGS / name), '--ignore-velocities', '--quiet', '--json', str(out)]
    assert main(argv) == 0
    got = json.loads(out.read_text())
    want = json.loads((BAGS / f'{name}.result.json').read_text())
    assert got['source']['demonstrations'] == count
    assert got['iterations'] == want['iterations'] and got['converged']
    assert got['critical_steps'] == want['critical_steps']
    # A goal is g = R^+ r / 2 of the full (position, velocity) R: at steps where R is
    # nearly singular it is rounding noise amplified (2e6 at step 40 of the 7-sample bag,
    # changing in the 9th digit with the order of floating-point operations). So goals are
    # compared at the via points, and W g (well conditioned) at every step.
    goals, weights = np.array(got['goals_task']), np.array(got['weights_task'])
    want_goals, want_weights = np.array(want['goals_task']), np.array(want['weights_task'])
    via = [24, 49]
    np.testing.assert_allclose(goals[via], want_goals[via], rtol=1e-9, atol=1e-9)
    linear, want_linear = (np.einsum('tij,tj->ti', w, g) for w, g in
                           ((weights, goals), (want_weights, want_goals)))
    np.testing.assert_allclose(linear, want_linear, rtol=0,
                               atol=1e-9 * np.abs(want_linear).max())
    np.testing.assert_allclose(got['weights_task'], want['weights_task'], rtol=1e-9,
                               atol=1e-12)
    assert got['expected_reward']['learned_controller'] == pytest.approx(
        want['expected_reward']['learned_controller'], rel=1e-10)
