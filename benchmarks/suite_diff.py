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
What changed between two full suite runs (``results.json`` of ``irl-msd evaluate``).

Pairs the records by (task, count, seed, method, matching) and prints, per method and
field, how many records differ and the largest difference (relative for numbers, a
count for the critical steps and the status), so that a change that should move only
some numbers (the critical-step rule, a goal floor) can be seen to have moved only
those, and one meant to change nothing can be told from a host's rounding (runs on two
machines differ near the 16th digit for MSD and more for MaxCausalEnt-IRL's 500 chaotic
iterations; see ``suite_recheck.py``).  Seconds.

    git show c1f99b9:docs/evaluation/results.json > /tmp/before.json
    python benchmarks/suite_diff.py /tmp/before.json docs/evaluation/results.json
"""

import argparse
from collections import defaultdict
import json
import math
from pathlib import Path
import sys

from irl_msd_ros.evaluation.suite import RECORD_KEY, record_key

IGNORED = set(RECORD_KEY) | {'wall_time'}


def relative_difference(a, b) -> float:
    """Return ``|a - b| / max(|a|, |b|)``: 0 for equal values (infinities and NaNs too)."""
    if a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and
                  math.isnan(b)):
        return 0.0
    if not (isinstance(a, (int, float)) and isinstance(b, (int, float))) or \
            isinstance(a, bool) or isinstance(b, bool) or not (math.isfinite(a) and
                                                               math.isfinite(b)):
        return math.inf
    return abs(a - b) / max(abs(a), abs(b))


def compare(before: list[dict], after: list[dict], threshold: float) -> dict:
    """
    Compare the paired records, per (method, field).

    :return: ``fields``: per ``(method, field)`` the records compared, those differing by
        more than ``threshold`` (relative), the largest difference and one example;
        ``unpaired``: the keys only one run has.
    """
    old = {record_key(r): r for r in before}
    table = defaultdict(lambda: {'compared': 0, 'differing': 0, 'largest': 0.0,
                                 'example': None})
    unpaired = sorted(old.keys() ^ {record_key(r) for r in after})
    for record in after:
        stored = old.get(record_key(record))
        if stored is None:
            continue
        for field in sorted((set(record) | set(stored)) - IGNORED):
            entry = table[(record['method'], field)]
            entry['compared'] += 1
            difference = relative_difference(stored.get(field), record.get(field))
            if difference > threshold:
                entry['differing'] += 1
                if difference >= entry['largest']:
                    entry['example'] = (record_key(record), stored.get(field),
                                        record.get(field))
            entry['largest'] = max(entry['largest'], difference)
    return {'fields': dict(table), 'unpaired': unpaired}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('before', type=Path)
    parser.add_argument('after', type=Path)
    parser.add_argument('--threshold', type=float, default=1e-9,
                        help='relative difference counted as a change (default %(default)g)')
    args = parser.parse_args(argv)
    before, after = (json.loads(path.read_text())['records'] for path in
                     (args.before, args.after))
    result = compare(before, after, args.threshold)
    print(f'{len(before)} records before, {len(after)} after, {len(result["unpaired"])} '
          f'unpaired; changes above {args.threshold:g} (relative):')
    print(f'{"method":14s} {"field":16s} {"differing":>14s} {"largest":>10s}  example')
    for (method, field), entry in sorted(result['fields'].items()):
        example = ''
        if entry['example'] is not None:
            key, old, new = entry['example']
            example = f'{key[0]} N={key[1]} seed {key[2]} {key[4]}: {old!r} -> {new!r}'
        print(f'{method:14s} {field:16s} {entry["differing"]:>6d}/{entry["compared"]:<7d} '
              f'{entry["largest"]:>10.2g}  {example[:90]}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
