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
"""benchmarks/support_ab.py: both supports solved on the same targets, interleaved."""

from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import support_ab  # noqa: E402

from irl_msd_ros.core.task import DEFAULT_TASK  # noqa: E402,I100


def test_both_supports_are_measured_and_converge():
    row = support_ab.measure(DEFAULT_TASK, 0, 'positions', repeat=1)
    assert set(row) == {'all', 'critical'}
    for entry in row.values():
        assert entry['status'] == 'converged' and entry['iterations'] > 0
        assert 0.0 < entry['seconds'] < float('inf')
    # the cases include the 7-joint arm with 30 demonstrations
    assert ('arm7, 30 demonstrations', 30, 'positions') in \
        [(name, count, matching) for name, _, count, matching in support_ab.cases()]


def test_time_per_iteration_of_both_supports():
    ms = support_ab.per_iteration_ms(DEFAULT_TASK, 3, repeat=1)
    assert set(ms) == {'all', 'critical'} and all(0.0 < v < 1e4 for v in ms.values())
