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
MSD-ACL's gap on chosen suite cells per step and iteration budget.

The suite runs MSD-ACL for 300 iterations.  A smaller ``acl_step`` covers less of the
path in as many iterations (docs/math.md section 6), so a cell that is worse at a small
step may only need more iterations.  This runs the given ``STEP:ITERATIONS`` pairs on the
same seeded demonstrations of the chosen tasks and count and prints the gap per solve:
when the small step with proportionally more iterations is still worse, the loss is its
path, not its budget.  3 minutes on 2 cores for the defaults (2026-12-22).

    python benchmarks/acl_step_budget.py
    python benchmarks/acl_step_budget.py --tasks builtin --count 10 --runs 1:300 0.5:600
"""

import argparse

from irl_msd_ros.core.options import MATCHINGS
from irl_msd_ros.evaluation.suite import run, SuiteSpec
from irl_msd_ros.evaluation.tasks import suite_tasks


def parse_run(text: str) -> tuple[float, int]:
    """``'0.25:1200'`` -> ``(0.25, 1200)``."""
    try:
        step, iterations = text.split(':')
        return float(step), int(iterations)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r}: expected STEP:ITERATIONS') from None


def gaps(tasks, count: int, seeds: int, matching: str, runs, jobs=None) -> dict:
    """``{(step, iterations): {(task, seed): gap}}``, every run on the same demonstrations."""
    out = {}
    for step, iterations in runs:
        spec = SuiteSpec(tasks=tuple(tasks), counts=(count,), extra_cells=(),
                         methods=('msd-acl',), matchings=(matching,), seeds=seeds,
                         known=False, few=False, acl_iterations=iterations,
                         overrides=(('acl_step', step),))
        out[(step, iterations)] = {(r['task'], r['seed']): r['gap']
                                   for r in run(spec, jobs=jobs)}
    return out


def table(results: dict) -> str:
    """Markdown: one row per solve, one column per run."""
    runs = list(results)
    solves = sorted(results[runs[0]])
    lines = ['| task | seed | ' + ' | '.join(f'step {s:g}, {i} it' for s, i in runs) + ' |',
             '|---|---|' + '---|' * len(runs)]
    for task, seed in solves:
        lines.append(f'| {task} | {seed} | ' + ' | '.join(
            f'{100 * results[run][(task, seed)]:.1f}%' for run in runs) + ' |')
    return '\n'.join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--tasks', nargs='+', default=['arm7', 'gen-04', 'gen-06'],
                        help='suite task names (default %(default)s)')
    parser.add_argument('--count', type=int, default=20, help='demonstrations')
    parser.add_argument('--seeds', type=int, default=3, help='seeds per task')
    parser.add_argument('--matching', choices=MATCHINGS, default='full')
    parser.add_argument('--runs', nargs='+', type=parse_run,
                        default=[(1.0, 300), (0.25, 300), (0.25, 1200)],
                        help='STEP:ITERATIONS pairs (default 1:300 0.25:300 0.25:1200)')
    parser.add_argument('--jobs', type=int, default=0, help='workers (default: per core)')
    args = parser.parse_args(argv)
    by_name = {t.name: t for t in suite_tasks()}
    unknown = sorted(set(args.tasks) - set(by_name))
    if unknown:
        parser.error(f'unknown task(s) {", ".join(unknown)} (the suite has '
                     f'{", ".join(by_name)})')
    results = gaps([by_name[name] for name in args.tasks], args.count, args.seeds,
                   args.matching, args.runs, jobs=args.jobs or None)
    print(f'MSD-ACL, {args.matching} matching, {args.count} demonstrations: gap to the '
          'expert per solve')
    print(table(results))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
