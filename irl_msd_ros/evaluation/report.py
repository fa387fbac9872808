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
error against the number of demonstrations, one line per method.  :func:`combine` writes
the same three files from parts of the suite run separately (``--methods`` and
``--matchings``), as if they had been one run.
"""

from dataclasses import replace
import itertools
import json
from pathlib import Path
import platform
import subprocess
import time

from irl_msd_ros.core.options import MATCHINGS, METHODS, SolverConfig
from irl_msd_ros.evaluation.suite import aggregate, check_targets, RECORD_KEY, record_key, run
from irl_msd_ros.evaluation.suite import format_percent as _percent
from irl_msd_ros.evaluation.suite import SuiteSpec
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
            f"| {_ratio(row['sparsity_mean'])} | {row['iterations_mean']:.0f}/"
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


def parts_table(parts: list[dict]) -> str:
    """Markdown: one row per part of a combination (:func:`combine`)."""
    lines = ['| part | methods | matchings | solves | minutes (the run, or its solves) | commit '
             '| written by |',
             '|---|---|---|---|---|---|---|']
    for part in parts:
        command = part.get('command')
        lines.append(f"| {part['path']} | {', '.join(part['methods'])} "
                     f"| {', '.join(part['matchings'])} | {part['solves']} "
                     f"| {part['wall_time_s'] / 60:.1f} | {part.get('commit') or 'not recorded'} "
                     f"| {f'`{command}`' if command else 'not recorded'} |")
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


def spec_fields(spec: SuiteSpec) -> dict:
    """Return the ``spec`` of ``results.json``: what was run, in JSON types."""
    return {'tasks': {t.name: t.description for t in spec.tasks}, 'counts': list(spec.counts),
            'overrides': dict(spec.overrides),
            'extra_cells': [list(c) for c in spec.extra_cells],
            'methods': list(spec.methods), 'matchings': list(spec.matchings),
            'seeds': spec.seeds, 'maxent_iterations': spec.maxent_iterations,
            'acl_iterations': spec.acl_iterations}


PART_FIELDS = ('methods', 'matchings')
"""The ``spec`` fields in which the parts of one suite differ (``--methods``, ``--matchings``)."""


def source_commit() -> str | None:
    """
    Return the git commit of the running ``irl_msd_ros`` source (``+dirty``: with edits).

    ``None`` when the package is not run from a git checkout (an installed wheel) or git is
    missing: a results file then says only which Python ran it.
    """
    here = Path(__file__).resolve()
    try:
        top = subprocess.run(['git', 'rev-parse', '--show-toplevel', 'HEAD'], cwd=here.parent,
                             capture_output=True, text=True, timeout=10, check=True)
        root, commit = top.stdout.split()
        if (Path(root) / 'irl_msd_ros' / 'evaluation' / here.name).resolve() != here:
            return None      # a checkout of something else that happens to contain us
        edits = subprocess.run(['git', 'status', '--porcelain', '--untracked-files=no', '--',
                                'irl_msd_ros'], cwd=root, capture_output=True, text=True,
                               timeout=10, check=True)
    except (OSError, subprocess.SubprocessError, ValueError):
        return None
    return commit + ('+dirty' if edits.stdout.strip() else '')


def write_report(out, spec: SuiteSpec, records: list[dict], elapsed: float, command: str,
                 *, log=None, parts: list[dict] | None = None, commit: str | None = None,
                 origin: str | None = None) -> str:
    """
    Write ``results.json``, ``suite.png`` and ``README.md`` of a suite run into ``out``.

    :param elapsed: the run's wall time, seconds (of a combination: its parts' sum).
    :param command: what produced it.
    :param parts: of a combination (:func:`combine`), where each part's records came from.
    :param commit: the source the records were computed with (default: the running
        source's, :func:`source_commit`; none for a combination, whose parts say it).
    :param origin: the README's first sentence, where it is not "written by ``command``"
        (records taken from an earlier run).
    :return: the targets table (markdown).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = aggregate(records)
    targets = check_targets(records, spec.tasks)
    descriptions = {t.name: t.description for t in spec.tasks}
    data = {'spec': spec_fields(spec), 'command': command,
            'commit': commit if commit is not None or parts else source_commit(),
            'wall_time_s': elapsed, 'python': platform.python_version()}
    if parts:
        data['parts'] = parts
    data.update({'targets': targets, **summary, 'records': records})
    (out / 'results.json').write_text(json.dumps(data, indent=1, default=float) + '\n')
    try:
        figure = plot(summary['by_count'], out / 'suite.png')
    except Exception as error:   # noqa: B902 - an hour of results must not be lost to a plot
        figure = False
        if log is not None:
            log(f'evaluate: the figure could not be drawn ({error}); README and JSON written')
    overridden = ''.join(f', {name} = {value}' for name, value in spec.overrides)
    if origin is not None:
        pass
    elif parts:
        origin = (f'Combined by `{command}` from {len(parts)} parts run separately '
                  f'({elapsed / 60:.1f} min in all; the table below says which records came '
                  f'from which part), {len(records)} solves, {spec.seeds} seeds per cell.')
    else:
        origin = (f'Written by `{command}` in {elapsed / 60:.1f} min ({len(records)} solves, '
                  f'{spec.seeds} seeds per cell, Python {platform.python_version()}, commit '
                  f'{data["commit"] or "unknown"}).')
    budgets = '' if 'max_iterations' in dict(spec.overrides) else (
        f'; MaxCausalEnt-IRL runs {spec.maxent_iterations} iterations and MSD-ACL '
        f'{spec.acl_iterations}')
    text = [f'# Evaluation suite\n\n{origin}  Every solve uses the default options except '
            f'the method and the matching{overridden}{budgets}.  '
            f'Methods: {", ".join(spec.methods)}; matchings: {", ".join(spec.matchings)}.  '
            'N = known: the exact expert statistics.\n',
            '## Targets\n', targets_table(targets), '',
            '## By number of demonstrations\n', summary_table(summary['by_count']), '']
    if parts:
        text += ['## Parts\n', parts_table(parts), '']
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


def load_results(path) -> dict:
    """Read the ``results.json`` in ``path`` (a directory or the file), checking its form."""
    file = Path(path)
    if file.is_dir():
        file = file / 'results.json'
    try:
        data = json.loads(file.read_text())
    except OSError as error:
        raise ValueError(f'{file}: cannot be read ({error.strerror})') from None
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ValueError(f'{file}: not JSON ({error})') from None
    if not (isinstance(data, dict) and isinstance(data.get('spec'), dict)
            and isinstance(data.get('records'), list)
            and all(isinstance(data['spec'].get(name), list) for name in PART_FIELDS)):
        raise ValueError(f'{file}: not the results.json of irl-msd evaluate '
                         '(no spec with methods and matchings, or no records)')
    return data


def spec_of(fields: dict) -> SuiteSpec:
    """Return the suite (full or quick, its seeds and overrides) whose parts have ``fields``."""
    overrides = tuple(sorted(fields.get('overrides', {}).items()))
    for base in (SuiteSpec(), QUICK_SPEC):
        spec = replace(base, seeds=fields.get('seeds'), overrides=overrides)
        expected = spec_fields(spec)
        if all(expected[name] == fields.get(name) for name in expected
               if name not in PART_FIELDS):
            return spec
    raise ValueError('the parts are not of a suite this version runs (its tasks, counts or '
                     'iteration limits differ): run them again, or combine them with the '
                     'version that wrote them')


def combine(out, parts, *, log=None) -> str:
    """
    Write one report from parts of the suite run separately (``--methods``/``--matchings``).

    Every part must be of the same suite (tasks, counts, seeds, overrides, iteration
    limits); together they must hold each method with each matching exactly once, each
    with all of its solves.  The records are not re-scored: the combination's tables
    are what one run over the same code would print, and its ``parts`` say which part
    (and which commit, where the part recorded it) each record came from.

    :param parts: directories (or ``results.json`` files) of ``irl-msd evaluate --out``.
    :return: the targets table (markdown).
    :raises ValueError: on a part that cannot be read, parts of different suites, a method
        and matching in two parts or in none, or a part with solves missing.
    """
    if len(parts) < 2:
        raise ValueError('--combine needs at least two parts')
    loaded = [(str(path), load_results(path)) for path in parts]
    first_path, first = loaded[0]
    fields = {name: value for name, value in first['spec'].items() if name not in PART_FIELDS}
    for path, data in loaded[1:]:
        other = {name: value for name, value in data['spec'].items()
                 if name not in PART_FIELDS}
        differing = sorted(name for name in set(fields) | set(other)
                           if fields.get(name) != other.get(name))
        if differing:
            raise ValueError(f'{path} is not a part of the suite of {first_path}: they differ '
                             f'in {", ".join(differing)}')
    spec = spec_of(fields)
    jobs = len(spec.jobs())
    owner = {}
    provenance = []
    for path, data in loaded:
        declared = list(itertools.product(data['spec']['methods'], data['spec']['matchings']))
        for pair in declared:
            if pair in owner:
                raise ValueError(f'{pair[0]} with {pair[1]} matching is in both '
                                 f'{owner[pair]} and {path}')
            owner[pair] = path
        counted = dict.fromkeys(declared, 0)
        seen = set()
        for record in data['records']:
            if not isinstance(record, dict) or not all(name in record for name in RECORD_KEY):
                raise ValueError(f'{path}: a record without {", ".join(RECORD_KEY)}')
            key = record_key(record)
            if key in seen:
                raise ValueError(f'{path}: the solve {key} is recorded twice')
            seen.add(key)
            pair = (record['method'], record['matching'])
            if pair not in counted:
                raise ValueError(f'{path}: a record of {pair[0]} with {pair[1]} matching, '
                                 'which its spec does not run')
            counted[pair] += 1
        short = [f'{m} with {k} matching ({counted[(m, k)]} of {jobs})'
                 for m, k in declared if counted[(m, k)] != jobs]
        if short:
            raise ValueError(f'{path}: solves missing: {"; ".join(short)}')
        provenance.append({'path': path, 'methods': data['spec']['methods'],
                           'matchings': data['spec']['matchings'],
                           'solves': len(data['records']),
                           'wall_time_s': float(data.get('wall_time_s', 0.0)),
                           'command': data.get('command'), 'commit': data.get('commit'),
                           'python': data.get('python')})
    methods = tuple(m for m in METHODS if any(m == pair[0] for pair in owner))
    matchings = tuple(m for m in MATCHINGS if any(m == pair[1] for pair in owner))
    missing = [f'{m} with {k} matching' for m, k in itertools.product(methods, matchings)
               if (m, k) not in owner]
    if missing:
        raise ValueError(f'the parts leave out {", ".join(missing)}')
    spec = replace(spec, methods=methods, matchings=matchings)
    records = [record for _, data in loaded for record in data['records']]
    elapsed = sum(part['wall_time_s'] for part in provenance)
    command = 'irl-msd evaluate --combine ' + ' '.join(path for path, _ in loaded) + \
        f' --out {out}'
    return write_report(out, spec, records, elapsed, command, log=log, parts=provenance)
