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
Goals and weights of a learned state reward, in joint and task space.

The state reward ``-s'S_t s + s'l_t`` is first maximised over the velocities (``docs/math.md``
section 8): the joint-position weight is the Schur complement
``W_t = S_xx - S_xv S_vv^+ S_vx`` and the linear term ``w_t = l_x - S_xv S_vv^+ l_v``, so that
a reward that sits on ``x + dt v`` just before a via point (it is predictive) is read as a
reward on the position.  The goal is measured from the demonstrated mean ``mu_t``:

    g_t = mu_t + (2 W_t)^+_tau (w_t - 2 W_t mu_t)

where the pseudo-inverse keeps only the eigen-directions of ``W_t`` whose weight is at
least ``tau`` (``goal_threshold``) times the largest weight over all steps, and above the
rounding error of the Schur complement (:func:`roundoff_floors`).  In every other
direction the reward is too weak to locate a goal, which therefore stays at the
demonstrated mean.  Where ``W_t`` is invertible and above the threshold this equals
``W_t^{-1} w_t / 2``; below the threshold ``g = R^+ r / 2`` would be amplified noise.  A step
below the threshold in every direction has no goal: NaN.

Task space ``y = P x``: ``R^TS_t = P^+' W_t P^+`` and ``g^TS_t = P g_t``.  At steps whose
positions no action reaches (steps 1 and 2 of the double integrator) the learned weight
only reports the sampling noise of the demonstrations; it is dropped, so those steps
have no goal.

Critical steps come from the demonstrations themselves (:func:`critical_steps`): where
the demonstrated task-space spread narrows into a funnel and widens again
(:func:`funnel_steps`), or where the demonstrated mean acceleration bends
(:func:`kink_steps`).
"""

from dataclasses import dataclass
import math

from irl_msd_ros.core.containers import FloatArray, symmetrize
import numpy as np
from scipy.ndimage import median_filter


@dataclass(frozen=True)
class Goals:
    """Per-step goals and weights."""

    goals_joint: FloatArray
    """Goal joint positions ``g_t``, shape ``(T, N_a)``; NaN rows where undetermined."""
    weights_joint: FloatArray
    """Joint-position weight with velocities maximised out, shape ``(T, N_a, N_a)``."""
    goals_task: FloatArray
    """Task-space goals, shape ``(T, d)``; NaN rows where undetermined."""
    weights_task: FloatArray
    """Task-space weights, shape ``(T, d, d)``."""
    weight_trace: FloatArray
    """``tr(R^TS_t)``, shape ``(T,)``."""
    determined: FloatArray
    """Number of goal directions above the threshold per step, shape ``(T,)`` (int)."""
    critical_steps: tuple[int, ...]
    """1-based steps where the demonstrations funnel or their mean bends
    (:func:`critical_steps`)."""


def velocity_solve(S: FloatArray, joints: int, *,
                   rcond: float = 1e-12) -> tuple[FloatArray, FloatArray]:
    """
    Return ``S_xv S_vv^+`` and ``cond(S_vv)`` of the symmetrised ``S``, from one eigh of ``S_vv``.

    ``S_vv = U diag(e) U'``; the pseudo-inverse drops the eigenvalues whose magnitude is at
    most ``rcond`` times the largest (``numpy.linalg.pinv``'s rule), and the condition
    number is that of the kept ones (0 where ``S_vv = 0``), what :func:`roundoff_floors`
    reads.  The gain is formed as ``((S_xv U) diag(1/e)) U'``: a direction of ``S_vv``
    with a tiny eigenvalue multiplies only ``S_xv``'s own component along it, where
    ``S_xv (U diag(1/e) U')`` (``pinv``'s order) spreads that eigenvalue's ``1/e`` over
    every entry before the product, so its rounding reaches ``W`` in every direction.

    :param S: ``(T, 2 N_a, 2 N_a)``.
    :return: the gain ``(T, N_a, N_a)`` and the condition numbers ``(T,)``.
    """
    S = symmetrize(S)
    values, vectors = np.linalg.eigh(S[:, joints:, joints:])
    magnitude = np.abs(values)
    largest = magnitude.max(axis=1)
    kept = magnitude > rcond * largest[:, None]
    inverse = np.where(kept, 1.0 / np.where(kept, values, 1.0), 0.0)
    gain = ((S[:, :joints, joints:] @ vectors) * inverse[:, None, :]) @ \
        np.swapaxes(vectors, 1, 2)
    smallest = np.where(kept, magnitude, np.inf).min(axis=1)
    smallest = np.where(np.isfinite(smallest), smallest, 1.0)   # S_vv = 0: no solve at all
    return gain, np.where(largest > 0, largest / smallest, 0.0)


def velocity_gain(S: FloatArray, joints: int, *, rcond: float = 1e-12) -> FloatArray:
    """``S_xv S_vv^+`` of the symmetrised ``S`` ``(T, 2 N_a, 2 N_a)``, shape ``(T, N_a, N_a)``."""
    return velocity_solve(S, joints, rcond=rcond)[0]


def position_terms(S: FloatArray, lin: FloatArray, joints: int, *,
                   rcond: float = 1e-12,
                   gain: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
    """
    Return the position reward with the velocities maximised out (module docstring).

    :param S: ``(T, n, n)`` with ``n = 2 N_a`` (or ``N_a``: returned as is).
    :param lin: ``(T, n)``.
    :param gain: :func:`velocity_gain` of ``S``, when the caller has it already.
    :return: ``W`` ``(T, N_a, N_a)`` and ``w`` ``(T, N_a)``.
    """
    S = symmetrize(S)
    if S.shape[1] == joints:
        return S, lin
    Sxv = S[:, :joints, joints:]
    if gain is None:
        gain = velocity_gain(S, joints, rcond=rcond)
    W = symmetrize(S[:, :joints, :joints] - gain @ np.swapaxes(Sxv, 1, 2))
    w = lin[:, :joints] - np.einsum('tij,tj->ti', gain, lin[:, joints:])
    return W, w


def position_weights(S: FloatArray, joints: int, *, rcond: float = 1e-12) -> FloatArray:
    """``S_xx - S_xv S_vv^+ S_vx`` per step, shape ``(T, N_a, N_a)``."""
    return position_terms(S, np.zeros(S.shape[:2]), joints, rcond=rcond)[0]


def goals_from_mean(W: FloatArray, w: FloatArray, mean: FloatArray, threshold: float,
                    floors: FloatArray | None = None, reach: float | None = None
                    ) -> tuple[FloatArray, FloatArray]:
    """
    ``g_t = mu_t + (2 W_t)^+_tau (w_t - 2 W_t mu_t)`` (module docstring).

    :param W: ``(T, N_a, N_a)``; :param w: ``(T, N_a)``; :param mean: ``mu_t``, ``(T, N_a)``.
    :param threshold: ``tau``, relative to the largest eigenvalue of ``W`` over all steps.
    :param floors: ``(T,)``: per step, the weight below which an eigenvalue of ``W_t`` is
        rounding error (:func:`roundoff_floors`); such a direction is never kept, whatever
        ``tau`` says.  None: no floor.
    :param reach: the largest distance, in joint units (rad), a goal may lie from ``mu_t``
        along one eigen-direction (:data:`GOAL_REACH` times :func:`demonstrated_extent`);
        a direction whose goal lies farther is left at the mean and not counted as
        determined.  None: no limit.
    :return: goals ``(T, N_a)`` (NaN rows where no direction is determined) and the number
        of determined directions per step ``(T,)``.
    """
    values, vectors = np.linalg.eigh(symmetrize(W))
    largest = float(values.max()) if values.size else 0.0
    keep = values >= threshold * largest if largest > 0 else np.zeros_like(values, bool)
    keep &= values > 0
    if floors is not None:
        keep &= values > np.asarray(floors)[:, None]
    inverse = np.where(keep, 1.0 / np.where(keep, 2.0 * values, 1.0), 0.0)
    residual = w - 2.0 * np.einsum('tij,tj->ti', W, mean)
    projected = np.einsum('tji,tj->ti', vectors, residual) * inverse
    if reach is not None:
        keep &= np.abs(projected) <= reach
        projected = np.where(keep, projected, 0.0)
    goals = mean + np.einsum('tij,tj->ti', vectors, projected)
    count = keep.sum(axis=1)
    goals[count == 0] = np.nan
    return goals, count


SCHUR_ROUNDOFF = 1e-9
"""An eigenvalue of ``W_t`` below this times ``|S_t|`` is rounding of the Schur complement."""

SOLVE_ROUNDOFF = 16.0 * np.finfo(np.float64).eps
"""Relative rounding of ``S_vv^+ S_vx`` per unit of ``cond(S_vv)``, with a margin of 16."""


def roundoff_floors(S: FloatArray, joints: int | None = None, *, rcond: float = 1e-12,
                    velocity: tuple[FloatArray, FloatArray] | None = None) -> FloatArray:
    """
    Per step, the weight in ``W_t`` that rounding alone can produce.

    ``W_t = S_xx - S_xv S_vv^+ S_vx`` subtracts two terms of the size of ``S_t``; where they
    cancel (a reward that weighs only ``x + dt v`` and nothing else, as MSD-ACL learns with
    full matching) what is left is rounding.  The relative threshold ``tau`` cannot tell:
    if every step cancels, the largest weight is itself rounding, and ``tau`` times it
    keeps rounding directions, whose goals are then numbers like 1e15.  Two bounds, the
    larger counts: ``1e-9 |S_t|_2`` for the subtraction, and, for the solve with ``S_vv``
    (relative error ``eps cond(S_vv)``, ``cond`` as ``pinv`` sees it, at most ``1/rcond``),
    ``16 eps cond(S_vv) |S_xv|_2 |S_xv S_vv^+|_2``.  The second one is zero where the
    velocities do not couple to the positions, so a weight on the positions alone is
    kept however ill-conditioned ``S_vv`` is (docs/math.md section 8).

    :param S: ``(T, n, n)``.
    :param joints: ``N_a`` when ``n = 2 N_a``; ``None`` (or ``n = N_a``): the first bound only.
    :param velocity: :func:`velocity_solve` of ``S``, when the caller has it already.
    :return: ``(T,)``.
    """
    S = symmetrize(S)
    floors = SCHUR_ROUNDOFF * np.abs(np.linalg.eigvalsh(S)).max(axis=1, initial=0.0)
    if joints is None or S.shape[1] == joints:
        return floors
    gain, condition = velocity_solve(S, joints, rcond=rcond) if velocity is None \
        else velocity
    solve = SOLVE_ROUNDOFF * condition * \
        np.linalg.norm(S[:, :joints, joints:], 2, axis=(1, 2)) * \
        np.linalg.norm(gain, 2, axis=(1, 2))
    return np.maximum(floors, solve)


GOAL_REACH = 2.0
"""A goal direction whose goal lies farther than this many demonstrated extents
(:func:`demonstrated_extent`) from the demonstrated mean is undetermined.  Over the
region the demonstrations visit, ``-w (x - g)^2`` with ``|g - mu| = k`` extents differs from
the linear push ``2 w (g - mu) x`` by a curvature term ``1 / (2 k)`` of its size or less, so
the data fix the push, not the goal: ``g`` is that push over a weight the solve
determines only up to its tolerance and sampling noise, and comes out at up to 7.6e6 times
the largest true goal (MSD-ACL with full matching, on the suite).  Where a solve
locates a via point, its goal lies a small fraction of an extent from the mean (docs/math.md
section 8 gives the measurement; README, "Evaluation suite")."""

CRITICAL_Z = 2.5
"""A funnel must be deeper than this many noise levels to make a step critical."""

READING_INTERVAL = 0.1
"""Seconds: the sampling interval the step rules' constants count in (``dt`` of the thesis'
task and of every generated suite task, where each was measured).  A task sampled faster
is read in intervals of :func:`reading_stride` steps: a via point's funnel and the spread's
sampling noise span a time, not a number of steps (at 100 Hz the rules read in single
steps reported 2-8 times as many steps as there are via points; docs/math.md section 9,
"Other sampling rates")."""

KINK_Z = 6.0
"""A bend of the mean acceleration must exceed this many noise levels to make a step
critical (:func:`kink_steps`).  The sampling noise of the demonstrated mean is Gaussian,
so alone it exceeds 6 robust standard deviations with probability 2e-9 per step in one
direction, and far less as a root mean square over several.  Measured on the suite's 14
tasks and 30 generated ones outside it (10 seeds each, 440 sets per count of 5, 10, 20
and 50 demonstrations): 4-8 bends off a via point per count at 5 noise levels, 0-2 at 6,
all one step before a via point, presumably where the velocities' noise is above its
global level (the demonstrator corrects its position there); with the positions alone,
none at 5 (docs/math.md section 9)."""

KINK_ROUNDOFF = 1e-9
"""The smallest bend :func:`kink_steps` resolves, relative to the largest coordinate of
the mean path: exact statistics have no sampling noise, and the rounding error of a
fourth difference is at most 1.1e-12 of the path there (measured on the suite's 14 tasks;
the basis mixes the coordinates, so the floor is one for all directions)."""

SUPPORT_Z = 1.0
"""The funnel depth, in noise levels, that puts a step on the covariance support
(:func:`covariance_support`).  Lower than :data:`CRITICAL_Z`: a via point left off the
support keeps almost no state cost, while a spurious step costs only a little of the
noise bias there.  On the suite, with task and positions matching, 38 of 152 cells are
worse than with every step matched at 2.5 noise levels, and 17 at 1.0 (docs/math.md
section 5)."""

SUPPORT_SHOULDER = (0.1, 0.1)
"""The weights of the covariance match on the steps just beyond the support's margin,
nearest first (:func:`covariance_support`).  A strong via point two or three steps from
another often makes no funnel of its own (the spread stays on the neighbour's plateau);
with 1e-3 there it stays uncontrolled (gen-08 of the suite, 20 demonstrations: 63.5%
gap, 2.6% with the shoulder; docs/math.md section 5)."""

SUPPORT_MARGIN_Z = 2.0
"""How far above a funnel's spread a margin step's spread must lie for the margin there
to be dropped, in standard deviations of the spread's sampling noise
(:func:`spread_sampling_sd`; :func:`covariance_support`).  The margin insures against a
funnel that sampling noise moved a step off its via point.  Where the neighbour's spread
lies this far above the funnel's minimum, the noise did not move the minimum away from
it, and matching that neighbour's spread only costs the soft policy's noise bias there;
the step keeps the shoulder's weight instead.  Measured on the suite and on generated
tasks outside it (docs/math.md section 5)."""

SUPPORT_SHOULDER_Z = 5.0
"""The same test for the shoulder's steps beside a funnel, in the same unit: a shoulder
step whose spread lies more than this many sampling standard deviations above the
funnel's gets ``off_support_weight`` (:func:`covariance_support`).  The shoulder insures
against rarer misses that cost more than the margin's (a strong via point on a
neighbour's plateau, a funnel found three steps off its via point), hence the larger
threshold: at 2 and 3 it dropped such via points on generated tasks (up to 64 points in
a worst seed), at 5 no task- or positions-matching cell of the suite or of 30 fresh
generated tasks got worse (docs/math.md section 5)."""

MEAN_MATCH_FLOOR = 0.1
"""The least weight of a step's mean match (``irl_msd.SplitMsd``, with task and positions
matching): each step's mean counts with the larger of this and its covariance weight
(docs/math.md section 5).  Matched in full everywhere, the sampled mean path makes the
learned controller track its noise between via points (on the suite 45 of 152 cells
better at 0.1, 4 worse); not at all, a via point the support misses loses its only pull
(gen-104 outside the suite, 20 demonstrations, positions matching: worst seed 142% at 1,
127% at 0.1, 119% at 0.03, 169% at 0.01, 3938% at the off-support weight)."""

GOAL_READ_WEIGHT = min(SUPPORT_SHOULDER)
"""Goals are read at the steps whose covariance weight is at least this: the support and
its shoulder.  Below it (``off_support_weight``) a goal would be the mean-tracking term
amplified by ``1 / off_support_weight``; on the shoulder by at most 10x, and a via point
whose funnel lies two or three steps away (gen-08's pair at 66 and 68) is read there.  On
the suite, every via point has a goal from 10 demonstrations on, against 5-9 of 140
solves per cell without one when only the support was read, and the largest goal grows
from 11.8x to 14.5x the largest true goal (docs/math.md section 5)."""

CRITICAL_RUN = 4
"""The longest run of adjacent steps one funnel may hold flat (adjacent via points)."""

FUNNEL_WALL = 4
"""A funnel's left wall is the highest spread within this many steps before its run
(:func:`funnel_runs`), not the step before alone: the demonstrator narrows its spread
over several steps before a via point (by 0.1-0.5 of the log variance per step on the
exact statistics of generated tasks outside the suite) and widens it within one step
after, so a single step's descent is often within the noise where the descent over four
is not.  Measured against 1 (the step before, the rule until the second session of
2026-12-25) in docs/math.md
section 9: recall up at every number of demonstrations, precision within 3 points."""

NOISE_WINDOW = 10
"""At a faster rate than :data:`READING_INTERVAL` (``stride = k > 1``) a funnel is measured
against the noise level of its own neighbourhood, this many reading intervals either side
(1 s), where that is larger than the global level (:func:`spread_noise_levels`).  The
sampling noise of the spread is far from stationary over a long task: early on and near
via points, where the spread is small and mostly fresh noise, its second differences at
lag ``k`` vary up to 600x more than on a long stretch after the last via point, where the
spread is the slow sum of the past (gen-109 and gen-116 at 100 Hz, 10 sets of 20
demonstrations against the exact statistics), and the global level, which those long
stretches dominate, let the wiggles of the first second pass as funnels.  Measured at 100
Hz with 20 demonstrations (docs/math.md section 9, "The noise of a funnel's
neighbourhood"): precision 0.880 -> 0.984 on the suite resampled, 0.730 -> 0.969 and 0.693
-> 0.963 on two sets of generated tasks outside it, recall within a point (with
:data:`RIGHT_WALL`); 5 intervals are more precise and less complete, 20 the reverse.  At
one step per interval the global level is kept: a window there cost recall at 10 Hz
(0.956 -> 0.935 on the suite, 0.894 -> 0.852 outside it)."""

RIGHT_WALL = 3
"""At ``stride = k > 1`` a funnel's right wall is the highest spread within this many
reading intervals after its run (``k`` steps per interval; at ``k = 1`` the step after
alone).  At 100 Hz the demonstrator widens the spread over more than one interval after a
via point (gen-109, exact statistics: by 0.3 of the log variance in the first 0.1 s, 0.9
in 0.2 s), so against the neighbourhood's noise level (:data:`NOISE_WINDOW`) a
one-interval wall loses via points: recall at 20 demonstrations 0.906, 0.926 and 0.825,
0.854 on the suite and on generated tasks at 100 Hz with 1 and 3 intervals, 0.959, 0.982
and 0.889, 0.915 at 20 Hz, for 1-2 points of precision (docs/math.md section 9)."""

RUN_BEND_Z = 3.0
"""A reported flat funnel run (:func:`reported_funnel_steps`) names its last step, and its
other steps only where the mean path bends by more than this many noise levels
(:func:`kink_levels`).  A single via point's funnel often has a flat bottom of two steps
with the via point last (the spread widens fast after a via point; the step before it
already holds nearly as small a spread: all 13 such runs at 20 demonstrations on the
suite), while adjacent via points each bend the path (10-42 noise levels on the suite's
pairs).  Two weak signals together, so a lower threshold than :data:`KINK_Z`; 2 and 4
lie within 0.04 of it in precision and recall (README, "Evaluation suite")."""

BEND_REACH = 3
"""A reported funnel's last step that does not bend the mean path by :data:`RUN_BEND_Z`
itself is not reported when a bend (:data:`KINK_Z`) lies within this many steps after it
(:func:`reported_funnel_steps`).  Close via points hold the spread low over several steps
before the last of them, and from samples the spread's minimum often falls on an early
step of that stretch, while the bends locate each of them at its own step (10-42 noise
levels on the suite's pairs): a funnel that ends 1-3 steps before a bend and does not
bend itself is those via points seen early.  Measured on the suite and on 160 generated
tasks outside it (docs/math.md section 9, "A funnel just before a bend"): precision up
at every number of demonstrations, the same via points found in every set; 4 steps also
drop via points.  The step right after the funnel is the via point itself when it bends
by :data:`RUN_BEND_Z`: reported instead (:func:`reported_funnel_steps`'s ``next_z``)."""


def reading_stride(dt: float | None) -> int:
    """
    Return the steps per reading interval: ``round(READING_INTERVAL / dt)``, at least 1.

    1 at 10 Hz and slower (the rules as measured), 2 at 20 Hz, 10 at 100 Hz.

    :param dt: seconds per step, or ``None`` (unknown: one step per interval).
    """
    if dt is None:
        return 1
    return max(1, round(READING_INTERVAL / float(dt)))


def _row_space_basis(projection: FloatArray) -> FloatArray:
    """Return an orthonormal basis ``(r, N_a)`` of the row space of ``P`` (``r = rank P >= 1``)."""
    _, values, rows = np.linalg.svd(projection, full_matrices=False)
    rank = max(int(np.sum(values > 1e-10 * max(values.max(initial=0.0), 1e-300))), 1)
    return rows[:rank]


def spread_profile(cov: FloatArray, projection: FloatArray) -> FloatArray:
    """
    ``v_t``: the log geometric-mean variance of the task-space positions, shape ``(T,)``.

    ``v_t = log|B Sigma_x,t B'| / r`` with ``B`` an orthonormal basis ``(r, N_a)`` of the row
    space of ``P`` (so a rank-deficient projection counts each direction once).

    :param cov: state covariances ``(T, n, n)`` (or joint positions ``(T, N_a, N_a)``).
    """
    joints = projection.shape[1]
    basis = _row_space_basis(projection)
    rank = basis.shape[0]
    task_cov = basis @ np.asarray(cov)[:, :joints, :joints] @ basis.T
    sign, logdet = np.linalg.slogdet(task_cov)
    logdet = np.where(sign > 0, logdet, -np.inf)
    return logdet / rank


def spread_sampling_sd(samples: int | None) -> float:
    """
    Return the standard deviation of the sampling noise of ``v_t`` (:func:`spread_profile`).

    The log of a sample variance of ``N`` Gaussian draws has variance ``2 / (N - 1)``
    (asymptotically; the chi-square law), per direction.  ``v_t`` averages ``r`` such
    logs, which would lower it by up to ``sqrt(r)`` if they were independent; the value
    returned is the single direction's, the larger.  0 for statistics without sampling
    noise (``samples = None``), infinite for a single demonstration.

    :param samples: ``N``, the number of demonstrations, or ``None``.
    """
    if samples is None:
        return 0.0
    if samples < 2:
        return math.inf
    return math.sqrt(2.0 / (samples - 1))


def spread_noise_levels(profile: FloatArray, stride: int = 1,
                        window: int = NOISE_WINDOW) -> FloatArray:
    """
    Return the noise level of the spread ``v`` (:func:`spread_profile`) at each step, ``(T,)``.

    The robust spread (1.4826 MAD) of the second differences at lag ``k = stride``,
    ``v_{t+k} - 2 v_t + v_{t-k}``, over steps 2..T (step 1's spread is the initial state's),
    which sampling noise dominates and the few via points do not move; at ``k > 1`` and
    ``window > 0`` the larger of that and the level of each step's neighbourhood
    (:data:`NOISE_WINDOW`): each second difference's deviation from the median of those
    within ``window k`` steps of it, and the median of those deviations within ``window k``
    steps of the step (windows mirrored at the ends, so that they hold the first or last
    second differences, not copies of one; steps whose second difference cannot be formed
    take the nearest one's level).  Floored at
    ``1e-12`` of the spread's largest magnitude (at least 1).  Needs ``T >= 2 k + 2`` and a
    finite ``v`` from step 2 on (what :func:`funnel_runs` checks).
    """
    v = np.asarray(profile, dtype=np.float64)
    T = v.size
    k = max(int(stride), 1)
    second = v[1 + 2 * k:] - 2.0 * v[1 + k:T - k] + v[1:T - 2 * k]
    floor = 1e-12 * max(float(np.abs(v[1:]).max()), 1.0)
    level = max(1.4826 * float(np.median(np.abs(second - np.median(second)))), floor)
    levels = np.full(T, level)
    if k > 1 and window > 0:
        size = 2 * int(window) * k + 1
        centred = np.abs(second - median_filter(second, size=size, mode='reflect'))
        local = 1.4826 * median_filter(centred, size=size, mode='reflect')
        # second[j] is centred on the 0-based step 1 + k + j
        local = np.concatenate([np.full(1 + k, local[0]), local, np.full(k, local[-1])])
        levels = np.maximum(levels, local)
    return levels


def funnel_runs(profile: FloatArray, *, z: float = CRITICAL_Z,
                longest: int = CRITICAL_RUN, flat_z: float | None = None,
                wall: int = FUNNEL_WALL, stride: int = 1,
                noise_window: int = NOISE_WINDOW, right_wall: int = RIGHT_WALL
                ) -> tuple[tuple[int, ...], ...]:
    """
    Return the runs of 1-based steps where the task-space spread has a significant funnel.

    A via point is where the demonstrator narrows the spread of its task-space positions
    and lets it widen again right after, so the spread ``v_t`` (:func:`spread_profile`) has
    a local minimum over time there; between via points it only grows or only shrinks.
    Adjacent via points hold the spread flat over their run of steps instead.  A run of
    ``L <= longest`` steps ``t .. t+L-1`` (``L = 1``: a single step) is critical when it is
    flat (its values lie within ``z`` noise levels of each other, ``L > 1``), lies below
    both outer neighbours, and its last step lies more than ``z`` noise levels below the
    right neighbour and its first step more than ``z`` below the highest of the ``wall``
    steps before the run (:data:`FUNNEL_WALL`; 1: the left neighbour alone, the rule
    until the second session of 2026-12-25).  The noise level is estimated from the data
    (:func:`spread_noise_levels`): the robust spread (1.4826 MAD) of the second differences
    of ``v`` over all steps, which sampling noise dominates and the few via points do not
    move.  The last step has no
    right neighbour; the left wall alone decides there.  Steps 1 and 2 are never
    critical: no action reaches the positions there, and a left wall starts at step 2
    (step 1's spread is the initial state's).  Measured precision and recall per
    number of demonstrations, on the suite's and on unseen generated tasks: README,
    "Evaluation suite" (``benchmarks/critical_step_misses.py``).

    ``flat_z`` (default ``z``) is the flatness tolerance of a run alone, in noise levels:
    a larger one finds more adjacent via points and marks more neighbours of single ones,
    a smaller one the reverse (measured in the README; no value beats ``z`` on both).

    ``stride`` (:func:`reading_stride`; 1: the rule above) reads a faster-sampled profile
    in reading intervals of ``k = stride`` steps: the noise level from second differences
    at lag ``k`` (the spread's sampling noise is smooth over adjacent steps, so at lag 1
    it is underestimated as the rate grows), and where larger the level of the run's first
    step's neighbourhood, ``noise_window`` intervals either side (:data:`NOISE_WINDOW`; 0:
    the global level alone, the rule of the sixth session of 2026-12-25), the left wall over
    ``wall k`` steps, the right wall the highest of the ``right_wall k`` steps after the run
    (:data:`RIGHT_WALL`; 1: one interval, the sixth session's rule), a run below every step
    within ``k // 2`` either side (half an interval: slow wiggles of the sampled spread are
    local minima over a step or two), and no run before step ``2 k + 1`` (the first two
    intervals, as steps 1 and 2 at ``k = 1``).  ``noise_window`` and ``right_wall`` are not
    read at ``k = 1``.

    :return: the runs in order of their first step, each the tuple of its steps.
    """
    v = np.asarray(profile, dtype=np.float64)
    T = v.size
    if T < 4 or not np.all(np.isfinite(v[1:])):
        return ()
    k = max(int(stride), 1)
    if T < 2 * k + 2:
        return ()
    # Python floats, as the loop visits up to 4 T short runs (numpy scalars cost 10x more)
    levels = spread_noise_levels(v, k, noise_window).tolist()
    z_flat = z if flat_z is None else flat_z
    # padded so that below[i] is v at 1-based step i, +inf past the last step
    values = v.tolist()
    reach = max(int(right_wall), 1) * k if k > 1 else 1
    below = [math.inf] + values + [math.inf] * (longest + reach)
    wall = max(int(wall), 1) * k
    half = max(k // 2, 1)
    if k > 1:
        # below[j:j + reach] and below[j:j + half] for every j, computed once (per-step
        # slices in the loop cost more than the rest of the rule at 100 Hz)
        padded = np.array(below)
        windows = np.lib.stride_tricks.sliding_window_view
        highest = windows(padded, reach).max(axis=1).tolist()
        lowest = windows(padded, half).min(axis=1).tolist()
    runs = []
    for t in range(2 * k, T):      # 0-based index of the run's first step, t + 1 >= 2 k + 1
        threshold, flat = z * levels[t], z_flat * levels[t]
        top = bottom = values[t]
        # the highest of the `wall` steps before the run, from step 2 (index 1) on
        left = max(values[max(t - wall, 1):t])
        for length in range(1, min(longest, T - t) + 1):
            last = values[t + length - 1]
            top, bottom = max(top, last), min(bottom, last)
            if length > 1 and top - bottom >= flat:
                break              # not flat: no longer run starting here is either
            prev, after = below[t], below[t + length + 1]
            right = after
            if k > 1:
                right = highest[t + length + 1]
                prev = lowest[t - half + 1]
                after = lowest[t + length + 1]
            if left - values[t] > threshold and right - last > threshold and \
                    min(prev, after) > top:
                # a gradual descent makes a funnel's last step a run of its own, inside the
                # flat run found from the step before: the same funnel, counted once
                if not (runs and t + length <= runs[-1][-1]):
                    runs.append(tuple(range(t + 1, t + length + 1)))
                break
    return tuple(runs)


def _run_steps(runs) -> tuple[int, ...]:
    """Return every step of ``runs`` (:func:`funnel_runs`), in order."""
    return tuple(sorted({step for run in runs for step in run}))


def _steps_above(levels: FloatArray, z: float) -> tuple[int, ...]:
    """Return the 1-based steps whose :func:`kink_levels` exceed ``z``."""
    return tuple(int(s) for s in np.flatnonzero(levels > z))


def funnel_steps(profile: FloatArray, *, z: float = CRITICAL_Z,
                 longest: int = CRITICAL_RUN, flat_z: float | None = None,
                 wall: int = FUNNEL_WALL, stride: int = 1,
                 noise_window: int = NOISE_WINDOW, right_wall: int = RIGHT_WALL
                 ) -> tuple[int, ...]:
    """
    1-based steps where the demonstrated task-space spread has a significant funnel.

    Every step of every run :func:`funnel_runs` finds (same arguments): what the covariance
    support takes, where a miss costs more than a false alarm.
    """
    return _run_steps(funnel_runs(profile, z=z, longest=longest, flat_z=flat_z, wall=wall,
                                  stride=stride, noise_window=noise_window,
                                  right_wall=right_wall))


def reported_funnel_steps(runs, levels: FloatArray, *, z: float = RUN_BEND_Z,
                          reach: int = BEND_REACH, kink_z: float = KINK_Z,
                          next_z: float = RUN_BEND_Z, stride: int = 1) -> tuple[int, ...]:
    """
    Return the steps of funnel runs that :func:`critical_steps` reports.

    Each run's steps where the mean path bends by more than ``z`` noise levels
    (:data:`RUN_BEND_Z`), the step right after the run where the path bends by more than
    ``next_z`` (:data:`RUN_BEND_Z`; ``inf``: never), and the run's last step unless it
    does not bend by ``z`` itself and that next step bends or a bend of more than
    ``kink_z`` (:data:`KINK_Z`, a step :func:`kink_steps` reports) lies within ``reach``
    steps after it (:data:`BEND_REACH`; 0: never).  The demonstrator widens its spread
    at once after a via point but narrows it gradually before, so from samples a
    funnel's minimum falls a step early far more often than a step late; where the path
    bends at the step after, that step is the via point (docs/math.md section 9, "A
    funnel a step early").  With ``stride = k`` (:func:`reading_stride`) "the step after"
    is any of the ``k`` steps after the run, and ``reach`` counts intervals of ``k`` steps.

    :param runs: :func:`funnel_runs`; :param levels: :func:`kink_levels`, ``(T + 1,)``.
    """
    k = max(int(stride), 1)
    found = set()
    for run in runs:
        found.update(step for step in run if levels[step] > z)
        last = run[-1]
        following = last + 1
        # levels[i] is step i's: the steps last + 1 .. last + k that bend
        next_bends = [step for step in range(following, min(following + k, len(levels)))
                      if levels[step] > next_z]
        found.update(next_bends)
        if levels[last] > z:
            continue               # reported above, as a bending step
        # the steps last + 1 .. last + reach k
        if not (next_bends or
                np.any(levels[following:following + max(int(reach), 0) * k] > kink_z)):
            found.add(last)
    return tuple(sorted(found))


def bending_funnel_steps(runs, levels: FloatArray, *, z: float = RUN_BEND_Z
                         ) -> tuple[int, ...]:
    """
    Return the steps of ``runs`` where the mean path bends by more than ``z`` noise levels.

    Two weak signals together: :func:`critical_steps` reports these steps of the shallower
    funnels the covariance support takes (:data:`SUPPORT_Z`), where neither the funnel
    (:data:`CRITICAL_Z`) nor the bend (:data:`KINK_Z`) alone would be (the reasoning of
    :data:`RUN_BEND_Z`, and its threshold).  Measured in docs/math.md section 9 ("A
    shallow funnel that bends").

    :param runs: :func:`funnel_runs` (at :data:`SUPPORT_Z`); :param levels:
        :func:`kink_levels`, ``(T + 1,)``.
    """
    return tuple(step for step in _run_steps(runs) if levels[step] > z)


def kink_steps(mean: FloatArray, projection: FloatArray, *, z: float = KINK_Z
               ) -> tuple[int, ...]:
    """
    1-based steps where the demonstrated mean acceleration bends: via points.

    The steps whose :func:`kink_levels` exceed ``z`` noise levels.
    """
    return _steps_above(kink_levels(mean, projection), z)


def kink_levels(mean: FloatArray, projection: FloatArray) -> FloatArray:
    """
    How much the demonstrated mean acceleration bends at each step, in noise levels.

    The expert's mean path is the deterministic optimum of its reward (certainty
    equivalence), and with costs only at via points the double integrator's optimal
    acceleration ``a_t = -R^{-1} B' lambda_{t+1}`` is linear in time between them: there the
    costate's position part is constant and its velocity part changes linearly.  A via
    point at step ``s`` makes the position part jump, so the acceleration's slope changes
    at ``a_{s-1}``, and the fourth difference of the task-space mean path ``y_t = B mu_t``
    (``B`` an orthonormal basis of the row space of ``P``),

        kappa_s = y_{s-2} - 4 y_{s-1} + 6 y_s - 4 y_{s+1} + y_{s+2}
                = dt^2 (a_{s-2} - 2 a_{s-1} + a_s),

    is zero at every other step (docs/math.md section 9).  With the mean velocities
    ``u_t = B nu_t`` given too, their third difference
    ``u_{s+1} - 3 u_s + 3 u_{s-1} - u_{s-2} = kappa_s / dt`` in exact means joins as further
    directions: it carries the same bend without the positions' own noise.  The noise level
    of each direction is the robust spread (1.4826 MAD) of its series over all steps,
    which the few via points do not move, with :data:`KINK_ROUNDOFF` as its floor; a step
    is a bend when the root mean square over the directions of its values (medians
    removed) in noise levels exceeds ``z`` (:func:`kink_steps`).  Read at steps 3 to
    ``T - 2``: ``kappa`` needs two steps either side.

    Unlike :func:`funnel_steps` this sees each of several adjacent via points (each bends
    the path at its own step) and, on exact statistics, a weak via point on a strong
    neighbour's slope; it cannot see one in the last two steps, which the funnel rule
    reads.

    :param mean: the demonstrated means, states ``(T, 2 N_a)`` (positions, velocities) or
        joint positions ``(T, N_a)``; :param projection: ``P``, ``(d, N_a)``.
    :return: the level at each 1-based step, ``(T + 1,)`` (index 0 unused); 0 where it
        cannot be read (the first and last two steps, fewer than 5 steps, non-finite means).
    """
    joints = projection.shape[1]
    mean = np.asarray(mean, dtype=np.float64)
    full = np.zeros(mean.shape[0] + 1)
    basis = _row_space_basis(projection)
    if mean.shape[0] < 5 or not np.all(np.isfinite(mean)):
        return full
    y = mean[:, :joints] @ basis.T
    series = [(y[:-4] - 4.0 * y[1:-3] + 6.0 * y[2:-2] - 4.0 * y[3:-1] + y[4:], y)]
    if mean.shape[1] >= 2 * joints:
        u = mean[:, joints:2 * joints] @ basis.T
        series.append(((u[3:] - 3.0 * u[2:-1] + 3.0 * u[1:-2] - u[:-3])[:-1], u))
    levels = []
    for values, source in series:
        centred = values - np.median(values, axis=0)
        noise = 1.4826 * np.median(np.abs(centred), axis=0)
        levels.append(centred / np.maximum(
            noise, KINK_ROUNDOFF * float(np.abs(source).max()) + 1e-300))
    # kappa's first entry is step 3 (1-based)
    full[3:3 + levels[0].shape[0]] = np.sqrt(np.mean(np.hstack(levels) ** 2, axis=1))
    return full


@dataclass(frozen=True)
class DemonstratedShape:
    """
    The spread and the bends of demonstrations, which both step rules read.

    A solve's covariance support (:func:`covariance_support`) and the critical steps
    reported after it (:func:`critical_steps`) read the same spread profile and bends of
    the same demonstrations; computed once (:func:`demonstrated_shape`), they are handed
    from the solve to the goals (about 0.5 ms per update on the built-in task).  Each reader
    uses them only for the arrays they were computed from (:meth:`fits`).
    """

    mean: FloatArray
    cov: FloatArray
    projection: FloatArray
    profile: FloatArray
    """:func:`spread_profile` of ``cov``, ``(T,)``."""
    levels: FloatArray
    """:func:`kink_levels` of ``mean``, ``(T + 1,)``."""
    runs: tuple[tuple[int, ...], ...]
    """:func:`funnel_runs` of ``profile`` at :data:`CRITICAL_Z`."""
    support_runs: tuple[tuple[int, ...], ...]
    """:func:`funnel_runs` of ``profile`` at :data:`SUPPORT_Z`: the covariance support's."""
    stride: int = 1
    """The steps per reading interval both rules read in (:func:`reading_stride`)."""

    @property
    def bends(self) -> tuple[int, ...]:
        """:func:`kink_steps` of ``mean``: the steps whose level exceeds :data:`KINK_Z`."""
        return _steps_above(self.levels, KINK_Z)

    @property
    def funnels(self) -> tuple[int, ...]:
        """:func:`funnel_steps` at :data:`CRITICAL_Z`: every step of :attr:`runs`."""
        return _run_steps(self.runs)

    @property
    def support_funnels(self) -> tuple[int, ...]:
        """:func:`funnel_steps` at :data:`SUPPORT_Z`: every step of :attr:`support_runs`."""
        return _run_steps(self.support_runs)

    def fits(self, mean: FloatArray, cov: FloatArray, projection: FloatArray) -> bool:
        """Tell whether this was computed from these arrays (the same or equal ones)."""
        return all(mine is theirs or (np.shape(mine) == np.shape(theirs) and
                                      np.array_equal(mine, theirs))
                   for mine, theirs in ((self.mean, mean), (self.cov, cov),
                                        (self.projection, projection)))


def demonstrated_shape(mean: FloatArray, cov: FloatArray, projection: FloatArray, *,
                       stride: int = 1) -> DemonstratedShape:
    """
    Return the spread profile of ``cov``, its funnels and the bends of ``mean``, once.

    :param stride: steps per reading interval (:func:`reading_stride` of the task's ``dt``).
    """
    profile = spread_profile(cov, projection)
    return DemonstratedShape(mean, cov, projection, profile, kink_levels(mean, projection),
                             funnel_runs(profile, stride=stride),
                             funnel_runs(profile, z=SUPPORT_Z, stride=stride),
                             max(int(stride), 1))


def _shape_of(mean, cov, projection, shape: DemonstratedShape | None,
              stride: int) -> DemonstratedShape:
    if shape is not None and shape.fits(mean, cov, projection) and \
            shape.stride == max(int(stride), 1):
        return shape
    return demonstrated_shape(mean, cov, projection, stride=stride)


def critical_steps(mean: FloatArray, cov: FloatArray, projection: FloatArray, *,
                   stride: int = 1, shape: DemonstratedShape | None = None
                   ) -> tuple[int, ...]:
    """
    1-based critical steps of demonstrations: funnels of the spread or bends of the mean.

    The union of :func:`reported_funnel_steps` of the funnel runs in the spread of ``cov``
    (each run's last step unless a bend follows within :data:`BEND_REACH` steps, its steps
    and the step after it where the path bends by :data:`RUN_BEND_Z`, the step after in
    place of the last), :func:`kink_steps` on ``mean``, and
    :func:`bending_funnel_steps` of the shallower funnels at :data:`SUPPORT_Z`.  Each sees
    via points the other misses: the funnel rule the last steps, and the kink rule
    adjacent via points whose joint funnel sampling noise breaks up.  With ``stride > 1``
    (a task sampled faster than :data:`READING_INTERVAL`) the steps found are then merged
    to one per half interval (:func:`merge_close_steps`).  Their measured precision and
    recall: README, "Evaluation suite" (``benchmarks/critical_step_misses.py``, with
    ``--dt`` at other rates).

    :param mean: demonstrated means ``(T, 2 N_a)`` (the velocities sharpen the bends) or
        ``(T, N_a)``; :param cov: their covariances ``(T, n, n)`` or ``(T, N_a, N_a)``;
        :param projection: ``P``, ``(d, N_a)``.
    :param stride: steps per reading interval, :func:`reading_stride` of the task's ``dt``.
    :param shape: the spread and bends already computed from these arrays at this stride
        (a solve's, ``SolverResult.extras['demonstrated_shape']``); computed here when
        ``None`` or computed from other arrays.
    """
    shape = _shape_of(mean, cov, projection, shape, stride)
    found = set(reported_funnel_steps(shape.runs, shape.levels, stride=shape.stride))
    found.update(shape.bends)
    found.update(bending_funnel_steps(shape.support_runs, shape.levels))
    return merge_close_steps(found, shape)


def merge_close_steps(found, shape: DemonstratedShape) -> tuple[int, ...]:
    """
    Return ``found`` with the steps within half a reading interval of each other merged.

    At ``stride = k > 1`` the rules resolve events half an interval (``k // 2`` steps)
    apart, as they resolve adjacent steps at ``k = 1``: the bends read in single steps
    (their fourth differences at lag ``k`` blur adjacent via points together, so the
    bends keep lag 1) fire a step or two before a via point, where the demonstrator's
    correction is largest, and a funnel's flat bottom holds several low steps.  Sorted,
    each group of steps within ``k // 2`` of its first is one event, reported at the step
    of least spread among the funnel runs' steps in its span (the spread widens at once
    after a via point, so its minimum locates the via point best; the strongest bend
    instead was worse, docs/math.md section 9), or at its strongest bend when no funnel
    lies there.  A group of one step is kept as it is.  At ``k < 2`` nothing is merged.

    :param found: 1-based steps; :param shape: the :class:`DemonstratedShape` they came
        from.
    :return: the merged steps, sorted.
    """
    steps = sorted(found)
    half = shape.stride // 2
    if half < 1 or not steps:
        return tuple(steps)
    groups = [[steps[0]]]
    for step in steps[1:]:
        if step - groups[-1][0] <= half:
            groups[-1].append(step)
        else:
            groups.append([step])
    funnel_steps_ = _run_steps(tuple(shape.runs) + tuple(shape.support_runs))
    merged = set()
    for group in groups:
        lows = [s for s in funnel_steps_ if group[0] <= s <= group[-1]]
        if len(group) == 1:
            merged.add(group[0])
        elif lows:
            merged.add(min(lows, key=lambda s: shape.profile[s - 1]))
        else:
            merged.add(max(group, key=lambda s: shape.levels[s]))
    return tuple(sorted(merged))


def covariance_support(cov: FloatArray, projection: FloatArray, margin: int,
                       off_weight: float, *, samples: int | None = None,
                       z: float = SUPPORT_Z, margin_z: float = SUPPORT_MARGIN_Z,
                       shoulder_z: float = SUPPORT_SHOULDER_Z,
                       mean: FloatArray | None = None, stride: int = 1,
                       shape: DemonstratedShape | None = None) -> FloatArray | None:
    """
    Per step, the weight of the covariance match of ``support = 'critical'``, ``(T,)``.

    1 at every step :func:`funnel_steps` finds in the spread of ``cov`` at ``z`` noise
    levels (:data:`SUPPORT_Z`, below the reported steps' :data:`CRITICAL_Z`: here a miss
    costs far more than a false alarm), at every bend :func:`kink_steps` finds in ``mean``
    (when given), at every funnel found at :data:`CRITICAL_Z` (a reported step) with
    none of those within ``margin`` steps, and at the ``margin`` steps either side of them;
    :data:`SUPPORT_SHOULDER` on the next steps either side; ``off_weight`` at every other
    step (never less than ``off_weight``).  The margin is there because a funnel found from
    samples can sit one step off its via point, and matching the wrong step alone leaves
    the right one uncontrolled.  Beside a funnel, a margin step whose spread lies more
    than ``margin_z`` (:data:`SUPPORT_MARGIN_Z`) sampling standard deviations
    (:func:`spread_sampling_sd` of ``samples``) above the funnel's cannot be where the
    noise moved the via point from: it gets the shoulder's weight instead of 1; a
    shoulder step more than ``shoulder_z`` (:data:`SUPPORT_SHOULDER_Z`) of them above it
    gets ``off_weight``.  A bend says nothing about the spread, so a bend's margin and
    shoulder are kept.  ``off_weight`` is small but not zero so that a via point whose
    funnel the rule misses still gets some state cost (docs/math.md section 5).  Steps 1
    and 2 keep weight 1: no action reaches their positions, so their match changes no
    policy (the solver zeroes step 1).

    :param cov: state covariances ``(T, n, n)``; :param projection: ``P``, ``(d, N_a)``.
    :param samples: how many demonstrations ``cov`` was estimated from; ``None``: exact
        statistics (no sampling noise: every margin and shoulder step above its funnel is
        dropped).
    :param mean: the demonstrated means ``(T, n)`` or ``(T, N_a)``, for the bends; ``None``:
        funnels alone.
    :param stride: steps per reading interval (:func:`reading_stride` of the task's ``dt``),
        which the funnels are read in (:func:`funnel_runs`).  The margin and the shoulder
        stay in steps: each matched step costs the soft policy's noise bias there, and at
        100 Hz the funnels read in intervals lie within a step or two of their via points
        (the built-in task at 100 Hz, positions matching: 4.0% from the expert on exact
        statistics with the margin in steps, 6.9% and 8.5% with it over half and a whole
        interval; docs/math.md section 9, "Other sampling rates").
    :param shape: the spread and bends of ``mean`` and ``cov`` (:func:`demonstrated_shape`),
        used when computed from these arrays at this stride; with ``mean = None`` its bends
        are not read.
    :return: the weights, or ``None`` when no step is critical (every step is matched).
    """
    T = np.asarray(cov).shape[0]
    stride = max(int(stride), 1)
    if mean is None:
        profile = spread_profile(cov, projection)
        reported_funnels = funnel_steps(profile, stride=stride)
        funnels = set(funnel_steps(profile, z=z, stride=stride))
    else:
        shape = _shape_of(mean, cov, projection, shape, stride)
        profile, reported_funnels = shape.profile, shape.funnels
        funnels = set(shape.support_funnels if z == SUPPORT_Z else
                      funnel_steps(profile, z=z, stride=stride))
    found = set(funnels)
    if mean is not None:
        # a bend is found at its own threshold: its false alarms are rare at any count
        found.update(shape.bends)
    # funnel_steps is not monotone in z (a run's flatness tolerance shrinks with it: a
    # flat-bottomed funnel found at CRITICAL_Z can break up into steps that are each too
    # shallow at z), so a reported funnel with no support step within the margin joins
    reported = [step for step in reported_funnels
                if not any(abs(step - other) <= margin for other in found)]
    funnels.update(reported)
    found.update(reported)
    if not found:
        return None
    noise = spread_sampling_sd(samples)
    far, far_shoulder = margin_z * noise, shoulder_z * noise
    weights = np.full(T, float(off_weight))
    weights[:2] = 1.0
    shoulder = min(SUPPORT_SHOULDER, default=float(off_weight))
    for step in found:
        centre = step - 1
        weights[centre] = 1.0
        for side in (-1, 1):
            for distance, weight in enumerate((1.0,) * margin + SUPPORT_SHOULDER, 1):
                index = centre + side * distance
                if not 2 <= index < T:
                    break
                # a funnel's profile is finite from step 2 on (funnel_steps checks)
                rise = profile[index] - profile[centre] if step in funnels else -math.inf
                if distance <= margin and rise > far:
                    weight = shoulder
                elif distance > margin and rise > far_shoulder:
                    weight = float(off_weight)
                weights[index] = max(weights[index], weight)
    return weights


def demonstrated_extent(mean: FloatArray, cov: FloatArray) -> float:
    """
    Return the size of the joint-space region the demonstrations visit, in joint units.

    ``|max_t mu_t - min_t mu_t| + max_t sqrt(lambda_max(Sigma_x,t))``: the diagonal of the box
    the demonstrated mean path spans, plus the largest demonstrated standard deviation
    (so that demonstrations that hold still still have an extent).

    :param mean: ``mu_t``, ``(T, N_a)``; :param cov: ``(T, n, n)`` with the joint positions
        first (or ``(T, N_a, N_a)``).
    """
    mean = np.asarray(mean, dtype=np.float64)
    joints = mean.shape[1]
    spread = np.linalg.eigvalsh(symmetrize(np.asarray(cov)[:, :joints, :joints]))[:, -1]
    return float(np.linalg.norm(mean.max(axis=0) - mean.min(axis=0)) +
                 np.sqrt(max(float(spread.max(initial=0.0)), 0.0)))


def extract_goals(S: FloatArray, lin: FloatArray, projection: FloatArray,
                  demonstrated_mean: FloatArray, demonstrated_cov: FloatArray, *,
                  threshold: float = 1e-3, reachable: FloatArray | None = None,
                  reach: float | None = GOAL_REACH, stride: int = 1,
                  shape: DemonstratedShape | None = None) -> Goals:
    """
    Goals and weights of the state reward ``-s'S_t s + s'l_t`` (module docstring).

    :param S: state cost, shape ``(T, n, n)`` with ``n = 2 N_a`` (or ``N_a``).
    :param lin: linear term, shape ``(T, n)``.
    :param projection: ``P_ts``, shape ``(d, N_a)``.
    :param demonstrated_mean: the demonstrated mean states ``(T, 2 N_a)`` or joint positions
        ``mu_t`` ``(T, N_a)``: goals are measured from the positions, and the critical steps
        read the velocities too where they are given.
    :param demonstrated_cov: the demonstrated covariances, ``(T, n, n)`` or ``(T, N_a, N_a)``
        (for the critical steps).
    :param threshold: ``goal_threshold``.
    :param reachable: ``(T,)`` of 0/1: the steps whose weight is read, for example those
        whose joint positions some action reaches
        (:func:`~irl_msd_ros.core.matching.influenced_coordinates`: the weight learned at
        the others only reports sampling noise); the weight at the others is dropped.  All
        steps when ``None``.
    :param reach: :data:`GOAL_REACH`, in extents of the demonstrations
        (:func:`demonstrated_extent`); ``None``: goals may lie anywhere (the thesis' reading,
        which the report reproduces).
    :param stride: steps per reading interval of the critical steps, :func:`reading_stride`
        of the task's ``dt``.
    :param shape: the spread and bends of the demonstrations, when the solve computed them
        (:func:`critical_steps`).
    :return: :class:`Goals`.
    """
    joints = projection.shape[1]
    full_mean = np.asarray(demonstrated_mean)
    mean = full_mean[:, :joints]
    S = symmetrize(S)
    velocity = velocity_solve(S, joints) if S.shape[1] == 2 * joints else None
    W, w = position_terms(S, lin, joints, gain=None if velocity is None else velocity[0])
    if reachable is not None:
        keep = np.asarray(reachable, dtype=np.float64)
        W = W * keep[:, None, None]
        w = w * keep[:, None]
    limit = None if reach is None else reach * demonstrated_extent(mean, demonstrated_cov)
    goals, determined = goals_from_mean(W, w, mean, threshold,
                                        roundoff_floors(S, joints, velocity=velocity),
                                        limit)
    pinv = np.linalg.pinv(projection)
    weights_task = symmetrize(pinv.T @ W @ pinv)
    goals_task = goals @ projection.T
    trace = np.einsum('tii->t', weights_task)
    return Goals(goals, W, goals_task, weights_task, trace, determined,
                 critical_steps(full_mean, demonstrated_cov, projection, stride=stride,
                                shape=shape))
