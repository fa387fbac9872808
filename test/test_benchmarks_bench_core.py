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
