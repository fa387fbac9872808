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
How close to rounding the velocity-maximised weight of one suite solve is.

Solves one suite cell's seed with its suite options (``count 0``: exact statistics) and
prints the largest ``W_t`` over all reachable steps relative to ``|S_t|``, and for the
steps with the largest goals: the goal over the largest true goal, ``W_t`` against
``|S_t|`` and against the rounding floor of goal extraction, and ``cond(S_vv)``.  A few
seconds (MSD-ACL: its 300 suite iterations).

    python benchmarks/goal_rounding.py gen-07 --method msd-acl --matching full
    python benchmarks/goal_rounding.py gen-10 --count 50 --seed 5
"""

import argparse

from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.extraction import position_terms, roundoff_floors
from irl_msd_ros.core.inference import solve, summarize, targets_from_states
from irl_msd_ros.core.options import MATCHINGS, METHODS, SolverConfig
from irl_msd_ros.evaluation.suite import demonstration_seed, SuiteSpec
from irl_msd_ros.evaluation.tasks import suite_tasks
import numpy as np


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('task', help='a suite task name')
    parser.add_argument('--count', type=int, default=0, help='0 = exact statistics')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--method', choices=METHODS, default='msd-acl')
    parser.add_argument('--matching', choices=MATCHINGS, default='full')
    parser.add_argument('--steps', type=int, default=5, help='how many largest goals')
    parser.add_argument('--at', type=int, nargs='*', default=[],
                        help='1-based steps to show as well (e.g. the via points)')
    parser.add_argument('--iterations', type=int, default=0,
                        help="iteration limit (default: the suite's for the method)")
    args = parser.parse_args(argv)
    tasks = {suite_task.name: suite_task for suite_task in suite_tasks()}
    if args.task not in tasks:
        parser.error(f'unknown task {args.task!r}; the suite has {", ".join(tasks)}')
    task = tasks[args.task].task
    expert = make_expert(task)
    config = SuiteSpec().config(args.method, args.matching)
    if args.iterations:
        config = SolverConfig.from_mapping({'max_iterations': args.iterations}, config)
    targets = expert.marginals if args.count == 0 else targets_from_states(
        sample_demonstrations(expert, args.count,
                              demonstration_seed(args.task, args.seed)).states, config)
    result = solve(task, targets, config)
    goals = summarize(task, targets, result, config)
    S, joints = result.state_cost, task.joints
    W = position_terms(S, result.state_linear, joints)[0]
    # a step without any state cost (step 1) has nothing to compare: NaN, not a warning
    norm_S = np.abs(np.linalg.eigvalsh(S)).max(axis=1)
    norm_S[norm_S == 0] = np.nan
    largest_W = np.linalg.eigvalsh(W).max(axis=1)
    floors = roundoff_floors(S, joints)
    reachable = np.arange(task.horizon) >= 2        # steps 1 and 2: no action reaches x
    print(f'{args.task}, N = {args.count or "known"}, seed {args.seed}, {args.method}, '
          f'{args.matching}: {result.status} after {result.iterations} iterations')
    print(f'largest W_t over reachable steps: {largest_W[reachable].max():.3g} '
          f'(largest W_t / |S_t|: {np.nanmax((largest_W / norm_S)[reachable]):.3g})')
    true = max(np.linalg.norm(via.goal) for via in task.via_points)
    norms = np.linalg.norm(goals.goals_task, axis=1) / true
    shown = [t for t in np.argsort(-np.nan_to_num(norms, nan=-1.0)) if np.isfinite(norms[t])]
    if not shown:
        print('no step has a goal')
    for t in shown[:args.steps] + [step - 1 for step in args.at]:
        S_vv = S[t, joints:, joints:]
        condition = np.linalg.cond(S_vv) if S_vv.size and np.any(S_vv) else float('nan')
        goal = f'{norms[t]:.3g}x the largest true goal' if np.isfinite(norms[t]) \
            else 'none'
        print(f'step {t + 1}: goal {goal}, largest W_t / '
              f'|S_t| {largest_W[t] / norm_S[t]:.2g}, over the floor '
              f'{largest_W[t] / floors[t]:.2g}x, cond(S_vv) {condition:.2g}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
