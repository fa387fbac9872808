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
Merge the results of one ``make bench`` run into ``results.json`` and a Markdown table.

Reads ``results_core.json``, ``results_bags.json`` and ``results_latency.json`` (written
by the same ``make bench`` run), checks each against the project's goals and writes
``benchmarks/results.json`` and ``benchmarks/RESULTS.md``.  Prints the table.
"""

import argparse
import json
from pathlib import Path

GOALS = {
    'ms_per_iteration_50x3': 1.0,
    'ms_per_iteration_1000x7': 20.0,
    'speedup_vs_maxcausalent': 1000.0,
    'latency_median_ms': 50.0,
    'bag_write_per_s': 5000.0,
    'bag_read_per_s': 3000.0,
}


def _cell(value, fmt='{:.2f}'):
    return 'n/a' if value is None else fmt.format(value)


def build(core: dict, bags: dict, latency: dict) -> tuple[dict, str]:
    rows = core['per_iteration']
    sizes = sorted({(r['horizon'], r['joints']) for r in rows})
    methods = ['msd-reg', 'msd-acl', 'maxcausalent']
    grid = {(r['horizon'], r['joints'], r['method']): r['ms_per_iteration'] for r in rows}
    lines = ['# Benchmark results (one `make bench` run)', '',
             f"Python {core['machine']['python']}, numpy {core['machine']['numpy']}, "
             f"{core['machine']['processor']}.", '',
             '## Time per iteration (ms), known expert statistics', '',
             '| T | N_a | ' + ' | '.join(methods) + ' |', '|---|---|' + '---|' * len(methods)]
    for horizon, joints in sizes:
        lines.append(f'| {horizon} | {joints} | ' + ' | '.join(
            _cell(grid.get((horizon, joints, m))) for m in methods) + ' |')
    # scaling in T at fixed N_a: ms per iteration per time step
    lines += ['', 'Per time step (ms / iteration / T): ' + '; '.join(
        f'{m} T={h}/N_a={j}: {1e3 * grid[(h, j, m)] / h:.1f} µs'
        for m in ('msd-reg',) for h, j in sizes if (h, j, m) in grid and j == 7), '']
    target = core['time_to_target']
    gap = target['maxent_gap_after_iterations']
    lines += ['## Time to target, default task (same run)', '',
              f"MaxCausalEnt-IRL's gap after {gap['iterations']} iterations: "
              f"{100 * gap['gap']:.3f}%.", '',
              '| method | to 1%: iterations | s | to MaxCausalEnt gap: iterations | s | '
              'speedup |', '|---|---|---|---|---|---|']
    for method, entry in target['methods'].items():
        one, final = entry['1%'], entry['maxent_final_gap']
        lines.append(f"| {method} | {_cell(one['iterations'], '{}')} | "
                     f"{_cell(one['seconds'], '{:.3f}')} | "
                     f"{_cell(final['iterations'], '{}')} | "
                     f"{_cell(final['seconds'], '{:.3f}')} | "
                     f"{_cell(final.get('speedup_vs_maxcausalent'), '{:.0f}x')} |")
    online = {('positions' if r['ignore_velocities'] else 'full'): r
              for r in latency['online']}
    lines += ['', '## Online latency (demonstration publish to learned_reward publish)', '',
              '| targets | median ms | p90 ms | median solve ms |', '|---|---|---|---|']
    for key, r in online.items():
        lines.append(f"| {key} | {r['median_ms']:.1f} | {r['p90_ms']:.1f} | "
                     f"{r['median_solve_ms']:.1f} |")
    lines += ['', '## Bags', '',
              f"write {bags['write_per_s']:.0f} demonstrations/s (arrays), "
              f"{bags['write_messages_per_s']:.0f}/s (rclpy messages); read + decode "
              f"{bags['read_deserialize_per_s']:.0f}/s (arrays), "
              f"{bags['read_deserialize_messages_per_s']:.0f}/s (rclpy messages).", '']
    speedups = [entry['maxent_final_gap'].get('speedup_vs_maxcausalent')
                for method, entry in target['methods'].items() if method != 'maxcausalent']
    measured = {
        'ms_per_iteration_50x3': grid.get((50, 3, 'msd-reg')),
        'ms_per_iteration_1000x7': grid.get((1000, 7, 'msd-reg')),
        'speedup_vs_maxcausalent': max((s for s in speedups if s), default=None),
        'latency_median_ms': min(r['median_ms'] for r in online.values()),
        'bag_write_per_s': bags['write_per_s'],
        'bag_read_per_s': bags['read_deserialize_per_s'],
    }
    lower_is_better = {'ms_per_iteration_50x3', 'ms_per_iteration_1000x7',
                       'latency_median_ms'}
    checks = {}
    lines += ['## Goals', '', '| goal | target | measured | met | factor |',
              '|---|---|---|---|---|']
    for name, goal in GOALS.items():
        value = measured[name]
        if value is None:
            met, factor = False, None
        elif name in lower_is_better:
            met, factor = value <= goal, value / goal
        else:
            met, factor = value >= goal, goal / value
        checks[name] = {'goal': goal, 'measured': value, 'met': met,
                        'factor_from_goal': factor}
        direction = '<=' if name in lower_is_better else '>='
        lines.append(f"| {name} | {direction} {goal:g} | {_cell(value, '{:.3g}')} | "
                     f"{'yes' if met else 'no'} | "
                     f"{'' if met or factor is None else f'{factor:.2f}x off'} |")
    merged = {'core': core, 'bags': bags, 'latency': latency, 'goals': checks}
    return merged, '\n'.join(lines) + '\n'


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--dir', default='benchmarks')
    args = parser.parse_args(argv)
    folder = Path(args.dir)
    core, bags, latency = (json.loads((folder / f'results_{name}.json').read_text())
                           for name in ('core', 'bags', 'latency'))
    merged, table = build(core, bags, latency)
    (folder / 'results.json').write_text(json.dumps(merged, indent=1), encoding='utf-8')
    (folder / 'RESULTS.md').write_text(table, encoding='utf-8')
    print(table)
    print(f"wrote {folder / 'results.json'} and {folder / 'RESULTS.md'}")
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
