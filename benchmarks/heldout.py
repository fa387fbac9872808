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
The defaults on generated tasks the suite does not hold, which they were not chosen on.

Every default (``SolverConfig``, the critical-step rule) was chosen on the evaluation
suite's generated, built-in and 7-joint tasks.  This runs the suite's own generator on
other seeds (default 100-111), MSD-REG with the defaults and task and positions
matching, for the suite's demonstration counts (7 on tasks with up to 4 joints; 20 and
50; and the exact statistics), and prints the issue's targets, the per-count table and
the per-task table at 20 demonstrations in the suite's format, so that the two can be
read side by side.
Writes ``benchmarks/results_heldout.json``.  0.9 min for the defaults with ``--jobs 1``,
beside a running suite.

    python benchmarks/heldout.py
    python benchmarks/heldout.py --first 200 --stop 230 --seeds 3
    python benchmarks/heldout.py --method msd-acl --set acl_step=1 --out /tmp/acl1.json
    python benchmarks/heldout.py --dt 0.01 --seeds 3 --out /tmp/100hz.json

``--dt 0.01`` samples every task at 100 Hz (``evaluation.tasks.at_rate``: the same times,
noise and costs per second; the tasks are named ``gen-N@0.01s`` and their demonstrations
seeded by that name): the defaults, chosen at 10 Hz, at another rate.

``--method msd-acl`` checks MSD-ACL's defaults the same way (300 iterations, as in the
suite); ``--set NAME=VALUE`` runs another option against them (compare two files with
``benchmarks/suite_cells.py``).
"""

import argparse
import json
from pathlib import Path
import time

from irl_msd_ros.cli import parse_overrides, UserError
from irl_msd_ros.evaluation.report import summary_table, targets_table, task_table
from irl_msd_ros.evaluation.suite import aggregate, check_targets, run, SuiteSpec
from irl_msd_ros.evaluation.tasks import at_rate, GENERATED_SEEDS, generated_task

OUT = Path(__file__).resolve().parent / 'results_heldout.json'


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--first', type=int, default=100, help='first generator seed')
    parser.add_argument('--stop', type=int, default=112, help='one past the last seed')
    parser.add_argument('--seeds', type=int, default=5,
                        help='demonstration sets per cell (default %(default)s)')
    parser.add_argument('--jobs', type=int, default=0, help='workers (default: per core)')
    parser.add_argument('--method', choices=('msd-reg', 'msd-acl'), default='msd-reg')
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        help='a solver option for every solve (repeatable)')
    parser.add_argument('--dt', type=float, default=None,
                        help='sample every task at dt seconds (default: as generated, 0.1 s)')
    parser.add_argument('--out', type=Path, default=OUT)
    args = parser.parse_args(argv)
    try:
        overrides = parse_overrides(args.set)
    except UserError as error:
        parser.error(str(error))
    seeds = range(args.first, args.stop)
    if not seeds or any(seed in GENERATED_SEEDS for seed in seeds):
        parser.error(f'seeds {args.first}..{args.stop - 1}: empty, or overlapping the '
                     f"suite's {list(GENERATED_SEEDS)}")
    tasks = tuple(generated_task(seed) for seed in seeds)
    if args.dt is not None:
        try:
            tasks = tuple(at_rate(task, args.dt) for task in tasks)
        except ValueError as error:
            parser.error(str(error))
    spec = SuiteSpec(tasks=tasks, counts=(20, 50),
                     extra_cells=(), methods=(args.method,), matchings=('task', 'positions'),
                     seeds=args.seeds, overrides=tuple(sorted(overrides.items())))
    started = time.monotonic()
    records = run(spec, jobs=args.jobs or None, log=print)
    took = time.monotonic() - started
    summary = aggregate(records)
    targets = [row for row in check_targets(records, spec.tasks)
               if not row['target'].startswith(('arm7', 'maxcausalent'))]
    descriptions = {t.name: t.description for t in spec.tasks}
    rate = '' if args.dt is None else f', every {args.dt:g} s'
    print(f'\n{len(spec.tasks)} generated tasks outside the suite (seeds {args.first}-'
          f'{args.stop - 1}{rate}), {args.seeds} seeds per cell, {len(records)} solves, '
          f'{took / 60:.1f} min\n')
    print(targets_table(targets) + '\n')
    print(summary_table(summary['by_count']) + '\n')
    for matching in spec.matchings:
        print(f'{args.method}, {matching} matching, 20 demonstrations:\n')
        print(task_table(summary['cells'], descriptions, args.method, matching, 20) + '\n')
    args.out.write_text(json.dumps({
        'seeds': [args.first, args.stop], 'dt': args.dt, 'sets_per_cell': args.seeds,
        'minutes': took / 60,
        'method': args.method, 'overrides': overrides,
        'targets': targets, 'by_count': summary['by_count'], 'cells': summary['cells'],
        'descriptions': descriptions}, indent=1, default=float) + '\n')
    print(f'written: {args.out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
