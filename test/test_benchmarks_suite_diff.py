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
"""benchmarks/suite_diff.py: which fields of which method changed between two suite runs."""

import math
from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import suite_diff  # noqa: E402


def _record(method, seed, **fields):
    return {'task': 'gen-00', 'count': 20, 'seed': seed, 'method': method,
            'matching': 'task', 'wall_time': 1.0 + seed, **fields}


def test_relative_difference():
    assert suite_diff.relative_difference(2.0, 2.0) == 0.0
    assert suite_diff.relative_difference(math.nan, math.nan) == 0.0
    assert suite_diff.relative_difference(math.inf, math.inf) == 0.0
    assert suite_diff.relative_difference(1.0, 1.0 + 1e-12) < 2e-12
    assert suite_diff.relative_difference(1.0, math.inf) == math.inf
    assert suite_diff.relative_difference([25, 50], [25]) == math.inf
    assert suite_diff.relative_difference(True, False) == math.inf


def test_only_the_changed_fields_of_the_changed_method_are_reported():
    before = [_record('msd-reg', s, gap=0.1 * (s + 1), critical_steps=[25, 50])
              for s in range(3)] + [_record('msd-acl', 0, gap=0.5, critical_steps=[25])]
    after = [dict(r, wall_time=9.0) for r in before]
    after[1] = dict(after[1], gap=after[1]['gap'] * (1 + 1e-6))
    after[3] = dict(after[3], critical_steps=[25, 50])
    result = suite_diff.compare(before, after + [_record('msd-reg', 7, gap=1.0)], 1e-9)
    fields = result['fields']
    assert fields[('msd-reg', 'gap')]['differing'] == 1
    assert fields[('msd-reg', 'gap')]['compared'] == 3
    assert 9e-7 < fields[('msd-reg', 'gap')]['largest'] < 1.1e-6
    assert fields[('msd-reg', 'critical_steps')]['differing'] == 0
    assert fields[('msd-acl', 'critical_steps')]['differing'] == 1
    assert fields[('msd-acl', 'gap')]['differing'] == 0
    assert ('msd-reg', 'wall_time') not in fields
    assert result['unpaired'] == [('gen-00', 20, 7, 'msd-reg', 'task')]
    # below the threshold is no change
    assert suite_diff.compare(before, after, 1e-5)['fields'][('msd-reg', 'gap')][
        'differing'] == 0
