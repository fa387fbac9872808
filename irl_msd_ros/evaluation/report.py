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
``irl-msd evaluate``: run the suite and write ``results.json``, ``README.md`` and a figure.

``README.md`` holds the targets, a summary per demonstration count, method and matching,
and one row per task for the default method; ``suite.png`` plots the gap and the goal
error against the number of demonstrations, one line per method.
"""

from dataclasses import replace
import json
from pathlib import Path
import platform
import time

from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.evaluation.suite import aggregate, check_targets, run, SuiteSpec
from irl_msd_ros.evaluation.suite import format_percent as _percent
from irl_msd_ros.evaluation.tasks import arm7_task, builtin_task, generated_task
import numpy as np

QUICK_SPEC = SuiteSpec(
    tasks=(builtin_task(), arm7_task(), generated_task(2), generated_task(7)),
    counts=(20,), extra_cells=(('arm7', 30),),
    methods=('msd-reg', 'maxcausalent'), matchings=('task', 'positions'), seeds=2,
    maxent_iterations=300)
"""The subset ``make test`` runs (``test/test_evaluation.py`` asserts its targets)."""


def _ratio(value) -> str:
    return '-' if value is None else f'{value:.2f}'


def summary_table(by_count: list[dict]) -> str:
    """Markdown: one row per (count, method, matching)."""
    lines = ['| N | method | matching | gap mean | gap worst | oracle worst | goal error '
             'worst | demo-mean error worst | precision | recall | sparsity | iterations '
             'mean/max | time mean/max | converged |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|---|---|']
    for row in by_count:
        count = 'known' if row['count'] == 0 else row['count']
        lines.append(
            f"| {count} | {row['method']} | {row['matching']} | {_percent(row['gap_mean'])} "
            f"| {_percent(row['gap_worst'])} | {_percent(row['oracle_gap_worst'])} "
            f"| {_percent(row['goal_error_worst'])} | {_percent(row['mean_error_worst'])} "
            f"| {_ratio(row['precision'])} | {_ratio(row['recall'])} "
            f"| {row['sparsity_mean']:.2f} | {row['iterations_mean']:.0f}/"
            f"{row['iterations_max']} | {1e3 * row['wall_time_mean']:.0f}/"
            f"{1e3 * row['wall_time_max']:.0f} ms | {row['converged']}/{row['solves']} |")
    return '\n'.join(lines)


def task_table(cells: list[dict], descriptions: dict, method: str, matching: str,
               count: int) -> str:
    """Markdown: one row per task for one method, matching and count."""
    known = {c['task']: c for c in cells if c['method'] == method and
             c['matching'] == matching and c['count'] == 0}
    lines = ['| task | description | gap mean | gap worst | oracle worst | gap with '
             'known statistics | goal error worst | demo-mean error worst | precision '
             '| recall |', '|---|---|---|---|---|---|---|---|---|---|']
    for cell in cells:
        if (cell['method'], cell['matching'], cell['count']) != (method, matching, count):
            continue
        bias = known.get(cell['task'], {}).get('gap_mean')
        lines.append(
            f"| {cell['task']} | {descriptions[cell['task']]} | {_percent(cell['gap_mean'])} "
            f"| {_percent(cell['gap_worst'])} | {_percent(cell['oracle_gap_worst'])} "
            f"| {_percent(bias)} | {_percent(cell['goal_error_worst'])} "
            f"| {_percent(cell['mean_error_worst'])} | {_ratio(cell['precision'])} "
            f"| {_ratio(cell['recall'])} |")
    return '\n'.join(lines)


def targets_table(targets: list[dict]) -> str:
    """Markdown: the targets, what was measured, met or not."""
    lines = ['| target | want | measured | met | note |', '|---|---|---|---|---|']
    for row in targets:
        measured = row['measured']
        if isinstance(measured, bool):
            shown = str(measured)
        elif measured is None:
            shown = '-'
        elif '%' in row['want']:           # the want's unit is the measured one's
            shown = _percent(measured)
        else:
            shown = f'{measured:.3g}'
        lines.append(f"| {row['target']} | {row['want']} | {shown} | "
                     f"{'yes' if row['met'] else '**no**'} | {row['note']} |")
    return '\n'.join(lines)


def _drawable(values) -> np.ndarray:
    """Values for a log axis: ``None`` and non-finite values become NaN, others >= 1e-4."""
    array = np.array([np.nan if v is None else v for v in values], dtype=float)
    array[~np.isfinite(array)] = np.nan
    return np.maximum(array, 1e-4)


def plot(by_count: list[dict], path: Path) -> bool:
    """Gap and goal error against N, one line per method (mean solid, worst dashed)."""
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    matchings = sorted({r['matching'] for r in by_count},
                       key=['task', 'positions', 'full'].index)
    methods = sorted({r['method'] for r in by_count})
    fig, axes = plt.subplots(2, len(matchings), figsize=(4.2 * len(matchings), 6.5),
                             squeeze=False, sharex=True)
    colours = {'msd-reg': 'tab:blue', 'msd-acl': 'tab:green', 'maxcausalent': 'tab:red'}
    for column, matching in enumerate(matchings):
        for method in methods:
            rows = sorted((r for r in by_count if r['matching'] == matching and
                           r['method'] == method and r['count'] > 0),
                          key=lambda r: r['count'])
            counts = [r['count'] for r in rows]
            for row_index, key in enumerate(('gap', 'goal_error')):
                ax = axes[row_index, column]
                for suffix, style in (('mean', '-o'), ('worst', '--')):
                    # an infinite error (a goal missing where a via point is) is not
                    # drawable on a log axis: it is left out and said in the legend
                    values = _drawable([r[f'{key}_{suffix}'] for r in rows])
                    missing = int(np.sum(np.isnan(values)))
                    note = f' ({missing} not finite)' if missing else ''
                    ax.plot(counts, values, style, color=colours.get(method),
                            label=f'{method} {suffix}{note}')
        rows = sorted((r for r in by_count if r['matching'] == matching and
                       r['method'] == methods[0] and r['count'] > 0), key=lambda r: r['count'])
        axes[0, column].plot([r['count'] for r in rows],
                             _drawable([r['oracle_gap_mean'] for r in rows]), ':', color='grey',
                             label='oracle mean')
        axes[0, column].set_title(f'matching: {matching}')
        for row_index, label in enumerate(('gap to the expert', 'via-point goal error')):
            ax = axes[row_index, column]
            if any(np.isfinite(line.get_ydata()).any() for line in ax.get_lines()):
                ax.set_yscale('log')
            else:
                ax.text(0.5, 0.5, 'no finite values', transform=ax.transAxes,
                        ha='center', va='center')
            ax.set_xscale('log')
            ax.grid(True, which='both', alpha=0.3)
            ax.set_ylabel(label)
        axes[1, column].set_xlabel('demonstrations N')
    for ax in axes[:, 0]:   # the goal-error legend says which lines have infinite points
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def evaluate(out, *, quick: bool = False, seeds: int | None = None, jobs: int | None = None,
             overrides: dict | None = None, log=None, methods=None, matchings=None) -> str:
    """
    Run the suite (or its quick subset) and write the three files into ``out``.

    :param overrides: solver options applied to every solve (an experiment against the
        defaults); validated before anything runs.
    :param methods: only these methods (default: the spec's); :param matchings: likewise.
    :return: the targets table (markdown).
    :raises ValueError: on an unknown or invalid override, method or matching.
    """
    spec = QUICK_SPEC if quick else SuiteSpec()
    if seeds:
        spec = replace(spec, seeds=seeds)
    for name, chosen in (('methods', methods), ('matchings', matchings)):
        if chosen:
            known = getattr(spec, name)
            unknown = sorted(set(chosen) - set(known))
            if unknown:
                raise ValueError(f'{name}: {", ".join(unknown)} not in {", ".join(known)}')
            spec = replace(spec, **{name: tuple(m for m in known if m in chosen)})
    if overrides:
        SolverConfig.from_mapping(overrides)
        spec = replace(spec, overrides=tuple(sorted(overrides.items())))
    started = time.monotonic()
    records = run(spec, jobs=jobs, log=log)
    elapsed = time.monotonic() - started
    command = 'irl-msd evaluate' + (' --quick' if quick else '') + \
        (f' --seeds {seeds}' if seeds else '') + ''.join(
            f' --set {name}={value}' for name, value in spec.overrides)
    if methods:
        command += ' --methods ' + ' '.join(spec.methods)
    if matchings:
        command += ' --matchings ' + ' '.join(spec.matchings)
    command += f' --out {out}'
    return write_report(out, spec, records, elapsed, command, log=log)


def write_report(out, spec: SuiteSpec, records: list[dict], elapsed: float, command: str,
                 *, log=None) -> str:
    """
    Write ``results.json``, ``suite.png`` and ``README.md`` of a suite run into ``out``.

    :param elapsed: the run's wall time, seconds.  :param command: what produced it.
    :return: the targets table (markdown).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = aggregate(records)
    targets = check_targets(records, spec.tasks)
    descriptions = {t.name: t.description for t in spec.tasks}
    data = {'spec': {'tasks': descriptions, 'counts': list(spec.counts),
                     'overrides': dict(spec.overrides),
                     'extra_cells': [list(c) for c in spec.extra_cells],
                     'methods': list(spec.methods), 'matchings': list(spec.matchings),
                     'seeds': spec.seeds, 'maxent_iterations': spec.maxent_iterations,
                     'acl_iterations': spec.acl_iterations},
            'wall_time_s': elapsed, 'python': platform.python_version(),
            'targets': targets, **summary, 'records': records}
    (out / 'results.json').write_text(json.dumps(data, indent=1, default=float) + '\n')
    try:
        figure = plot(summary['by_count'], out / 'suite.png')
    except Exception as error:   # noqa: B902 - an hour of results must not be lost to a plot
        figure = False
        if log is not None:
            log(f'evaluate: the figure could not be drawn ({error}); README and JSON written')
    overridden = ''.join(f', {name} = {value}' for name, value in spec.overrides)
    text = [f'# Evaluation suite\n\nWritten by `{command}` in {elapsed / 60:.1f} min '
            f'({len(records)} solves, {spec.seeds} seeds per cell, Python '
            f'{platform.python_version()}).  Every solve uses the default options except '
            f'the method and the matching{overridden}; MaxCausalEnt-IRL runs '
            f'{spec.maxent_iterations} iterations and MSD-ACL {spec.acl_iterations}.  '
            f'Methods: {", ".join(spec.methods)}; matchings: {", ".join(spec.matchings)}.  '
            'N = known: the exact expert statistics.\n',
            '## Targets\n', targets_table(targets), '',
            '## By number of demonstrations\n', summary_table(summary['by_count']), '']
    # per task: the default method and matching, if this run has them
    method = 'msd-reg' if 'msd-reg' in spec.methods else spec.methods[0]
    matching = 'task' if 'task' in spec.matchings else spec.matchings[0]
    for count in sorted({c['count'] for c in summary['cells'] if c['count'] > 0}):
        text += [f'## Per task: {method}, {matching} matching, N = {count}\n',
                 task_table(summary['cells'], descriptions, method, matching, count), '']
    if figure:
        text.append('![gap and goal error against N](suite.png)\n')
    (out / 'README.md').write_text('\n'.join(text) + '\n')
    return targets_table(targets)
