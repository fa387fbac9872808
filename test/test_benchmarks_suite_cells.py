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
"""benchmarks/suite_cells.py: which suite cells got better or worse between two runs."""

import json
from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import suite_cells  # noqa: E402


def _records(task, count, gaps, method='msd-reg', matching='task'):
    return [{'task': task, 'count': count, 'seed': seed, 'method': method,
             'matching': matching, 'gap': gap} for seed, gap in enumerate(gaps)]


def test_a_cell_is_worse_when_its_mean_or_its_worst_seed_rises():
    before = suite_cells.cells({'records': (
        _records('a', 20, [0.1, 0.2]) + _records('b', 20, [0.1, 0.2]) +
        _records('c', 20, [0.1, 0.2]) + _records('d', 5, [0.5, 0.5]))})
    after = suite_cells.cells({'records': (
        _records('a', 20, [0.1, 0.2]) +            # same
        _records('b', 20, [0.0, 0.3]) +            # mean same, worst seed up: worse
        _records('c', 20, [0.05, 0.19]) +          # both down: better
        _records('d', 5, [0.5, 0.503]))})          # below the margin: same
    assert before[('a', 20, 'msd-reg', 'task')] == (0.15000000000000002, 0.2)
    rows = {row['key'][0]: row for row in suite_cells.compare(before, after, 0.005)}
    assert {name: row['verdict'] for name, row in rows.items()} == \
        {'a': 'same', 'b': 'worse', 'c': 'better', 'd': 'same'}
    assert rows['b']['worst'] == (0.2, 0.3)
    text = suite_cells.summary(list(rows.values()))
    assert '| 20 | task | 1 | 1 | 1 |' in text
    assert '| b | 20 | msd-reg | task | 15.0% -> 15.0% | 20.0% -> 30.0% |' in text
    # cells a-d: (15 + 15 + 15 + 50) / 4 before, (15 + 15 + 12 + 50.15) / 4 after
    assert '| msd-reg | task | 4 | 23.8% -> 23.0% |' in text


def test_command_line_filters_the_method(tmp_path, capsys):
    old = _records('a', 0, [0.1]) + _records('a', 0, [0.1], method='msd-acl')
    new = _records('a', 0, [0.1]) + _records('a', 0, [0.9], method='msd-acl')
    paths = []
    for name, records in (('old', old), ('new', new)):
        path = tmp_path / f'{name}.json'
        path.write_text(json.dumps({'records': records}))
        paths.append(str(path))
    assert suite_cells.main(paths + ['--method', 'msd-reg']) == 0
    out = capsys.readouterr().out
    assert '| known | task | 0 | 1 | 0 |' in out and 'msd-acl' not in out
    assert suite_cells.main(paths) == 0
    assert '| a | known | msd-acl | task | 10.0% -> 90.0% |' in capsys.readouterr().out


def test_aggregated_cells_are_read_as_they_are():
    # benchmarks/heldout.py writes cells, not records
    data = {'cells': [{'task': 'gen-100', 'count': 20, 'method': 'msd-reg',
                       'matching': 'task', 'gap_mean': 0.1, 'gap_worst': 0.3}]}
    assert suite_cells.cells(data) == {('gen-100', 20, 'msd-reg', 'task'): (0.1, 0.3)}
