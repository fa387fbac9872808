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

from irl_msd_ros.cli import main, parse_overrides
import pytest


def run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_infer_known_prints_table_and_writes_json(capsys, tmp_path):
    path = tmp_path / 'result.json'
    # the thesis' objective (every step's covariance matched) and its 3.62% gap
    status, out, err = run(capsys, 'infer', '--task', 'default', '--known', '--json',
                           str(path), '--matching', 'full', '--sigma0-sq', '1e4',
                           '--support', 'all')
    assert status == 0, err
    assert 'critical steps (learned): [25, 50]' in out
    result = json.loads(path.read_text())
    for key in ('method', 'iterations', 'converged', 'horizon', 'joints', 'task_dims',
                'options', 'goals_task', 'weights_task', 'critical_steps', 'expected_reward',
                'history'):
        assert key in result
    assert result['method'] == 'msd-reg' and result['converged'] is True
    assert result['rounding_level'] is None   # converged below tolerance
    assert result['options']['sigma0_sq'] == 1e4
    assert len(result['goals_task']) == 50 and len(result['goals_task'][0]) == 3
    assert len(result['weights_task'][24]) == 3
    assert result['critical_steps'] == [25, 50]
    gap = 1 - result['expected_reward']['learned_controller'] / \
        result['expected_reward']['expert']
    assert abs(gap) == pytest.approx(0.0362, abs=1e-3)
    assert len(result['history']['expected_reward']) == result['iterations'] + 1


def test_json_to_stdout_is_only_json_and_quiet_is_quiet(capsys):
    status, out, err = run(capsys, 'infer', '--known', '--json', '-')
    assert status == 0, err
    json.loads(out)                               # nothing else on stdout
    assert 'critical steps' in err                # the table went to stderr
    status, out, err = run(capsys, 'infer', '--known', '--json', '-', '--quiet')
    assert status == 0 and json.loads(out) and err == ''
    status, out, err = run(capsys, 'infer', '--known', '--quiet')
    assert status == 0 and out == '' and err == ''


def test_undetermined_goals_are_null_in_the_json(capsys):
    status, out, err = run(capsys, 'infer', '--simulate', '7', '--seed', '1', '--json', '-',
                           '--quiet', '--goal-threshold', '0.5')
    assert status == 0, err
    goals = json.loads(out)['goals_task']
    assert any(row[0] is None for row in goals)
    assert not any(isinstance(v, float) and v != v for row in goals for v in row)


def test_table_columns_stay_apart_for_large_values():
    from irl_msd_ros.cli import format_table
    from irl_msd_ros.core.task import DEFAULT_TASK
    result = {'method': 'msd-reg', 'iterations': 3, 'status': 'converged',
              'wall_time_s': 0.1, 'critical_steps': [25], 'task_dims': 3,
              'goals_task': [[181708.17584, -148156.11552, 3e9]] * 50,
              'weight_trace': [1e12] * 50}
    for line in format_table(result, DEFAULT_TASK).splitlines()[3:]:
        cells = line.split()
        assert len(cells) >= 8, line              # every number is its own column


def test_table_columns_line_up_for_a_one_dimensional_task_space():
    from irl_msd_ros.cli import format_table
    from irl_msd_ros.core.task import task_from_dict
    task = task_from_dict({'joints': 1, 'dt': 0.1, 'horizon': 4, 'projection': [[1]],
                           'action_cost': 0.01, 'position_variance': 0.05,
                           'velocity_variance': 1.0, 'initial_variance': 0.01,
                           'via_points': [{'step': 3, 'goal': [0.5], 'weight': 1}]})
    result = {'method': 'msd-reg', 'iterations': 3, 'status': 'converged',
              'wall_time_s': 0.1, 'critical_steps': [3], 'task_dims': 1,
              'goals_task': [[0.55729]] * 4, 'weight_trace': [6.47882] * 4}
    header, row = format_table(result, task).splitlines()[2:4]
    assert header.split() == ['step', 'learned', 'task-space', 'goal', 'weight', 'tr',
                              'true', 'goal'], header
    # each title ends where its column's numbers end
    for title, number in (('goal', '0.55729'), ('weight tr', '6.47882'),
                          ('true goal', '0.50000')):
        assert header.index(title) + len(title) == row.index(number) + len(number), \
            (header, row)


def test_broken_pipe_ends_silently(tmp_path):
    import subprocess
    import sys
    command = (f'{sys.executable} -m irl_msd_ros.cli infer --known --json - --quiet '
               f'| head -c 10')
    done = subprocess.run(['bash', '-o', 'pipefail', '-c', command], capture_output=True,
                          text=True, timeout=120)
    assert 'Traceback' not in done.stderr and 'BrokenPipe' not in done.stderr, done.stderr
    assert done.returncode == 0


def test_infer_simulate_is_reproducible(capsys, tmp_path):
    outputs = []
    for name in ('a.json', 'b.json'):
        status, _, err = run(capsys, 'infer', '--simulate', '7', '--seed', '3',
                             '--ignore-velocities', '--json', str(tmp_path / name))
        assert status == 0, err
        outputs.append(json.loads((tmp_path / name).read_text()))
    assert outputs[0]['goals_task'] == outputs[1]['goals_task']
    assert outputs[0]['options']['matching'] == 'positions'


@pytest.mark.parametrize('method', ['msd-acl', 'maxcausalent'])
def test_other_methods(capsys, method):
    status, out, err = run(capsys, 'infer', '--known', '--method', method,
                           '--iterations', '30', '--json', '-')
    assert status == 0, err
    assert json.loads(out)['method'] == method


@pytest.mark.parametrize('argv,message', [
    (['infer', '--known', '--method', 'magic'], 'method'),
    (['infer', '--task', 'nope.yaml', '--known'], 'nope.yaml'),
    (['infer', '--simulate', '5'], '--seed'),
    (['infer'], 'give a BAG, --known or --simulate'),
    (['infer', '--known', '--alpha', '-1'], 'alpha'),
    (['infer', '--simulate', '5', '--seed', '1', '--covariance', 'x'], 'covariance'),
    (['infer', '--known', '--method', 'msd-acl', '--step', 'anderson'], 'step'),
    (['frobnicate'], 'invalid choice'),
    (['evaluate', '--quick', '--set', 'goal_treshold=1'], 'goal_treshold'),
    (['evaluate', '--quick', '--set', 'tolerance=-1'], 'tolerance'),
    (['evaluate', '--quick', '--set', 'tolerance'], 'NAME=VALUE'),
    (['evaluate', '--quick', '--set', 'exact_mean=maybe'], 'exact_mean'),
    (['evaluate', '--quick', '--methods', 'msd-magic'], 'invalid choice'),
    (['evaluate', '--quick', '--methods', 'msd-acl'], 'methods: msd-acl not in'),
    (['evaluate', '--combine', 'a'], 'at least two parts'),
    (['evaluate', '--combine', 'a', 'b', '--quick', '--jobs', '2'],
     '--combine runs nothing: --quick, --jobs would be ignored'),
    (['evaluate', '--combine', 'nowhere-a', 'nowhere-b'], 'nowhere-a: cannot be read'),
])
def test_user_errors_exit_2(capsys, argv, message):
    status, _, err = run(capsys, *argv)
    assert status == 2
    assert message in err
    assert 'Traceback' not in err


def test_evaluate_a_part_of_the_suite(capsys, tmp_path):
    status, out, err = run(capsys, 'evaluate', '--quick', '--methods', 'msd-reg',
                           '--matchings', 'task', '--jobs', '1', '--out', str(tmp_path))
    assert status == 0, err
    records = json.loads((tmp_path / 'results.json').read_text())['records']
    assert records and {(r['method'], r['matching']) for r in records} == {
        ('msd-reg', 'task')}
    text = (tmp_path / 'README.md').read_text()
    assert '--methods msd-reg --matchings task' in text
    assert 'Methods: msd-reg; matchings: task.' in text
    assert '| critical steps, 20 demonstrations: recall |' in out


def test_cli_flags_are_the_options():
    """Every solver option has its flag, with the option's default in the help."""
    from irl_msd_ros.cli import build_parser
    from irl_msd_ros.core.options import PARAMETERS
    help_text = build_parser()._subparsers._group_actions[0].choices['infer'].format_help()
    for parameter in PARAMETERS:
        assert parameter.flag in help_text


def test_demo_runs_the_graph_and_shuts_down_without_spurious_errors(tmp_path):
    """``make demo``: five nodes, a bag, a replay; nothing after the result but logs."""
    import os
    import subprocess
    import sys
    pytest.importorskip('rclpy')
    env = dict(os.environ, ROS_DOMAIN_ID='90')
    done = subprocess.run([sys.executable, '-m', 'irl_msd_ros.cli', 'demo', '--out',
                           str(tmp_path / 'demo')], capture_output=True, text=True,
                          timeout=300, env=env)
    assert done.returncode == 0, done.stdout + done.stderr
    assert 'replayed through the player' in done.stdout
    assert 'critical steps (learned): [' in done.stdout
    for noise in ('Traceback', 'never retrieved', 'Destroyable', 'Exception'):
        assert noise not in done.stderr, done.stderr
    assert (tmp_path / 'demo' / 'metadata.yaml').is_file()


def test_set_values_are_parsed_as_the_options_types():
    # YAML would read 1e-3 as a string; the option's type decides
    assert parse_overrides(['goal_threshold=1e-3', 'exact_mean=false', 'anderson_depth=4',
                            'covariance=oas']) == {
        'goal_threshold': 1e-3, 'exact_mean': False, 'anderson_depth': 4,
        'covariance': 'oas'}
