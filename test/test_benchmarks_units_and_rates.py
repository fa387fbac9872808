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
"""benchmarks/units_and_rates.py: the defaults' answer does not change with the units."""

from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import pytest  # noqa: E402
import units_and_rates as script  # noqa: E402


def test_the_defaults_row_is_the_same_in_every_unit(capsys):
    assert script.main(['--scales', '1', '1000', '--rates', '--seeds', '1',
                        '--demos', '10']) == 0
    rows = [line.split(' | ') for line in capsys.readouterr().out.splitlines()
            if line.startswith('| lengths')]
    assert len(rows) == 2
    metres, millimetres = rows
    assert metres[1:3] == millimetres[1:3]          # the defaults: exact and sampled
    # the fixed sigma0^2 = 1e5 of before: a controller far worse in millimetres
    assert float(millimetres[3].split('%')[0]) > 100 * float(metres[3].split('%')[0])


def test_a_rate_off_the_grid_and_an_unknown_task_are_refused():
    with pytest.raises(SystemExit, match='not a whole multiple'):
        script.main(['--rates', '25', '--scales', '1'])
    with pytest.raises(SystemExit,
                       match='a task is builtin, arm7, builtin-mm, builtin-100hz or gen-N'):
        script.main(['--task', 'arm9'])
