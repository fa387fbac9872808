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
"""benchmarks/suite_recheck.py: any changed field of a re-run suite job is reported."""

from concurrent.futures import ThreadPoolExecutor
import json
import math
from pathlib import Path
import sys

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import suite_recheck  # noqa: E402


def test_differences_ignore_the_wall_time_and_equal_nans_but_not_the_last_digit():
    stored = {'gap': 0.1, 'goal_error': math.nan, 'wall_time': 1.0, 'steps': [25, 50]}
    assert suite_recheck.differences(stored, {**stored, 'wall_time': 9.0}) == []
    assert suite_recheck.differences(stored, {**stored, 'goal_error': math.nan}) == []
    changed = suite_recheck.differences(stored, {**stored, 'gap': 0.1 + 1e-15})
    assert len(changed) == 1 and changed[0].startswith('gap: ')
    assert suite_recheck.differences(stored, {**stored, 'steps': [25]}) == [
        'steps: [25, 50] -> [25]']
    assert suite_recheck.differences(stored, {'gap': 0.1, 'goal_error': math.nan,
                                              'steps': [25, 50], 'new': 1}) == [
        'new: None -> 1']


@pytest.fixture
def fake_suite(monkeypatch):
    """Jobs run in threads and return one record each; ``shift`` plants a change."""
    state = {'shift': 0.0}

    def run_job(spec, suite_task, count, seed):
        gap = 0.01 * (count + 1) * (seed + 1) + (state['shift'] if seed == 3 else 0.0)
        return [{'task': suite_task.name, 'count': count, 'seed': seed, 'method': 'msd-reg',
                 'matching': 'task', 'gap': gap, 'wall_time': float(seed)}]

    monkeypatch.setattr(suite_recheck, 'run_job', run_job)
    monkeypatch.setattr(suite_recheck, 'ProcessPoolExecutor', ThreadPoolExecutor)
    return state


def test_write_then_against_passes_unchanged_and_fails_on_a_planted_change(
        fake_suite, tmp_path, capsys):
    before = tmp_path / 'before.json'
    common = ['--every', '50', '--offset', '3', '--jobs', '1']
    assert suite_recheck.main(['--write', str(before)] + common) == 0
    written = json.loads(before.read_text())
    assert written['every'] == 50 and written['offset'] == 3 and written['records']
    assert suite_recheck.main(['--against', str(before)] + common) == 0
    assert '0 records differ' in capsys.readouterr().out
    fake_suite['shift'] = 1e-15
    assert suite_recheck.main(['--against', str(before)] + common) == 1
    out = capsys.readouterr().out
    planted = sum(record['seed'] == 3 for record in written['records'])
    assert planted > 0 and f'{planted} records differ' in out and 'gap: ' in out
    # the summary counts every differing record by method, matching and fields
    assert f'\n  {planted} msd-reg, task: gap\n' in out


def test_against_a_run_of_other_jobs_is_refused(fake_suite, tmp_path):
    before = tmp_path / 'before.json'
    assert suite_recheck.main(['--write', str(before), '--every', '50', '--jobs', '1']) == 0
    with pytest.raises(SystemExit) as refused:
        suite_recheck.main(['--against', str(before), '--every', '40', '--jobs', '1'])
    assert refused.value.code == 2


def test_against_a_suite_run_compares_only_the_re_run_jobs(fake_suite, tmp_path, capsys):
    written = tmp_path / 'written.json'
    common = ['--every', '50', '--offset', '3', '--jobs', '1']
    assert suite_recheck.main(['--write', str(written)] + common) == 0
    records = json.loads(written.read_text())['records']
    # a suite run holds every job: a record of a job not re-run is no difference
    other = {**records[0], 'seed': 99, 'gap': 5.0}
    suite = tmp_path / 'results.json'
    suite.write_text(json.dumps({'spec': {}, 'records': records + [other]}))
    against = ['--against-suite', str(suite)] + common
    assert suite_recheck.main(against) == 0
    assert '0 records differ' in capsys.readouterr().out
    fake_suite['shift'] = 1e-15
    assert suite_recheck.main(against) == 1
    assert 'gap: ' in capsys.readouterr().out
    # a re-run job missing from the suite run is a difference too
    suite.write_text(json.dumps({'records': records[1:]}))
    fake_suite['shift'] = 0.0
    assert suite_recheck.main(against) == 1
    assert 'not in the earlier run' in capsys.readouterr().out
