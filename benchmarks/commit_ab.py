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
Another version of the package against this tree's, in alternating processes.

For a change outside the kernels (``kernel_ab.py`` swaps kernels in one process), two
``make bench`` runs do not measure it on a host whose speed drifts by 2x within a day.
This script times the same cases under each tree in turn, one fresh process per tree and
round (``PYTHONPATH`` set to the tree), ``--rounds`` times, and prints the best of each
and their ratio (this tree over the other).  The cases:

- ``acl``: MSD-ACL on the built-in task at ``sigma0^2 = 1e3`` with known statistics and
  the thesis' step (``acl_step = 1``, where the tree has the option), 2, 22 (what
  ``make bench`` times against MaxCausalEnt-IRL at that step) and 222 iterations without
  a stop; ``per iteration`` is the slope between 22 and 222.
- ``acl-full``: the same with full-state matching (the thesis' comparison).
- ``update``: the inference node's path for one update, offline: the statistics of the
  buffered demonstrations, the warm-started solve, the reward message, the goals and
  their messages, per new demonstration of 40 on the built-in task (the median over the
  updates), with full and positions matching.

Milliseconds.  Both trees must hold a package with the same public functions.

    git worktree add /tmp/before HEAD~2
    python benchmarks/commit_ab.py /tmp/before
"""

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import time

HERE = Path(__file__).resolve().parent
THIS_TREE = HERE.parent


def acl_case(repeat: int, matching: str | None = None) -> dict:
    """Best of ``repeat`` ms for 2, 22 and 222 MSD-ACL iterations, and their slope."""
    from irl_msd_ros.core.expert import make_expert
    from irl_msd_ros.core.inference import solve
    from irl_msd_ros.core.options import BY_NAME, SolverConfig
    from irl_msd_ros.core.task import DEFAULT_TASK
    targets = make_expert(DEFAULT_TASK).marginals
    # the same work in every tree: the thesis' step, which trees before acl_step take
    step = {'acl_step': 1.0} if 'acl_step' in BY_NAME else {}
    if matching is not None:
        step['matching'] = matching
    label = 'msd-acl' if matching is None else f'msd-acl {matching}'
    out = {}
    for iterations in (2, 22, 222):
        config = SolverConfig.from_mapping({'method': 'msd-acl', 'sigma0_sq': 1e3,
                                            'max_iterations': iterations,
                                            'tolerance': 1e-300, **step})
        solve(DEFAULT_TASK, targets, config)
        seconds = []
        for _ in range(repeat):
            started = time.perf_counter()
            solve(DEFAULT_TASK, targets, config)
            seconds.append(time.perf_counter() - started)
        out[f'{label} {iterations} iterations'] = 1e3 * min(seconds)
    out[f'{label} per iteration'] = (out[f'{label} 222 iterations'] -
                                     out[f'{label} 22 iterations']) / 200
    return out


def update_case(repeat: int, demonstrations: int = 40) -> dict:
    """Median ms of one online update, best of ``repeat`` passes, full and positions."""
    from irl_msd_ros.conversions import (array_to_multiarray, GOAL_LABELS, goal_markers,
                                         reward_to_msg, WEIGHT_LABELS)
    from irl_msd_ros.core.expert import make_expert, sample_demonstrations
    from irl_msd_ros.core.inference import solve, summarize
    from irl_msd_ros.core.options import SolverConfig
    from irl_msd_ros.core.targets import TargetEstimator
    from irl_msd_ros.core.task import DEFAULT_TASK
    import numpy as np
    task = DEFAULT_TASK
    states = sample_demonstrations(make_expert(task), demonstrations, 2).states
    out = {}
    for matching in ('full', 'positions'):
        config = SolverConfig(matching=matching)
        best = np.inf
        for _ in range(repeat + 1):           # the first pass warms up
            estimator, warm, seconds = TargetEstimator(task.horizon, task.n_state), None, []
            for number, demo in enumerate(states):
                estimator.add(demo)
                if estimator.count < 3:
                    continue
                started = time.perf_counter()
                targets = estimator.targets(covariance=config.covariance)
                result = solve(task, targets, config, warm_start=warm)
                warm = result.warm_start
                reward_to_msg(result.reward.M, number)
                goals = summarize(task, targets, result, config)
                array_to_multiarray(goals.goals_task, GOAL_LABELS, number)
                array_to_multiarray(goals.weights_task, WEIGHT_LABELS, number)
                goal_markers(goals.goals_task, goals.weights_task, goals.critical_steps,
                             'world', 0, number)
                seconds.append(time.perf_counter() - started)
            best = min(best, float(np.median(seconds)))
        out[f'update, {matching}'] = 1e3 * best
    return out


CASES = {'acl': acl_case, 'acl-full': lambda repeat: acl_case(repeat, 'full'),
         'update': update_case}


def child(cases, repeat: int) -> None:
    """Run the cases in this process and print their times as one JSON line."""
    times = {}
    for name in cases:
        times.update(CASES[name](repeat))
    print(json.dumps(times))


def run_tree(tree: Path, cases, repeat: int) -> dict:
    """Time the cases in a fresh process that imports the package from ``tree``."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    command = [sys.executable, str(Path(__file__).resolve()), '--child', str(tree),
               '--cases', *cases, '--repeat', str(repeat)]
    done = subprocess.run(command, env=env, cwd=str(tree), capture_output=True, text=True,
                          check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('other', type=Path, nargs='?',
                        help="the other version's tree (e.g. a git worktree)")
    parser.add_argument('--cases', nargs='+', choices=sorted(CASES), default=sorted(CASES))
    parser.add_argument('--rounds', type=int, default=3,
                        help='alternations of the two trees (default %(default)s)')
    parser.add_argument('--repeat', type=int, default=5,
                        help='timed runs per case in each process (default %(default)s)')
    parser.add_argument('--child', type=Path, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child is not None:
        child(args.cases, args.repeat)
        return 0
    if args.other is None or not (args.other / 'irl_msd_ros').is_dir():
        parser.error('give the tree of the other version (a directory with irl_msd_ros/)')
    best = {'other': {}, 'this': {}}
    for _ in range(args.rounds):
        for label, tree in (('other', args.other.resolve()), ('this', THIS_TREE)):
            for key, value in run_tree(tree, args.cases, args.repeat).items():
                best[label][key] = min(best[label].get(key, float('inf')), value)
    print(f'{args.rounds} rounds, best of {args.repeat} per process; ms')
    print(f'{"case":28s} {"other":>10s} {"this":>10s} {"this/other":>10s}')
    for key in best['this']:
        other, this = best['other'][key], best['this'][key]
        print(f'{key:28s} {other:10.3f} {this:10.3f} {this / other:10.2f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
