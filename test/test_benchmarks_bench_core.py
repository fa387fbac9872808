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
"""benchmarks/bench_core.py: the evaluation it times is the solve's fixed point."""

from pathlib import Path
import sys

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import bench_core  # noqa: E402
from irl_msd_ros.core.expert import make_expert  # noqa: E402
from irl_msd_ros.core.options import SolverConfig  # noqa: E402


def test_the_timed_evaluation_is_at_the_converged_cost():
    """The warm start stores the cost whitened: evaluated as it is, it is another point."""
    task = bench_core.make_task(30, 2)
    targets = make_expert(task).marginals
    rates = {'batched_22_gflops': 1.0, 'large_1024_gflops': 1.0}
    cost = bench_core.evaluation_cost(task, targets, rates)
    assert cost['fixed_point_residual'] < SolverConfig().tolerance
    assert cost['evaluation_ms'] > 0 and cost['flops']['total'] > 0


def test_maxent_ratio_alternates_the_methods_and_keeps_each_best(monkeypatch):
    """Both methods are timed in every round; each ratio is the best MaxEnt over the best MSD."""
    order = []
    real = bench_core.run_method

    def recording(task, targets, method, **values):
        order.append(method)
        return real(task, targets, method, **values)

    monkeypatch.setattr(bench_core, 'run_method', recording)
    ratio = bench_core.maxent_ratio(20, 'full', rounds=2)
    runs = ratio['maxent_seconds_runs']
    assert len(runs) == 2 and ratio['maxent_seconds'] == min(runs)
    timed = {key: entry for key, entry in ratio['methods'].items() if entry['iterations']}
    assert timed and list(ratio['methods'])[0] == 'msd-reg sigma0^2=1000'
    # one MaxCausalEnt-IRL run opens each round, every MSD run best of 5 follows it
    round_ = ['maxcausalent'] + order[1:1 + 5 * len(timed)]
    assert order == 2 * round_ and set(round_[1:]) <= {'msd-reg', 'msd-acl'}
    for entry in timed.values():
        assert entry['ratio'] == ratio['maxent_seconds'] / entry['seconds']
