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
"""benchmarks/suite_part.py: some methods and matchings of a run, as a part to combine."""

from dataclasses import replace
import json
from pathlib import Path
import sys

from irl_msd_ros.evaluation.report import combine, QUICK_SPEC, write_report
from irl_msd_ros.evaluation.suite import run
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import suite_part  # noqa: E402

SPEC = replace(QUICK_SPEC, methods=('msd-reg',), matchings=('task', 'positions'), seeds=1)
COMMAND = 'irl-msd evaluate --quick --seeds 1 --methods msd-reg --matchings task positions'


@pytest.fixture(scope='module')
def earlier_run(tmp_path_factory):
    """Write a run as a file that predates the command and commit fields."""
    path = tmp_path_factory.mktemp('earlier')
    records = run(SPEC, jobs=1)
    write_report(path, SPEC, records, 77.0, COMMAND)
    data = json.loads((path / 'results.json').read_text())
    del data['command'], data['commit']
    (path / 'results.json').write_text(json.dumps(data))
    return path, records


def test_a_part_holds_the_chosen_records_unchanged_and_names_their_origin(earlier_run,
                                                                          tmp_path):
    path, records = earlier_run
    status = suite_part.main([str(path), '--matchings', 'task', '--commit', 'abc1234',
                              '--command', COMMAND, '--out', str(tmp_path / 'task')])
    assert status == 0
    part = json.loads((tmp_path / 'task' / 'results.json').read_text())
    chosen = [r for r in records if r['matching'] == 'task']
    assert part['records'] == json.loads(json.dumps(chosen))
    assert part['spec']['matchings'] == ['task'] and part['spec']['methods'] == ['msd-reg']
    assert (part['commit'], part['command']) == ('abc1234', COMMAND)
    # a smaller part than the run: the sum of its solves' times, not the run's wall time
    assert part['wall_time_s'] == pytest.approx(sum(r['wall_time'] for r in chosen))
    text = (tmp_path / 'task' / 'README.md').read_text()
    assert f'`{COMMAND}` (commit abc1234; its solves took' in text
    assert f'taken unchanged from {path}' in text
    # the other matching as a second part: the two combine into the run's tables
    assert suite_part.main([str(path), '--matchings', 'positions', '--commit', 'abc1234',
                            '--command', COMMAND, '--out', str(tmp_path / 'positions')]) == 0
    combine(tmp_path / 'both', [tmp_path / 'task', tmp_path / 'positions'])
    both = json.loads((tmp_path / 'both' / 'results.json').read_text())
    whole = json.loads((path / 'results.json').read_text())
    assert json.dumps(both['by_count']) == json.dumps(whole['by_count'])


def test_labelling_a_whole_run_in_place_keeps_its_wall_time(earlier_run, tmp_path):
    path, _ = earlier_run
    copy = tmp_path / 'copy'
    copy.mkdir()
    (copy / 'results.json').write_text((path / 'results.json').read_text())
    assert suite_part.main([str(copy), '--commit', 'abc1234', '--command', COMMAND,
                            '--out', str(copy)]) == 0
    data = json.loads((copy / 'results.json').read_text())
    assert data['wall_time_s'] == 77.0 and data['commit'] == 'abc1234'
    assert 'labelled with that command and commit' in (copy / 'README.md').read_text()


def test_refuses_what_the_run_lacks_and_an_unknown_origin(earlier_run, tmp_path, capsys):
    path, _ = earlier_run
    assert suite_part.main([str(path), '--matchings', 'full', '--commit', 'a',
                            '--command', 'b', '--out', str(tmp_path / 'x')]) == 2
    assert 'matchings: full not in the run (task, positions)' in capsys.readouterr().err
    assert suite_part.main([str(path), '--out', str(tmp_path / 'x')]) == 2
    assert 'give --command and --commit' in capsys.readouterr().err
    assert not (tmp_path / 'x').exists()


def test_a_part_of_a_combination_is_labelled_with_the_part_that_computed_it(
        earlier_run, tmp_path, capsys):
    path, records = earlier_run
    for matching, commit in (('task', 'aaa1111'), ('positions', 'bbb2222')):
        assert suite_part.main([str(path), '--matchings', matching, '--commit', commit,
                                '--command', f'{COMMAND} ({matching})',
                                '--out', str(tmp_path / matching)]) == 0
    combine(tmp_path / 'both', [tmp_path / 'task', tmp_path / 'positions'])
    assert suite_part.main([str(tmp_path / 'both'), '--matchings', 'positions',
                            '--out', str(tmp_path / 'again')]) == 0
    again = json.loads((tmp_path / 'again' / 'results.json').read_text())
    assert (again['commit'], again['command']) == ('bbb2222', f'{COMMAND} (positions)')
    chosen = [r for r in records if r['matching'] == 'positions']
    assert again['records'] == json.loads(json.dumps(chosen))
    # records of both parts have no one command and commit: refused, nothing written
    assert suite_part.main([str(tmp_path / 'both'), '--out', str(tmp_path / 'x')]) == 2
    assert 'come from 2 parts of the combination' in capsys.readouterr().err
    assert not (tmp_path / 'x').exists()
