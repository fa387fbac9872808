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
Does a change alter any result of the evaluation suite?  Re-run some of its jobs twice.

Runs every ``--every``-th job of the suite (a job: one task, demonstration count and
seed, with every method and matching; the suite's own order, largest problems first,
starting at ``--offset``) and writes the records (``--write``), or compares them with
records written before (``--against``), field by field, except the wall time.  Meant
for changes that should not change a single number (a faster kernel that sums the same
terms in the same order): run it with ``--write`` on the code before the change
(``PYTHONPATH`` pointing at a worktree of it) and with ``--against`` after; any
difference is a bug.  Both runs must be on one machine: the stored suite
(``docs/evaluation/results.json``) is not reproducible to the last bit on another
machine (its demonstrated means already differ in the 16th digit, as numpy's BLAS
kernels depend on the processor).  A change meant to change results needs the full
suite (``make quality``), not this.  Exit status 1 if any record differs.

    PYTHONPATH=/tmp/before python benchmarks/suite_recheck.py --write /tmp/before.json
    python benchmarks/suite_recheck.py --against /tmp/before.json

``--against-suite RESULTS`` compares with the same jobs' records of a full suite run
(``irl-msd evaluate``'s ``results.json``) made on this machine: the check that the
code of today still gives that run's numbers.

    python benchmarks/suite_recheck.py --against-suite docs/evaluation/results.json --every 40
"""

import argparse
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
import json
import math
import os
from pathlib import Path
import sys
import time

from irl_msd_ros.evaluation.suite import record_key, run_job, SuiteSpec

IGNORED = {'wall_time'}
"""Fields that differ between runs of the same code."""


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def differences(stored: dict, fresh: dict) -> list[str]:
    """Return ``'field: stored -> fresh'`` for every field (but the ignored) that differs."""
    keys = (set(stored) | set(fresh)) - IGNORED
    return [f'{key}: {stored.get(key)!r} -> {fresh.get(key)!r}' for key in sorted(keys)
            if not _same(stored.get(key), fresh.get(key))]


def kinds(differing: list) -> Counter:
    """Count differing records by ``(method, matching, the names of the fields)``."""
    return Counter((key[3], key[4], tuple(item.split(':')[0] for item in found))
                   for key, found in differing)


def _normalised(record: dict) -> dict:
    # the stored records went through JSON: compare like with like
    return json.loads(json.dumps(record, default=float))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument('--write', help='write the records to this JSON file')
    what.add_argument('--against', help='compare with the records of this JSON file')
    what.add_argument('--against-suite', metavar='RESULTS',
                      help="compare with the same jobs' records in a suite run's results.json")
    parser.add_argument('--every', type=int, default=10,
                        help='re-run every N-th job (default %(default)s)')
    parser.add_argument('--offset', type=int, default=0,
                        help='index of the first job re-run (default %(default)s)')
    parser.add_argument('--jobs', type=int, default=os.cpu_count() or 1,
                        help='worker processes (default: one per core)')
    args = parser.parse_args(argv)
    if args.every < 1 or args.offset < 0:
        parser.error('--every must be at least 1 and --offset at least 0')
    spec = SuiteSpec()
    work = spec.jobs()[args.offset::args.every]
    started = time.monotonic()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        records = [_normalised(record) for future in
                   [pool.submit(run_job, spec, *job) for job in work]
                   for record in future.result()]
    took = time.monotonic() - started
    described = (f'{len(work)} of {len(spec.jobs())} suite jobs (every {args.every}th from '
                 f'{args.offset}), {len(records)} records, in {took:.0f} s')
    if args.write:
        Path(args.write).write_text(json.dumps(
            {'every': args.every, 'offset': args.offset, 'records': records}) + '\n')
        print(f'{described}: written to {args.write}')
        return 0
    against = args.against or args.against_suite
    before = json.loads(Path(against).read_text())
    if args.against_suite:
        chosen = {(suite_task.name, count, seed) for suite_task, count, seed in work}
        stored = {record_key(record): record for record in before['records']
                  if (record['task'], record['count'], record['seed']) in chosen}
    else:
        if (before['every'], before['offset']) != (args.every, args.offset):
            parser.error(f'{against} has --every {before["every"]} --offset '
                         f'{before["offset"]}; run with the same')
        stored = {record_key(record): record for record in before['records']}
    differing = []
    for record in records:
        old = stored.pop(record_key(record), None)
        found = ['not in the earlier run'] if old is None else differences(old, record)
        if found:
            differing.append((record_key(record), found))
    differing += [(key, ['only in the earlier run']) for key in stored]
    print(f'{described}, against {against}: {len(differing)} records differ')
    # every differing record is counted here, whatever the listing below leaves out
    for (method, matching, fields), count in sorted(kinds(differing).items()):
        print(f'  {count} {method}, {matching}: {", ".join(fields)}')
    for key, found in differing[:20]:
        print(f'  {key}: ' + '; '.join(found[:4]))
    return 1 if differing else 0


if __name__ == '__main__':
    sys.exit(main())
