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

A state reward ``-s'R_t s + s'r_t`` is ``-(s - g_t)'R_t(s - g_t) + const`` with the goal
``g_t = R_t^+ r_t / 2`` (math section 3).  For the task space ``y = P_ts x`` the
velocities are maximised out first (math section 6):
``R^TS = P^+' (R_xx - R_xv R_vv^+ R_vx) P^+`` and ``g^TS = P_ts g_x``.  Just before a
via point the learned reward sits on ``x + dt v`` (it is predictive), so the plain
``R_xx`` block would mislead.

**Critical steps** are decided from the size of the task-space weight,
``w_t = tr(R^TS_t)``, over steps ``2..T`` (step 1 cannot be influenced): step ``t`` is
critical when ``w_t`` is at least ``ratio`` (10) times the median of ``w``, the largest
within ``window`` (2) steps either side, and at least ``prominence`` (2) times its larger
immediate neighbour.  The last test separates a via point (a spike) from the smooth
ramp of weight that IRL-MSD learns at the first few steps, where the demonstrations are
still tighter than a soft policy's own spread.  It is a heuristic: with few samples a
via point can be missed or a spurious step added, so the full per-step goals and
weights are always reported too.
"""

from dataclasses import dataclass

import numpy as np

from irl_msd_ros.core.types import FloatArray, symmetrize


@dataclass(frozen=True)
class Goals:
    """Per-step goals and weights."""

    goals_joint: FloatArray
    """Goal state ``g_t``, shape ``(T, n)`` (velocities included; zero where unmatched)."""
    weights_joint: FloatArray
    """Joint-position weight with velocities maximised out, shape ``(T, N_a, N_a)``."""
    goals_task: FloatArray
    """Task-space goals, shape ``(T, d)``."""
    weights_task: FloatArray
    """Task-space weights, shape ``(T, d, d)``."""
    weight_trace: FloatArray
    """``tr(R^TS_t)``, shape ``(T,)``."""
    critical_steps: tuple[int, ...]
    """1-based steps (module docstring)."""


def position_weights(R: FloatArray, joints: int, *, rcond: float = 1e-12) -> FloatArray:
    """``R_xx - R_xv R_vv^+ R_vx`` per step, shape ``(T, N_a, N_a)``."""
    R = symmetrize(R)
    Rxx = R[:, :joints, :joints]
    if R.shape[1] == joints:
        return Rxx
    Rxv = R[:, :joints, joints:]
    Rvv_pinv = np.linalg.pinv(R[:, joints:, joints:], rcond=rcond, hermitian=True)
    return symmetrize(Rxx - Rxv @ Rvv_pinv @ np.swapaxes(Rxv, 1, 2))


def goals_from_reward(R: FloatArray, r: FloatArray, *, rcond: float = 1e-12) -> FloatArray:
    """``g_t = R_t^+ r_t / 2``, shape ``(T, n)``."""
    return 0.5 * np.einsum('tij,tj->ti',
                           np.linalg.pinv(symmetrize(R), rcond=rcond, hermitian=True), r)


def critical_steps(weight_trace: FloatArray, *, ratio: float = 10.0, window: int = 2,
                   prominence: float = 2.0) -> tuple[int, ...]:
    """1-based steps whose weight stands out (module docstring)."""
    w = np.asarray(weight_trace, dtype=np.float64)
    if w.size < 2:
        return ()
    threshold = ratio * max(float(np.median(w[1:])), 1e-300)
    steps = []
    for i in range(1, w.size):
        lo, hi = max(1, i - window), min(w.size, i + window + 1)
        neighbour = max(w[i - 1] if i > 1 else 0.0, w[i + 1] if i + 1 < w.size else 0.0)
        if w[i] >= threshold and w[i] > 0 and w[i] == w[lo:hi].max() and \
                w[i] >= prominence * neighbour:
            steps.append(i + 1)
    return tuple(steps)


def extract_goals(R: FloatArray, r: FloatArray, projection: FloatArray, *,
                  ratio: float = 10.0, window: int = 2, prominence: float = 2.0) -> Goals:
    """
    Goals and weights of the state reward ``-s'R_t s + s'r_t``.

    :param R: state cost, shape ``(T, n, n)`` with ``n = 2 N_a`` (or ``N_a``).
    :param r: linear term, shape ``(T, n)``.
    :param projection: ``P_ts``, shape ``(d, N_a)``.
    :return: :class:`Goals`.
    """
    joints = projection.shape[1]
    goals = goals_from_reward(R, r)
    weights_joint = position_weights(R, joints)
    pinv = np.linalg.pinv(projection)
    weights_task = symmetrize(pinv.T @ weights_joint @ pinv)
    goals_task = goals[:, :joints] @ projection.T
    trace = np.einsum('tii->t', weights_task)
    return Goals(goals, weights_joint, goals_task, weights_task, trace,
                 critical_steps(trace, ratio=ratio, window=window,
                                prominence=prominence))
