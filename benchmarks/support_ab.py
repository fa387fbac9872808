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
"""
Solve time and iterations of MSD-REG with ``support = critical`` against ``all``, one run.

The two supports are timed interleaved in one process, best of ``--repeat``, so that a
host whose speed drifts (README, "Benchmarks") does not decide the ratio.  Cases: the
7-joint arm with 30 demonstrations (positions and task matching, issue 11's case) and the
built-in task with exact statistics and full matching (the slowest matching of the
latency benchmark) and with 20 demonstrations, positions matching; then the time per
iteration of both on the built-in task (100 fixed iterations).  About 30 s.

    python benchmarks/support_ab.py
"""

import argparse
import time

from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.inference import solve, targets_from_states
from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.core.task import DEFAULT_TASK
from irl_msd_ros.evaluation.tasks import arm7_task

SUPPORTS = ('all', 'critical')


def cases() -> list[tuple[str, object, int, str]]:
    """``(name, task, demonstrations (0: exact statistics), matching)``."""
    arm = arm7_task().task
    return [('arm7, 30 demonstrations', arm, 30, 'positions'),
            ('arm7, 30 demonstrations', arm, 30, 'task'),
            ('builtin, exact statistics', DEFAULT_TASK, 0, 'full'),
            ('builtin, 20 demonstrations', DEFAULT_TASK, 20, 'positions')]


def measure(task, count: int, matching: str, repeat: int) -> dict:
    """Per support: best seconds of ``repeat`` interleaved solves, iterations, status."""
    expert = make_expert(task)
    states = None if count == 0 else sample_demonstrations(expert, count, 0).states
    configs = {s: SolverConfig(matching=matching, support=s) for s in SUPPORTS}
    targets = {s: expert.marginals if states is None else targets_from_states(states, c)
               for s, c in configs.items()}
    best = {s: float('inf') for s in SUPPORTS}
    results = {}
    for _ in range(repeat):
        for support in SUPPORTS:
            started = time.perf_counter()
            results[support] = solve(task, targets[support], configs[support])
            best[support] = min(best[support], time.perf_counter() - started)
    return {s: {'seconds': best[s], 'iterations': results[s].iterations,
                'status': results[s].status} for s in SUPPORTS}


def per_iteration_ms(task, iterations: int, repeat: int) -> dict:
    """Per support: best ms per iteration over ``iterations`` fixed ones (no early stop)."""
    targets = make_expert(task).marginals
    best = {s: float('inf') for s in SUPPORTS}
    for _ in range(repeat):
        for support in SUPPORTS:
            config = SolverConfig(support=support, tolerance=1e-300,
                                  max_iterations=iterations)
            started = time.perf_counter()
            result = solve(task, targets, config)
            per = (time.perf_counter() - started) / max(result.iterations, 1)
            best[support] = min(best[support], 1e3 * per)
    return best


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--repeat', type=int, default=5, help='solves per support (best of)')
    args = parser.parse_args(argv)
    solve(DEFAULT_TASK, make_expert(DEFAULT_TASK).marginals, SolverConfig())   # compile
    print('| case | matching | all: ms (iterations) | critical: ms (iterations) | ratio |')
    print('|---|---|---|---|---|')
    for name, task, count, matching in cases():
        row = measure(task, count, matching, args.repeat)
        a, c = row['all'], row['critical']
        print(f'| {name} | {matching} | {1e3 * a["seconds"]:.1f} ({a["iterations"]}) | '
              f'{1e3 * c["seconds"]:.1f} ({c["iterations"]}) | '
              f'{c["seconds"] / a["seconds"]:.2f} |', flush=True)
    ms = per_iteration_ms(DEFAULT_TASK, 100, args.repeat)
    print(f'\nper iteration, built-in task, exact statistics, 100 fixed iterations: '
          f'all {ms["all"]:.3f} ms, critical {ms["critical"]:.3f} ms '
          f'({ms["critical"] / ms["all"]:.2f}x)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
