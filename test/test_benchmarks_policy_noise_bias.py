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
"""benchmarks/policy_noise_bias.py: tasks by name, inside and outside the suite."""

import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / 'benchmarks' / 'policy_noise_bias.py'


@pytest.fixture(scope='module')
def script():
    spec = importlib.util.spec_from_file_location('policy_noise_bias', SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_explains_a_generated_task_outside_the_suite(script, capsys):
    """gen-205 (one via point at 104 of 145): the learned controller over-controls."""
    assert script.main(['--explain', 'gen-205', '--alpha', '1', '--set', 'support=critical',
                        '--matching', 'positions']) == 0
    out = capsys.readouterr().out
    assert out.startswith('gen-205: 2 joints, T=145')
    learned, expert = (float(part.split()[-1].rstrip(',')) for part in
                       out.split('action cost before step 104: ')[1].split(', ')[:2])
    assert learned > 1.5 * expert      # measured 70.4 against 33


@pytest.mark.parametrize('name', ['gen-x', 'arm9'])
def test_unknown_tasks_are_refused(script, name, capsys):
    with pytest.raises(SystemExit):
        script.main(['--explain', name])
    assert 'gen-N is the generated task of seed N' in capsys.readouterr().err
