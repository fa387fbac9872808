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
"""benchmarks/goal_offsets.py: the goal offsets behind ``GOAL_REACH``."""

import json
from pathlib import Path
import re
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import goal_offsets  # noqa: E402


def test_via_point_goals_of_the_built_in_task_lie_near_the_demonstrated_mean(tmp_path,
                                                                             capsys):
    record = {'task': 'builtin', 'count': 0, 'seed': 0, 'method': 'msd-reg',
              'matching': 'task', 'goal_error': 0.007, 'goal_ratio': 50.0}
    other = dict(record, matching='positions', goal_ratio=1.0)
    results = tmp_path / 'results.json'
    results.write_text(json.dumps({'records': [record, other]}))
    assert goal_offsets.main([str(results), '--above', '10', '--jobs', '1']) == 0
    out = capsys.readouterr().out
    assert out.startswith('1 solves')                # only the one above the bound
    via, rest = map(float, re.search(r'via points (\S+), other steps (\S+) ', out).groups())
    # exact statistics: the expert reaches its via points, so their goals are read a
    # small fraction of the path's extent from its mean, far inside the reach of 2
    assert 0.0 < via < 0.15 and 0.0 <= rest < 2.0
