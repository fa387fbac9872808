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

Reads ``results_core.json``, ``results_bags.json``, ``results_latency.json`` and, when
present, ``results_soak.json`` (``make soak``), checks each against the project's targets
and writes ``benchmarks/results.json`` and ``benchmarks/RESULTS.md``.  Prints the table.
"""

import argparse
import json
from pathlib import Path

GOALS = {
    # name: (target, 'max' or 'min', what)
    'arm7_30_positions_converged_s': (0.15, 'max', 'seconds to a converged answer, 7 '
                                      'joints, T = 100, 30 demonstrations, positions only'),
    'ms_per_iteration_50x3': (0.4, 'max', 'ms per MSD-REG iteration, T = 50, N_a = 3'),
    'ms_per_iteration_1000x7': (15.0, 'max', 'ms per MSD-REG iteration, T = 1000, N_a = 7'),
    'msd_reg_converged_everywhere': (1.0, 'min', 'share of grid sizes where MSD-REG '
                                     'converges under its defaults'),
    'latency_builtin_median_ms': (20.0, 'max', 'node latency median, built-in task, the '
                                  'slower of positions only and full state (ms)'),
    'latency_arm7_median_ms': (150.0, 'max', 'node latency median, 7 joints, T = 100, the '
                               'slower of task-space and positions-only matching (ms)'),
    'soak_p99_over_median': (3.0, 'max', 'soak: worst window p99 / median latency'),
    'maxent_ratio_1e3': (1000.0, 'min', "time to MaxCausalEnt-IRL's final gap, its time "
                         'over the best MSD run at sigma0^2 = 1e3 (the smaller of the '
                         'default and the full-state matching)'),
    'second_start_first_solve_over_warmed': (1.5, 'max', 'first solve of a second '
                                             'process over a warmed solve'),
    'bag_write_per_s': (5000.0, 'min', 'bag writes per second (arrays)'),
    'bag_read_per_s': (3000.0, 'min', 'bag reads + decodes per second (arrays)'),
}


def _ratio_comparisons(core: dict) -> list[str]:
    """Return the MaxCausalEnt-IRL comparisons a core run made (``RATIO_MATCHINGS``' keys)."""
    return sorted(name for name in core if name.startswith('maxent_ratio'))


def _cell(value, fmt='{:.2f}'):
    return 'n/a' if value is None else fmt.format(value)


def measured_values(core: dict, bags: dict, latency: dict, soak: dict | None) -> dict:
    """Return the value of every goal (``None`` when the run did not measure it)."""
    cells = {(r['horizon'], r['joints']): r for r in core['grid']}

    def ms(size):
        # every iteration runs at least one evaluation, so a slope below the evaluation's
        # own time is the slope's noise (a few iterations on a drifting host): the target
        # reads the larger of the two
        row = cells.get(size)
        if not row:
            return None
        slope = row['methods']['msd-reg']['ms_per_iteration']
        evaluation = row.get('msd_reg_evaluation', {}).get('evaluation_ms')
        return slope if evaluation is None else max(slope, evaluation)

    online = {(r['task'], r['matching']): r['median_ms'] for r in latency['online']}
    builtin = [online[k] for k in (('builtin', 'positions'), ('builtin', 'full'))
               if k in online]
    arm = [online[k] for k in (('arm7', 'task'), ('arm7', 'positions')) if k in online]
    # per comparison the best MSD run with its defaults (keys that end in the sigma0^2),
    # then the smaller over the comparisons a run made (files before 2026-12-24 made one)
    best = []
    for name in _ratio_comparisons(core):
        ratios = [entry.get('ratio') for key, entry in core[name]['methods'].items()
                  if key.endswith('sigma0^2=1000') and entry.get('ratio')]
        best.append(max(ratios) if ratios else 0.0)
    soak_ratio = None
    if soak is not None:
        soak_ratio = max(w['p99_ms'] / w['p50_ms'] for w in soak['windows'])
    converged = [row['methods']['msd-reg'].get('status') == 'converged'
                 for row in core['grid']]
    return {
        'arm7_30_positions_converged_s':
            core['arm7_30_demonstrations']['positions']['cold_seconds'],
        'ms_per_iteration_50x3': ms((50, 3)),
        'ms_per_iteration_1000x7': ms((1000, 7)),
        'msd_reg_converged_everywhere': sum(converged) / len(converged) if converged else None,
        'latency_builtin_median_ms': max(builtin) if builtin else None,
        'latency_arm7_median_ms': max(arm) if arm else None,
        'soak_p99_over_median': soak_ratio,
        'maxent_ratio_1e3': min(best) if best else None,
        'second_start_first_solve_over_warmed':
            core['compile']['second_process_first_over_warmed'],
        'bag_write_per_s': bags['write_per_s'],
        'bag_read_per_s': bags['read_deserialize_per_s'],
    }


def format_ms(value) -> str:
    """Milliseconds to one decimal, ``'-'`` for a value not measured."""
    return '-' if value is None else f'{value:.1f}'


def build(core: dict, bags: dict, latency: dict, soak: dict | None = None
          ) -> tuple[dict, str]:
    machine, rates = core['machine'], core['matmul']
    lines = ['# Benchmark results (one `make bench` run)', '',
             f"Python {machine['python']}, numpy {machine['numpy']}, numba "
             f"{machine['numba']}, {machine['processor']}, {machine['cpus']} cores.  numpy "
             f"matmul: {rates['batched_22_gflops']:.1f} GFLOP/s on batched 22 x 22 "
             f"matrices, {rates['large_1024_gflops']:.1f} GFLOP/s on 1024 x 1024.", '',
             '## Per (T, N_a): known expert statistics, default options', '',
             'ms/it is what one more iteration costs (the slope between a 2-iteration '
             "solve and the method's own); set-up is the rest of a solve "
             '(`bench_core.iteration_cost`). The targets read the larger of the slope and '
             'the evaluation (an iteration runs at least one).',
             '',
             '| T | N_a | MSD-REG ms/it | set-up ms | to converged | MSD-ACL ms/it | '
             'to converged | MaxCausalEnt ms/it | to converged | evaluation ms | GFLOP/s | '
             'of batched matmul | of large matmul | numpy evaluation ms |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|---|---|']
    for row in core['grid']:
        cells = []
        for method in ('msd-reg', 'msd-acl', 'maxcausalent'):
            entry = row['methods'].get(method)
            if entry is None:
                cells += ['-', '-']
                continue
            cells.append(f"{entry['ms_per_iteration']:.3f}")
            if method == 'msd-reg':
                cells.append(f"{entry['setup_ms']:.1f}" if 'setup_ms' in entry else '-')
            if 'status' in entry:
                flag = '' if entry['status'] == 'converged' else f" ({entry['status']})"
                cells.append(f"{entry['seconds_to_converged']:.3f} s, {entry['iterations']} "
                             f'it{flag}')
            else:
                cells.append('-')
        cost = row['msd_reg_evaluation']
        cells += [f"{cost['evaluation_ms']:.3f}", f"{cost['gflops']:.2f}",
                  f"{100 * cost['fraction_of_batched_matmul']:.1f}%",
                  f"{100 * cost['fraction_of_large_matmul']:.1f}%",
                  f"{cost['numpy_evaluation_ms']:.1f} ({cost['numba_speedup']:.0f}x)"]
        lines.append(f"| {row['horizon']} | {row['joints']} | " + ' | '.join(cells) + ' |')
    arm = core['arm7_30_demonstrations']
    lines += ['', '## 7 joints, T = 100, 30 demonstrations', '',
              '| matching | cold solve | iterations | online update median (max) | '
              'update iterations (cold) |', '|---|---|---|---|---|']
    for matching, entry in arm.items():
        lines.append(f"| {matching} | {1e3 * entry['cold_seconds']:.0f} ms | "
                     f"{entry['cold_iterations']} | {entry['update_ms_median']:.0f} "
                     f"({entry['update_ms_max']:.0f}) ms | "
                     f"{entry['update_iterations_median']:.0f} "
                     f"({entry['update_iterations_cold_median']:.0f}) |")
    for name in _ratio_comparisons(core):
        ratio = core[name]
        matching = ratio.get('matching', 'default')
        lines += ['', f"## Time to MaxCausalEnt-IRL's gap, default task, {matching} matching "
                  '(same run)', '',
                  f"MaxCausalEnt-IRL after {ratio['maxent_iterations']} iterations: gap "
                  f"{100 * ratio['maxent_gap']:.3f}% in {ratio['maxent_seconds']:.1f} s.", '',
                  '| run | iterations | time | ratio |', '|---|---|---|---|']
        for key, entry in ratio['methods'].items():
            if entry['iterations'] is None:
                lines.append(f"| {key} | never (best gap {100 * entry['best_gap']:.3f}%) "
                             '| - | - |')
            else:
                lines.append(f"| {key} | {entry['iterations']} | "
                             f"{1e3 * entry['seconds']:.1f} ms | {entry['ratio']:.0f}x |")
    compile_cost = core['compile']
    lines += ['', '## Compilation', '',
              'Fresh process, empty numba cache: warm-up (compile) '
              f"{compile_cost['first_process_warm_up_s']:.1f} s.  Second process: warm-up "
              f"(load) {compile_cost['second_process_warm_up_s']:.2f} s, then its first solve "
              f"{1e3 * compile_cost['second_process_first_solve_s']:.1f} ms against "
              f"{1e3 * compile_cost['warmed_solve_s']:.1f} ms warmed.", '',
              '## Online latency (demonstration publish to the update that includes it)', '',
              '| task | matching | median ms | p90 | p99 | max | median solve ms | to the node '
              '| wait | statistics | after the solve |',
              '|---|---|---|---|---|---|---|---|---|---|---|']
    for r in latency['online']:
        # the parts' medians (bench_latency.latencies); '-' in files written before them
        parts = ' | '.join(format_ms(r.get(f'median_{name}_ms'))
                           for name in ('arrival', 'wait', 'statistics', 'after'))
        lines.append(f"| {r['task']} | {r['matching']} | {r['median_ms']:.1f} | "
                     f"{r['p90_ms']:.1f} | {r['p99_ms']:.1f} | {r['max_ms']:.1f} | "
                     f"{r['median_solve_ms']:.1f} | {parts} |")
    lines += ['', '## Bags', '',
              f"write {bags['write_per_s']:.0f} demonstrations/s (arrays), "
              f"{bags['write_messages_per_s']:.0f}/s (rclpy messages); read + decode "
              f"{bags['read_deserialize_per_s']:.0f}/s (arrays), "
              f"{bags['read_deserialize_messages_per_s']:.0f}/s (rclpy messages).", '']
    measured = measured_values(core, bags, latency, soak)
    checks = {}
    lines += ['## Targets', '', '| target | want | measured | met | factor |',
              '|---|---|---|---|---|']
    for name, (goal, kind, what) in GOALS.items():
        value = measured[name]
        if value is None:
            met, factor = False, None
        elif kind == 'max':
            met, factor = value <= goal, value / goal
        else:
            met, factor = value >= goal, goal / value if value else None
        checks[name] = {'goal': goal, 'kind': kind, 'measured': value, 'met': met,
                        'factor_from_goal': factor, 'what': what}
        direction = '<=' if kind == 'max' else '>='
        note = '' if met or factor is None else f'{factor:.2f}x off'
        lines.append(f"| {what} | {direction} {goal:g} | {_cell(value, '{:.3g}')} | "
                     f"{'yes' if met else '**no**'} | {note} |")
    merged = {'core': core, 'bags': bags, 'latency': latency, 'soak': soak,
              'goals': checks}
    return merged, '\n'.join(lines) + '\n'


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--dir', default='benchmarks')
    args = parser.parse_args(argv)
    folder = Path(args.dir)
    core, bags, latency = (json.loads((folder / f'results_{name}.json').read_text())
                           for name in ('core', 'bags', 'latency'))
    soak_file = folder / 'results_soak.json'
    soak = json.loads(soak_file.read_text()) if soak_file.exists() else None
    for name, measured in (('latency', latency), ('soak', soak)):
        # files from before the key were measured on the multi-threaded graph
        executor = measured.get('executor', 'multi') if measured is not None else 'single'
        if executor != 'single':
            raise SystemExit(f"summary: results_{name}.json was measured on the '{executor}' "
                             "executor, not the nodes' own: re-run it without --executor")
    merged, table = build(core, bags, latency, soak)
    (folder / 'results.json').write_text(json.dumps(merged, indent=1), encoding='utf-8')
    (folder / 'RESULTS.md').write_text(table, encoding='utf-8')
    print(table)
    print(f"wrote {folder / 'results.json'} and {folder / 'RESULTS.md'}")
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
