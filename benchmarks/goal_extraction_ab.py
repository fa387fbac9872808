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
Goal extraction with the velocities thresholded too, against the product's, on suite solves.

With full matching the learned state cost has a velocity block, and the product reads
the position reward with the velocities maximised out through ``S_vv^+``
(``extraction.position_terms``, docs/math.md section 8).  Where ``S_vv`` has weak
directions the pseudo-inverse amplifies the linear term, and the goals of MSD-ACL and
MaxCausalEnt-IRL with full matching come out NaN (cancelled) or far off.  The
alternative tried here applies the goal rule's own principle to the velocities first:
expanded at the demonstrated mean state ``(x_bar, v_bar)``, the velocity directions whose
weight is below ``goal_threshold`` times the largest eigenvalue of ``S_vv`` over all steps
stay at ``v_bar``; only the others are maximised out:

    W = S_xx - S_xv (S_vv)^+_tau S_vx,    w~ = l~_x - S_xv (S_vv)^+_tau l~_v,
    l~ = l - 2 S s_bar,                   g = x_bar + (2 W)^+_tau w~

(where no velocity direction is below ``tau`` this is the product's ``W`` and ``g`` up to
rounding; tested).  Every selected solve of the suite is run once, exactly as the suite
runs it, and scored with both extractions.
Prints, per method, how many solves keep their via-point goal error (to 0.1 point),
how many get better or worse (by more than a point), how many are finite and within 5%,
and the largest goal over the largest true goal.

Not adopted (README, "What the numbers say"): a velocity direction is judged weak
against the strongest velocity weight anywhere, but the position weight it uncovers is
judged against position weights that cancel elsewhere, so a weak reward on the predicted
position ``x + dt v`` becomes a position goal.  The default sample (14 tasks, exact statistics
and 2 seeds of 10, 20 and 50 demonstrations, three methods, 294 solves) took 16 min on
two workers.

    python benchmarks/goal_extraction_ab.py
    python benchmarks/goal_extraction_ab.py --tasks builtin --counts 50 --seeds 5 --methods msd-acl
"""

import argparse
from concurrent.futures import ProcessPoolExecutor
import math

from irl_msd_ros.core import extraction
from irl_msd_ros.core.containers import symmetrize
from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.inference import solve, summarize, targets_from_states
from irl_msd_ros.core.matching import influenced_coordinates
from irl_msd_ros.evaluation.metrics import score
from irl_msd_ros.evaluation.suite import demonstration_seed, SuiteSpec
import numpy as np

METHODS = ('msd-reg', 'msd-acl', 'maxcausalent')


def thresholded_inverse(M: np.ndarray, threshold: float, rcond: float = 1e-12) -> np.ndarray:
    """
    Pseudo-inverse of each PSD ``M_t`` ``(T, k, k)`` over the directions above the threshold.

    A direction is kept when its eigenvalue is positive, at least ``threshold`` times the
    largest eigenvalue over all steps, and above ``rcond`` times its own step's largest.
    """
    values, vectors = np.linalg.eigh(symmetrize(M))
    largest = max(float(values.max(initial=0.0)), 0.0)
    keep = (values > 0) & (values >= threshold * largest) & \
        (values > rcond * values.max(axis=1, keepdims=True))
    inverse = np.where(keep, 1.0 / np.where(keep, values, 1.0), 0.0)
    return np.einsum('tij,tj,tkj->tik', vectors, inverse, vectors)


def velocity_thresholded_goals(S, lin, projection, mean, cov, threshold: float,
                               reachable, stride: int = 1) -> extraction.Goals:
    """
    :func:`~irl_msd_ros.core.extraction.extract_goals` with the velocities thresholded.

    :param S: ``(T, 2 N_a, 2 N_a)``; :param lin: ``(T, 2 N_a)``.
    :param mean: the demonstrated mean states ``(T, 2 N_a)``.
    :param stride: steps per reading interval of the critical steps (``reading_stride``).
    """
    joints = projection.shape[1]
    S = symmetrize(S)
    mean = np.asarray(mean)
    gradient = lin - 2.0 * np.einsum('tij,tj->ti', S, mean)      # l~, at the mean
    Sxv = S[:, :joints, joints:]
    gain = Sxv @ thresholded_inverse(S[:, joints:, joints:], threshold)
    W = symmetrize(S[:, :joints, :joints] - gain @ np.swapaxes(Sxv, 1, 2))
    w_at_mean = gradient[:, :joints] - np.einsum('tij,tj->ti', gain, gradient[:, joints:])
    position_mean = mean[:, :joints]
    # goals_from_mean takes the linear term about the origin: w = w~ + 2 W x_bar
    w = w_at_mean + 2.0 * np.einsum('tij,tj->ti', W, position_mean)
    keep = np.asarray(reachable, dtype=np.float64)
    W, w = W * keep[:, None, None], w * keep[:, None]
    goals, determined = extraction.goals_from_mean(W, w, position_mean, threshold,
                                                   extraction.roundoff_floors(S, joints))
    pinv = np.linalg.pinv(projection)
    weights_task = symmetrize(pinv.T @ W @ pinv)
    return extraction.Goals(goals, W, goals @ projection.T, weights_task,
                            np.einsum('tii->t', weights_task), determined,
                            extraction.critical_steps(mean, cov, projection, stride=stride))


def compare(job: tuple) -> dict:
    """Solve one suite job with full matching; its scores under both extractions."""
    name, count, seed, method = job
    spec = SuiteSpec()
    suite_task = next(t for t in spec.tasks if t.name == name)
    task = suite_task.task
    expert = make_expert(task)
    config = spec.config(method, 'full')
    if count == 0:
        targets = expert.marginals
    else:
        states = sample_demonstrations(expert, count, demonstration_seed(name, seed)).states
        targets = targets_from_states(states, config)
    result = solve(task, targets, config)
    positions = np.eye(task.n_state)[:task.joints]
    reachable = influenced_coordinates(task.dynamics(), task.horizon, positions).all(axis=1)
    product = summarize(task, targets, result, config)
    alternative = velocity_thresholded_goals(result.state_cost, result.state_linear,
                                             task.projection, targets.mean, targets.cov,
                                             config.goal_threshold, reachable,
                                             extraction.reading_stride(task.dt))
    scores = [score(task, expert, result, goals, targets.mean, 0.0, 0.0)
              for goals in (product, alternative)]
    return {'job': job, 'goal_error': [s.goal_error for s in scores],
            'goal_ratio': [s.goal_ratio for s in scores]}


def tally(rows: list[dict], method: str) -> str:
    """One line per method: unchanged, better, worse, finite, within 5%, largest ratio."""
    mine = [r for r in rows if r['job'][3] == method]
    if not mine:
        return f'{method}: no solves'
    before = np.array([r['goal_error'][0] for r in mine], dtype=float)
    after = np.array([r['goal_error'][1] for r in mine], dtype=float)
    ratio = np.array([r['goal_ratio'] for r in mine], dtype=float)
    same = np.sum((np.abs(after - before) <= 1e-3) | (before == after) |
                  (np.isnan(before) & np.isnan(after)))
    better = np.sum(after < before - 0.01)
    worse = np.sum(after > before + 0.01)

    def count(values, test):
        return int(np.sum(test(values[np.isfinite(values)])))

    return (f'{method}: {len(mine)} solves; via-point goal error unchanged (0.1 point) '
            f'{same}, better '
            f'{better}, worse {worse}; finite {count(before, lambda v: v >= 0)} -> '
            f'{count(after, lambda v: v >= 0)}, within 5% {count(before, lambda v: v <= 0.05)}'
            f' -> {count(after, lambda v: v <= 0.05)}; largest goal '
            f'{np.nanmax(ratio[:, 0]):.3g}x -> {np.nanmax(ratio[:, 1]):.3g}x, above 100x '
            f'{int(np.sum(ratio[:, 0] > 100))} -> {int(np.sum(ratio[:, 1] > 100))}')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--tasks', nargs='+', help='suite task names (default: all)')
    parser.add_argument('--counts', type=int, nargs='+', default=[0, 10, 20, 50],
                        help='demonstration counts (0 = exact statistics, one solve)')
    parser.add_argument('--seeds', type=int, default=2, help='sets per count')
    parser.add_argument('--methods', nargs='+', choices=METHODS, default=list(METHODS))
    parser.add_argument('--jobs', type=int, default=2)
    args = parser.parse_args(argv)
    names = [t.name for t in SuiteSpec().tasks]
    unknown = sorted(set(args.tasks or []) - set(names))
    if unknown:
        parser.error(f'unknown task(s) {", ".join(unknown)}; the suite has {", ".join(names)}')
    jobs = [(name, count, seed, method)
            for name in (args.tasks or names) for method in args.methods
            for count in args.counts for seed in (range(1) if count == 0 else
                                                  range(args.seeds))]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        rows = list(pool.map(compare, jobs))
    print('full matching; goal error: the worst via point of a solve (inf: a via point '
          'has no goal); product -> velocities thresholded')
    for row in rows:
        name, count, seed, method = row['job']
        before, after = ('inf' if not math.isfinite(e) else f'{100 * e:.1f}%'
                         for e in row['goal_error'])
        print(f'  {name} N={count} seed {seed} {method}: {before} -> {after}')
    for method in args.methods:
        print(tally(rows, method))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
