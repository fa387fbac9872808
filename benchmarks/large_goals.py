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
Re-solve the solves of a stored suite run whose goals exceeded a bound, with this code.

For a change to goal extraction (the rounding floors of ``extraction.roundoff_floors``):
every solve of ``results.json`` whose largest goal was more than ``--bound`` times the
largest true goal (``goal_ratio``) is run again exactly as the suite ran it (its task,
demonstration set, method and matching) and scored again.  Prints the old and new ratio
per solve and the largest new one.  A floor only ever drops directions, so the solves
below the bound before are not re-run.  The 49 of the c1f99b9 run took 7 min with
``--jobs 1``, beside another run.

    python benchmarks/large_goals.py docs/evaluation/results.json
"""

import argparse
from concurrent.futures import ProcessPoolExecutor
import json
from pathlib import Path
import sys

from irl_msd_ros.evaluation.suite import record_key, run_job, SuiteSpec


def resolve(key: tuple) -> dict:
    """Re-run one solve of the suite, given its ``record_key``."""
    name, count, seed, method, matching = key
    base = SuiteSpec()
    spec = SuiteSpec(tasks=tuple(t for t in base.tasks if t.name == name),
                     methods=(method,), matchings=(matching,))
    (record,) = run_job(spec, spec.tasks[0], count, seed)
    return record


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('results', type=Path)
    parser.add_argument('--bound', type=float, default=100.0)
    parser.add_argument('--jobs', type=int, default=0, help='workers (default: per core)')
    args = parser.parse_args(argv)
    records = json.loads(args.results.read_text())['records']
    large = [r for r in records if (r.get('goal_ratio') or 0.0) > args.bound]
    keys = [record_key(r) for r in large]
    with ProcessPoolExecutor(max_workers=args.jobs or None) as pool:
        fresh = list(pool.map(resolve, keys))
    print(f'{len(large)} of {len(records)} solves had a goal above {args.bound:g}x the '
          'largest true goal; again with this code:')
    for old, new in zip(large, fresh):
        print(f"  {old['task']} N={old['count']} seed {old['seed']} {old['method']} "
              f"{old['matching']}: {old['goal_ratio']:.3g} -> {new['goal_ratio']:.3g} "
              f"(gap {100 * old['gap']:.1f}% -> {100 * new['gap']:.1f}%)")
    worst = max((r['goal_ratio'] for r in fresh), default=float('nan'))
    print(f'largest now: {worst:.3g}x')
    return 0


if __name__ == '__main__':
    sys.exit(main())
