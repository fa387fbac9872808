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
Per suite cell, is one run's gap better or worse than another's (mean and worst seed).

A cell is (task, number of demonstrations, method, matching); its seeds are pooled.
Reads the ``results.json`` of ``irl-msd evaluate`` or ``benchmarks/heldout.py``'s file.
Prints, per number of demonstrations and matching, how many cells got better, worse
(by more than ``--margin``, in points of the gap) or stayed, then every worse cell, so
that a default can be checked against "at least as good on every cell".  Seconds.

    python benchmarks/suite_cells.py docs/evaluation/results.json NEW.json
"""

import argparse
from collections import defaultdict
import json
from pathlib import Path
import sys

import numpy as np


def cells(data: dict, method: str | None = None) -> dict:
    """
    ``{(task, count, method, matching): (gap mean, gap worst)}`` of a run's file.

    Reads the records of ``irl-msd evaluate`` (``'records'``, one per seed) or the cells of
    ``benchmarks/heldout.py`` (``'cells'``, already aggregated).
    """
    if 'cells' in data and 'records' not in data:
        return {(c['task'], c['count'], c['method'], c['matching']):
                (float(c['gap_mean']), float(c['gap_worst']))
                for c in data['cells'] if method is None or c['method'] == method}
    gaps = defaultdict(list)
    for record in data['records']:
        if method is None or record['method'] == method:
            key = (record['task'], record['count'], record['method'], record['matching'])
            gaps[key].append(float(record['gap']))
    return {key: (float(np.mean(values)), float(np.max(values)))
            for key, values in gaps.items()}


def compare(before: dict, after: dict, margin: float) -> list[dict]:
    """
    One row per cell both runs hold: mean and worst gap before and after, and a verdict.

    ``verdict`` is ``'worse'`` when the mean or the worst seed rose by more than
    ``margin`` (a fraction: 0.005 = half a point), ``'better'`` when neither rose and one
    fell by more than it, else ``'same'``.
    """
    rows = []
    for key in sorted(before.keys() & after.keys(), key=lambda k: (k[1], k[3], k[0], k[2])):
        (old_mean, old_worst), (new_mean, new_worst) = before[key], after[key]
        row = {'key': key, 'mean': (old_mean, new_mean), 'worst': (old_worst, new_worst)}
        rises = (new_mean - old_mean, new_worst - old_worst)
        if max(rises) > margin:
            row['verdict'] = 'worse'
        elif min(rises) < -margin:
            row['verdict'] = 'better'
        else:
            row['verdict'] = 'same'
        rows.append(row)
    return rows


def summary(rows: list[dict]) -> str:
    """Markdown: verdicts per (count, matching), mean gaps per matching, the worse cells."""
    counts = defaultdict(lambda: {'better': 0, 'same': 0, 'worse': 0})
    for row in rows:
        counts[(row['key'][1], row['key'][3])][row['verdict']] += 1
    lines = ['| N | matching | better | same | worse |', '|---|---|---|---|---|']
    for (count, matching), verdicts in sorted(counts.items()):
        lines.append(f'| {count or "known"} | {matching} | {verdicts["better"]} | '
                     f'{verdicts["same"]} | {verdicts["worse"]} |')
    total = {v: sum(c[v] for c in counts.values()) for v in ('better', 'same', 'worse')}
    lines.append(f'| all | | {total["better"]} | {total["same"]} | {total["worse"]} |')
    # the size of the change beside its count: each cell weighs the same
    means = defaultdict(list)
    for row in rows:
        means[(row['key'][2], row['key'][3])].append(row['mean'])
    lines += ['', "| method | matching | cells | mean of the cells' mean gaps |",
              '|---|---|---|---|']
    for (method, matching), pairs in sorted(means.items()):
        old, new = np.mean(pairs, axis=0)
        lines.append(f'| {method} | {matching} | {len(pairs)} | {old:.1%} -> {new:.1%} |')
    worse = [row for row in rows if row['verdict'] == 'worse']
    if worse:
        lines += ['', '| task | N | method | matching | gap mean | gap worst |',
                  '|---|---|---|---|---|---|']
        for row in worse:
            task, count, method, matching = row['key']
            (m0, m1), (w0, w1) = row['mean'], row['worst']
            lines.append(f'| {task} | {count or "known"} | {method} | {matching} | '
                         f'{m0:.1%} -> {m1:.1%} | {w0:.1%} -> {w1:.1%} |')
    return '\n'.join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('before', type=Path)
    parser.add_argument('after', type=Path)
    parser.add_argument('--method', default=None, help='only this method (default: all)')
    parser.add_argument('--margin', type=float, default=0.005,
                        help='a rise of the gap above this counts as worse (default '
                             '%(default)g, half a point)')
    args = parser.parse_args(argv)
    before, after = (cells(json.loads(path.read_text()), args.method)
                     for path in (args.before, args.after))
    print(summary(compare(before, after, args.margin)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
