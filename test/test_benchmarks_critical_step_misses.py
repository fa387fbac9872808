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
"""benchmarks/critical_step_misses.py: the critical-step rule on demonstration sets."""

from pathlib import Path
import re
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import critical_step_misses  # noqa: E402

LINE = re.compile(r'^(funnels|funnels and bends at [\d.]+), z = ([\d.]+), N = \d+: precision '
                  r'([\d.]+), recall ([\d.]+).*exact statistics: precision ([\d.]+), '
                  r'recall ([\d.]+)$')


def test_the_bends_add_recall_to_the_funnels_on_unseen_tasks(capsys):
    # 3 generated tasks outside the suite, 2 sets each: gen-102 and gen-103 hold adjacent
    # pairs (33-34, 53-54), gen-102 a via point at step 4
    assert critical_step_misses.main(['--demos', '20', '--seeds', '2', '--z', '2.5',
                                      '--generated', '101', '104']) == 0
    rows = {}
    for line in capsys.readouterr().out.splitlines():
        match = LINE.match(line)
        if match:
            rows[match.group(1)] = tuple(float(v) for v in match.groups()[2:])
    assert set(rows) == {'funnels', 'funnels and bends at 6'}
    funnels, both = rows['funnels'], rows['funnels and bends at 6']
    assert both[1] >= funnels[1] and both[3] >= funnels[3]    # recall, sampled and exact
    assert both[3] > funnels[3]


def _product_line(out: str) -> str:
    return next(line for line in out.splitlines() if line.startswith('funnels and bends'))


def test_at_100_hz_reading_in_intervals_is_more_precise_than_single_steps(capsys):
    # gen-103 (outside the suite): via points 81, 521 and 531 at 100 Hz (measured: 0.70
    # against 0.36 within 5 steps, recall 0.78 against 1.00)
    rows = {}
    for stride in ([], ['--stride', '1']):
        assert critical_step_misses.main(['--demos', '20', '--seeds', '3', '--z', '2.5',
                                          '--generated', '103', '104', '--dt', '0.01',
                                          *stride]) == 0
        line = _product_line(capsys.readouterr().out)
        assert "(on the via points' own steps: precision" in line
        rows[bool(stride)] = [float(v) for v in LINE.match(line).groups()[2:]]
    intervals, single = rows[False], rows[True]
    assert intervals[0] > single[0] + 0.2                      # precision within 5 steps
    assert intervals[2:] == [1.0, 1.0]                         # exact statistics
