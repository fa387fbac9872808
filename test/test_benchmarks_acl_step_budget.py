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
"""benchmarks/acl_step_budget.py: MSD-ACL's gap per step and iteration budget."""

import importlib
from pathlib import Path
import sys

from irl_msd_ros.evaluation.tasks import suite_tasks
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
acl_step_budget = importlib.import_module('acl_step_budget')


def test_the_step_and_the_budget_each_change_the_answer():
    builtin = [t for t in suite_tasks() if t.name == 'builtin']
    runs = [(1.0, 4), (0.25, 4), (0.25, 16)]
    results = acl_step_budget.gaps(builtin, 10, 1, 'positions', runs, jobs=1)
    assert list(results) == runs
    gaps = [results[run][('builtin', 0)] for run in runs]
    assert all(g == g and abs(g) < 10 for g in gaps)      # finite, of the order of 1
    # each run is its own solve: the step and the iteration limit reach the solver
    assert gaps[0] != gaps[1] and gaps[1] != gaps[2]
    text = acl_step_budget.table(results)
    assert '| task | seed | step 1, 4 it | step 0.25, 4 it | step 0.25, 16 it |' in text
    assert f'| builtin | 0 | {100 * gaps[0]:.1f}% |' in text


def test_refuses_unknown_tasks_and_malformed_runs(capsys):
    with pytest.raises(SystemExit):
        acl_step_budget.main(['--tasks', 'arm9'])
    assert 'unknown task(s) arm9' in capsys.readouterr().err
    with pytest.raises(SystemExit):
        acl_step_budget.main(['--runs', '0.25'])
    assert 'expected STEP:ITERATIONS' in capsys.readouterr().err
