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
What IRL-MSD and MaxCausalEnt-IRL match: the coordinates ``D s`` and where actions reach them.

``docs/math.md`` section 3: the matched distributions are those of ``D s`` (thesis eq.
4.8 with ``D`` the rows of the identity; here also the task-space positions).  A matched
coordinate that no earlier action can influence (all of step 1, the positions at step 2 of
the double integrator) gets no reward term: its reward would be a constant of the
objective that only reports the sampling noise of the demonstrations.
"""

from irl_msd_ros.core.containers import FloatArray, LinearGaussianDynamics
import numpy as np


def matching_matrix(matching: str, n_state: int,
                    projection: FloatArray | None = None) -> FloatArray:
    """
    Return the matrix ``D`` whose coordinates ``D s`` are matched.

    Thesis eq. 4.8; ``docs/math.md`` section 3.

    ``'full'``: the identity; ``'positions'``: the joint positions; ``'task'``: an
    orthonormal basis of the task-space positions ``y = P x`` (the row space of ``P``, so a
    rank-deficient projection gives fewer rows than ``P``).

    :return: shape ``(k, n_state)`` with orthonormal rows.
    """
    joints = n_state // 2
    if matching == 'full':
        return np.eye(n_state)
    if matching == 'positions':
        return np.eye(n_state)[:joints]
    if matching != 'task':
        raise ValueError(f'matching: {matching!r} is not one of task, positions, full')
    if projection is None:
        raise ValueError("matching 'task' needs the task-space projection")
    projection = np.asarray(projection, dtype=np.float64)
    if projection.ndim != 2 or projection.shape[1] != joints:
        raise ValueError(f'projection: expected shape (d, {joints}), got {projection.shape}')
    _, values, rows = np.linalg.svd(projection, full_matrices=False)
    rank = int(np.sum(values > 1e-10 * max(values.max(initial=0.0), 1e-300)))
    if rank == 0:
        raise ValueError('projection: all zero, nothing to match')
    D = np.zeros((rank, n_state))
    D[:, :joints] = rows[:rank]
    return D


def influenced_coordinates(dynamics: LinearGaussianDynamics, horizon: int,
                           D: FloatArray) -> FloatArray:
    """
    Which matched coordinates ``D s`` an action before step ``t`` can influence, ``(T, k)``.

    Step 1 none; step ``t`` those inside the reachable subspace, the range of
    ``[B, AB, ..., A^{t-2} B]`` (for the double integrator: the velocities at step 2, every
    coordinate from step 3 on).  Entries are 0 or 1.
    """
    A, B = dynamics.A, dynamics.B
    mask = np.zeros((horizon, D.shape[0]))
    basis = np.zeros((A.shape[0], 0))
    for t in range(1, horizon):
        basis = _orthonormal_basis(np.hstack([B, A @ basis]))
        # a unit row of D lies in the reachable subspace iff its projection keeps norm 1
        inside = np.sum((D @ basis) ** 2, axis=1) / np.sum(D ** 2, axis=1)
        mask[t] = inside > 1.0 - 1e-9
        if mask[t].all():
            mask[t:] = 1.0
            break
    return mask


def _orthonormal_basis(vectors: FloatArray) -> FloatArray:
    """Return an orthonormal basis of the columns' span, shape ``(n, rank)``."""
    if vectors.size == 0:
        return vectors
    u, values, _ = np.linalg.svd(vectors, full_matrices=False)
    rank = int(np.sum(values > 1e-10 * max(values.max(), 1e-300)))
    return u[:, :rank]
