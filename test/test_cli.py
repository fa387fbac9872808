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
"""The irl-msd command line: results, JSON, and user errors (exit 2, no traceback)."""

import json

from irl_msd_ros.cli import main
import pytest


def run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_infer_known_prints_table_and_writes_json(capsys, tmp_path):
    path = tmp_path / 'result.json'
    status, out, err = run(capsys, 'infer', '--task', 'default', '--known', '--json',
                           str(path), '--quiet')
    assert status == 0, err
    assert 'critical steps (learned): [25, 50]' in out
    result = json.loads(path.read_text())
    for key in ('method', 'iterations', 'converged', 'horizon', 'joints', 'task_dims',
                'sigma0_sq', 'alpha', 'ignore_velocities', 'goals_task', 'weights_task',
                'critical_steps', 'expected_reward', 'history'):
        assert key in result
    assert result['method'] == 'msd-reg' and result['converged'] is True
    assert len(result['goals_task']) == 50 and len(result['goals_task'][0]) == 3
    assert len(result['weights_task'][24]) == 3
    assert result['critical_steps'] == [25, 50]
    gap = 1 - result['expected_reward']['learned_controller'] / \
        result['expected_reward']['expert']
    assert abs(gap) == pytest.approx(0.0362, abs=1e-3)
    assert len(result['history']['expected_reward']) == result['iterations'] + 1


def test_infer_simulate_is_reproducible(capsys, tmp_path):
    outputs = []
    for name in ('a.json', 'b.json'):
        status, _, err = run(capsys, 'infer', '--simulate', '7', '--seed', '3',
                             '--ignore-velocities', '--json', str(tmp_path / name))
        assert status == 0, err
        outputs.append(json.loads((tmp_path / name).read_text()))
    assert outputs[0]['goals_task'] == outputs[1]['goals_task']
    assert outputs[0]['ignore_velocities'] is True


@pytest.mark.parametrize('method', ['msd-acl', 'maxcausalent'])
def test_other_methods(capsys, method):
    status, out, err = run(capsys, 'infer', '--known', '--method', method,
                           '--iterations', '30', '--json', '-')
    assert status == 0, err
    assert json.loads(out[out.index('{'):])['method'] == method


@pytest.mark.parametrize('argv,message', [
    (['infer', '--known', '--method', 'magic'], 'unknown method'),
    (['infer', '--task', 'nope.yaml', '--known'], 'nope.yaml'),
    (['infer', '--simulate', '5'], '--seed'),
    (['infer'], 'give a BAG, --known or --simulate'),
    (['infer', '--known', '--alpha', '-1'], 'alpha'),
    (['infer', '--simulate', '5', '--seed', '1', '--shrinkage', 'x'], 'shrinkage'),
    (['frobnicate'], 'invalid choice'),
])
def test_user_errors_exit_2(capsys, argv, message):
    status, _, err = run(capsys, *argv)
    assert status == 2
    assert message in err
    assert 'Traceback' not in err
    assert len(err.strip().splitlines()) == 1


def test_bad_task_file_fields(capsys, tmp_path):
    path = tmp_path / 'task.yaml'
    path.write_text('joints: 3\ndt: 0.1\n')
    status, _, err = run(capsys, 'infer', '--task', str(path), '--known')
    assert status == 2 and "missing field 'horizon'" in err
