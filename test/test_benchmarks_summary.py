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
"""benchmarks/summary.py: the merged table and the goal checks of ``make bench``."""

from pathlib import Path
import sys

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import summary  # noqa: E402


def _inputs(ms_50x3: float, ms_1000x7: float, speedup_seconds: float):
    rows = [{'horizon': h, 'joints': j, 'method': m, 'iterations': 20,
             'ms_per_iteration': {(50, 3): ms_50x3, (1000, 7): ms_1000x7}.get((h, j), 5.0)}
            for h in (50, 1000) for j in (3, 7) for m in ('msd-reg', 'msd-acl', 'maxcausalent')]
    entry = {'iterations': 10, 'seconds': speedup_seconds}
    core = {'machine': {'python': '3.11', 'numpy': '2', 'processor': 'x'},
            'per_iteration': rows,
            'time_to_target': {
                'maxent_gap_after_iterations': {'iterations': 10000, 'gap': 0.015},
                'methods': {
                    'maxcausalent': {'1%': {'iterations': None, 'seconds': None,
                                            'best_gap': 0.015},
                                     'maxent_final_gap': {'iterations': 10000,
                                                          'seconds': 10.0}},
                    'msd-reg': {'1%': {'iterations': None, 'seconds': None, 'best_gap': 0.03},
                                'maxent_final_gap': {'iterations': None, 'seconds': None,
                                                     'best_gap': 0.03}},
                    'msd-acl': {'1%': entry, 'maxent_final_gap': dict(
                        entry, speedup_vs_maxcausalent=10.0 / speedup_seconds)}}}}
    bags = {'write_per_s': 9000.0, 'write_messages_per_s': 3600.0,
            'read_deserialize_per_s': 2000.0, 'read_deserialize_messages_per_s': 2800.0}
    latency = {'online': [{'ignore_velocities': False, 'median_ms': 100.0, 'p90_ms': 120.0,
                           'median_solve_ms': 90.0},
                          {'ignore_velocities': True, 'median_ms': 40.0, 'p90_ms': 60.0,
                           'median_solve_ms': 30.0}]}
    return core, bags, latency


def test_goal_checks_follow_the_measurements():
    merged, table = summary.build(*_inputs(0.8, 25.0, 0.005))
    goals = merged['goals']
    assert goals['ms_per_iteration_50x3']['met']
    assert not goals['ms_per_iteration_1000x7']['met']
    assert goals['ms_per_iteration_1000x7']['factor_from_goal'] == pytest.approx(1.25)
    assert goals['speedup_vs_maxcausalent']['measured'] == pytest.approx(2000.0)
    assert goals['speedup_vs_maxcausalent']['met']
    assert goals['latency_median_ms']['met']          # the better of the two variants
    assert goals['bag_write_per_s']['met'] and not goals['bag_read_per_s']['met']
    assert '| 1000 | 7 | 25.00 |' in table and '1.25x off' in table and '1.50x off' in table


def test_a_missed_speedup_is_reported_with_its_factor():
    merged, table = summary.build(*_inputs(2.0, 10.0, 0.02))
    goals = merged['goals']
    assert not goals['speedup_vs_maxcausalent']['met']
    assert goals['speedup_vs_maxcausalent']['factor_from_goal'] == pytest.approx(2.0)
    assert not goals['ms_per_iteration_50x3']['met']
    assert '| speedup_vs_maxcausalent | >= 1000 | 500 | no | 2.00x off |' in table
