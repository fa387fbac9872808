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
"""benchmarks/heldout.py: the defaults on generated tasks the suite does not hold."""

import json
from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import heldout  # noqa: E402
import pytest  # noqa: E402


def test_seeds_of_the_suite_are_refused():
    with pytest.raises(SystemExit) as refused:
        heldout.main(['--first', '10', '--stop', '14'])
    assert refused.value.code == 2


def test_one_small_task_is_scored_in_the_suites_format(tmp_path, capsys):
    out = tmp_path / 'heldout.json'
    assert heldout.main(['--first', '104', '--stop', '105', '--seeds', '1', '--jobs', '1',
                         '--out', str(out)]) == 0
    data = json.loads(out.read_text())
    assert data['seeds'] == [104, 105] and list(data['descriptions']) == ['gen-104']
    # known statistics, N = 7 (2 joints), 20 and 50; MSD-REG with two matchings
    assert {(row['count'], row['matching']) for row in data['by_count']} == {
        (count, matching) for count in (0, 7, 20, 50) for matching in ('task', 'positions')}
    assert all(row['method'] == 'msd-reg' and row['converged'] == row['solves']
               for row in data['by_count'])
    names = [row['target'] for row in data['targets']]
    assert names and not any(name.startswith(('arm7', 'maxcausalent')) for name in names)
    assert '| gen-104 |' in capsys.readouterr().out


def test_msd_acl_and_an_option_against_the_defaults(tmp_path):
    out = tmp_path / 'acl.json'
    assert heldout.main(['--first', '104', '--stop', '105', '--seeds', '1', '--jobs', '1',
                         '--method', 'msd-acl', '--set', 'acl_step=1', '--out',
                         str(out)]) == 0
    data = json.loads(out.read_text())
    assert data['method'] == 'msd-acl' and data['overrides'] == {'acl_step': 1.0}
    assert data['by_count'] and all(row['method'] == 'msd-acl' for row in data['by_count'])
    # the suite's budget for MSD-ACL, as in `irl-msd evaluate`
    assert all(row['iterations_max'] <= 300 for row in data['by_count'])
    with pytest.raises(SystemExit) as refused:
        heldout.main(['--set', 'acl_step=-1', '--out', str(tmp_path / 'x.json')])
    assert refused.value.code == 2 and not (tmp_path / 'x.json').exists()


def test_the_tasks_at_another_rate(tmp_path, capsys):
    out = tmp_path / 'fast.json'
    assert heldout.main(['--first', '104', '--stop', '105', '--seeds', '1', '--jobs', '1',
                         '--dt', '0.05', '--out', str(out)]) == 0
    data = json.loads(out.read_text())
    assert data['dt'] == 0.05 and list(data['descriptions']) == ['gen-104@0.05s']
    assert all(row['converged'] == row['solves'] for row in data['by_count'])
    assert 'every 0.05 s' in capsys.readouterr().out
    with pytest.raises(SystemExit) as refused:
        heldout.main(['--first', '104', '--stop', '105', '--dt', '0.03',
                      '--out', str(tmp_path / 'x.json')])
    assert refused.value.code == 2 and not (tmp_path / 'x.json').exists()
