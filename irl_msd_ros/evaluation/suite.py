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
The evaluation suite: every method on every task, demonstration count and seed.

A *cell* is (task, demonstration count, method, matching); each cell is run for
``seeds`` seeded sets of demonstrations with the default options (only the method and
the matching change; MaxCausalEnt-IRL gets ``maxent_iterations`` and MSD-ACL
``acl_iterations``, because neither converges to the tolerance within its default limit:
README, "Evaluation suite").  Count 0 is the
exact expert statistics (one run per task): what a method gets wrong with infinitely
many demonstrations is its bias, not sampling.  The demonstrations
of seed ``s`` are the same for every method and matching, and the first ``N`` of them
are the set of count ``N``.  :func:`run` returns the per-solve scores, :func:`aggregate`
the per-cell and per-count summaries and :func:`check_targets` the targets.
"""

from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
import math
import os
import time
import zlib

from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.inference import solve, summarize, targets_from_states
from irl_msd_ros.core.options import MATCHINGS, METHODS, SolverConfig
from irl_msd_ros.evaluation.metrics import oracle_gap, score
from irl_msd_ros.evaluation.tasks import suite_tasks, SuiteTask
import numpy as np

COUNTS = (5, 10, 20, 50)
EXTRA_CELLS = (('arm7', 30),)
"""Cells beyond ``COUNTS``: the issue's 7-joint case."""
FEW = 7
"""The thesis' regime: 7 demonstrations, run on every task with at most ``FEW_JOINTS``."""
FEW_JOINTS = 4


@dataclass(frozen=True)
class SuiteSpec:
    """What to run."""

    tasks: tuple[SuiteTask, ...] = field(default_factory=lambda: tuple(suite_tasks()))
    counts: tuple[int, ...] = COUNTS
    extra_cells: tuple[tuple[str, int], ...] = EXTRA_CELLS
    methods: tuple[str, ...] = METHODS
    matchings: tuple[str, ...] = MATCHINGS
    seeds: int = 10
    maxent_iterations: int = 500
    acl_iterations: int = 300
    known: bool = True
    """Also run every task once on the exact expert statistics (count 0)."""
    few: bool = True
    """Also run 7 demonstrations on the tasks with at most 4 joints."""
    overrides: tuple = ()
    """``(name, value)`` pairs applied to every configuration (for experiments)."""

    def jobs(self) -> list[tuple[SuiteTask, int, int]]:
        """``(task, count, seed)`` for every job, largest problems first."""
        extra = {}
        for name, count in self.extra_cells:
            extra.setdefault(name, set()).add(count)
        jobs = []
        for suite_task in self.tasks:
            few = {FEW} if suite_task.task.joints <= FEW_JOINTS and self.few else set()
            counts = sorted(set(self.counts) | extra.get(suite_task.name, set()) | few)
            for count in counts:
                for seed in range(self.seeds):
                    jobs.append((suite_task, count, seed))
            if self.known:
                jobs.append((suite_task, 0, 0))
        jobs.sort(key=lambda job: -job[0].task.horizon * job[0].task.joints ** 2)
        return jobs

    def config(self, method: str, matching: str) -> SolverConfig:
        """
        Return the configuration of a cell: defaults, the method, the matching.

        MaxCausalEnt-IRL and MSD-ACL get the suite's budgets unless the overrides set
        ``max_iterations`` themselves (an experiment with another budget).
        """
        values = dict(self.overrides, method=method, matching=matching)
        if 'max_iterations' not in values:
            if method == 'maxcausalent':
                values['max_iterations'] = self.maxent_iterations
            elif method == 'msd-acl':
                values['max_iterations'] = self.acl_iterations
        return SolverConfig.from_mapping(values)


RECORD_KEY = ('task', 'count', 'seed', 'method', 'matching')
"""The fields that identify a solve of the suite (one record per key)."""


def record_key(record: dict) -> tuple:
    """Return the record's ``RECORD_KEY`` values: which solve it is."""
    return tuple(record[name] for name in RECORD_KEY)


def demonstration_seed(task_name: str, seed: int) -> int:
    """Return the sampling seed of seed ``seed`` on a task (stable across processes)."""
    return zlib.crc32(f'{task_name}/{seed}'.encode())


def run_job(spec: SuiteSpec, suite_task: SuiteTask, count: int, seed: int) -> list[dict]:
    """Every method and matching on one seeded set of demonstrations."""
    task = suite_task.task
    expert = make_expert(task)
    states = None if count == 0 else sample_demonstrations(
        expert, count, demonstration_seed(suite_task.seed_name, seed)).states
    records = []
    for matching in spec.matchings:
        for method in spec.methods:
            config = spec.config(method, matching)
            targets = expert.marginals if states is None else \
                targets_from_states(states, config)
            oracle = oracle_gap(task, expert, targets.mean)
            started = time.perf_counter()
            try:
                result = solve(task, targets, config)
                goals = summarize(task, targets, result, config) \
                    if result.reward is not None else None
            except ValueError as error:
                result, goals = None, None
                failure = str(error)
            elapsed = time.perf_counter() - started
            record = {'task': suite_task.name, 'count': count, 'seed': seed,
                      'method': method, 'matching': matching}
            if result is None:
                record.update({'gap': math.inf, 'oracle_gap': oracle, 'status': 'error',
                               'error': failure, 'wall_time': elapsed, 'finite': False})
            else:
                record.update(score(task, expert, result, goals, targets.mean, elapsed,
                                    oracle).as_dict())
                record['critical_steps'] = list(goals.critical_steps) if goals else []
            records.append(record)
    return records


def run(spec: SuiteSpec, *, jobs: int | None = None, log=None) -> list[dict]:
    """
    Run the suite; ``jobs`` worker processes (default: one per core).

    :param log: called with a progress line now and then.
    """
    work = spec.jobs()
    workers = jobs or os.cpu_count() or 1
    records = []
    started = time.monotonic()
    if workers == 1:
        for index, (suite_task, count, seed) in enumerate(work):
            records.extend(run_job(spec, suite_task, count, seed))
            _progress(log, index + 1, len(work), started)
        return records
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(run_job, spec, *job) for job in work]
        for index, future in enumerate(futures):
            records.extend(future.result())
            _progress(log, index + 1, len(work), started)
    return records


def _progress(log, done: int, total: int, started: float) -> None:
    if log is not None and (done == total or done % max(total // 20, 1) == 0):
        log(f'evaluate: {done}/{total} jobs, {time.monotonic() - started:.0f} s')


def _finite(values) -> np.ndarray:
    array = np.asarray(values, dtype=np.float64)
    return array[~np.isnan(array)]


def summarize_records(records: list[dict]) -> dict:
    """Mean and worst of every score over a group of records."""
    gaps = np.array([r['gap'] for r in records], dtype=np.float64)
    goal = _finite([r.get('goal_error', np.nan) for r in records])
    floor = _finite([r.get('mean_error', np.nan) for r in records])
    # NaN where a solve's weights are all rounding (metrics.weight_sparsity)
    sparsity = _finite([r.get('sparsity', np.nan) for r in records])
    oracle = np.array([r['oracle_gap'] for r in records], dtype=np.float64)
    tp = sum(r.get('true_positives', 0) for r in records)
    detections = sum(r.get('detections', 0) for r in records)
    vias = sum(r.get('via_points', 0) for r in records)
    return {
        'solves': len(records),
        'gap_mean': float(np.mean(gaps)), 'gap_worst': float(np.max(gaps)),
        'oracle_gap_mean': float(np.mean(oracle)), 'oracle_gap_worst': float(np.max(oracle)),
        'goal_error_mean': float(goal.mean()) if goal.size else None,
        'goal_error_worst': float(goal.max()) if goal.size else None,
        'mean_error_worst': float(floor.max()) if floor.size else None,
        'precision': tp / detections if detections else None,
        'recall': tp / vias if vias else None,
        'sparsity_mean': float(sparsity.mean()) if sparsity.size else None,
        'goal_ratio_worst': float(np.nanmax([r.get('goal_ratio', np.nan) for r in records])),
        'iterations_mean': float(np.mean([r.get('iterations', 0) for r in records])),
        'iterations_max': int(max(r.get('iterations', 0) for r in records)),
        'wall_time_mean': float(np.mean([r['wall_time'] for r in records])),
        'wall_time_max': float(max(r['wall_time'] for r in records)),
        'converged': sum(r.get('status') == 'converged' for r in records),
        'finite': all(r.get('finite', False) for r in records),
    }


def aggregate(records: list[dict]) -> dict:
    """Per-cell and per-(count, method, matching) summaries."""
    cells, counts = {}, {}
    for record in records:
        cells.setdefault((record['task'], record['count'], record['method'],
                          record['matching']), []).append(record)
        counts.setdefault((record['count'], record['method'], record['matching']),
                          []).append(record)
    return {
        'cells': [dict(task=k[0], count=k[1], method=k[2], matching=k[3],
                       **summarize_records(v)) for k, v in sorted(cells.items())],
        'by_count': [dict(count=k[0], method=k[1], matching=k[2], **summarize_records(v))
                     for k, v in sorted(counts.items())],
    }


def format_percent(value, digits: int = 1) -> str:
    """Return a fraction as a percentage: ``'-'`` for None, ``inf``/``n/a`` if not finite."""
    if value is None or not np.isfinite(value):
        return '-' if value is None else ('inf' if value > 0 else 'n/a')
    return f'{100 * value:.{digits}f}%'


def _select(records, **conditions):
    return [r for r in records if all(cond(r[key]) if callable(cond) else r[key] == cond
                                      for key, cond in conditions.items())]


def check_targets(records: list[dict], tasks: tuple[SuiteTask, ...]) -> list[dict]:
    """Return the targets of the issue that introduced the suite, measured on ``records``."""
    joints = {t.name: t.task.joints for t in tasks}
    rows = []

    def target(name, want, measured, met, note=''):
        rows.append({'target': name, 'want': want, 'measured': measured, 'met': bool(met),
                     'note': note})

    for matching in ('positions', 'task'):
        reg = _select(records, method='msd-reg', matching=matching)
        label = f'msd-reg, {matching} matching'
        many = _select(reg, count=lambda c: c >= 20)
        if many:
            summary = summarize_records(many)
            worst_goal = summary['goal_error_worst']
            target(f'gap, >= 20 demonstrations, {label} (worst seed)', '<= 10%',
                   summary['gap_worst'], summary['gap_worst'] <= 0.10,
                   f"oracle floor worst {format_percent(summary['oracle_gap_worst'])}")
            target(f'goal error, >= 20 demonstrations, {label} (worst)', '<= 5%',
                   worst_goal, worst_goal is not None and worst_goal <= 0.05,
                   f"demonstrated mean's own error worst "
                   f"{format_percent(summary['mean_error_worst'])}")
        arm = _select(reg, task='arm7', count=30)
        if arm:
            summary = summarize_records(arm)
            target(f'arm7, 30 demonstrations, {label}: gap (worst seed)', '<= 7%',
                   summary['gap_worst'], summary['gap_worst'] <= 0.07,
                   f"oracle floor worst {format_percent(summary['oracle_gap_worst'])}")
            target(f'arm7, 30 demonstrations, {label}: goal error (worst)', '<= 2%',
                   summary['goal_error_worst'], (summary['goal_error_worst'] or 0) <= 0.02,
                   f"demonstrated mean's own error worst "
                   f"{format_percent(summary['mean_error_worst'])}")
        few = _select(reg, count=FEW, task=lambda name: joints.get(name, 99) <= FEW_JOINTS)
        if few:
            summary = summarize_records(few)
            target(f'stretch: 7 demonstrations, <= 4 joints, {label}: gap (worst seed)',
                   '<= 20%', summary['gap_worst'], summary['gap_worst'] <= 0.20,
                   f"oracle floor worst {format_percent(summary['oracle_gap_worst'])}")
    reg = _select(records, method='msd-reg', matching='task')
    twenty = _select(reg, count=20)
    if twenty:
        summary = summarize_records(twenty)
        target('critical steps, 20 demonstrations: recall', '>= 95%', summary['recall'],
               (summary['recall'] or 0) >= 0.95)
        target('critical steps, 20 demonstrations: precision', '>= 90%',
               summary['precision'], (summary['precision'] or 0) >= 0.90)
    builtin = _select(reg, task='builtin', count=FEW)
    if builtin:
        summary = summarize_records(builtin)
        target('critical steps, builtin, 7 demonstrations: recall', '>= 90%',
               summary['recall'], (summary['recall'] or 0) >= 0.90)
    ratios = [r.get('goal_ratio', np.nan) for r in records]
    worst = float(np.nanmax(ratios)) if ratios else np.nan
    target('largest goal / largest true goal, every cell', '<= 100', worst, worst <= 100)
    maxent = _select(records, method='maxcausalent', count=20)
    if maxent:
        summary = summarize_records(maxent)
        target('maxcausalent, 20 demonstrations: finite', 'finite', summary['finite'],
               summary['finite'], f"gap mean {format_percent(summary['gap_mean'])}")
    return rows
