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
What one MSD evaluation costs: its counted floating-point operations, and numpy.

:func:`evaluation_flops` counts the operations the compiled kernels of
``irl_msd_ros.core.kernels`` execute, from their loop nests (a multiply-add is 2 flops; a
division, square root or logarithm 1), for the backward pass, the forward pass and the
clipped state terms of one evaluation.  The kernels skip the zeros of the dynamics
and of the matching matrix, so the count takes those matrices, not only their sizes.
The one data-dependent part, the eigendecomposition of a clipped step (Householder
tridiagonalisation and implicit QL, ``kernels._symmetric_eigen``), is counted as ``9 k^3``
(the textbook operation count of that algorithm with eigenvectors; its QL steps depend on
the matrix: the only estimate here) times the number of steps that clipped.

:func:`numpy_evaluation` is the same evaluation written with numpy calls per time step,
as the package did before the kernels: the benchmark times both in one run and checks
that they agree.
"""

import numpy as np


def _cholesky(size: int) -> int:
    # column j: the diagonal takes j multiply-adds and a sqrt, each entry below j
    # multiply-adds and a division
    return sum(2 * j + 1 + (size - 1 - j) * (2 * j + 1) for j in range(size))


def backward_flops(T: int, G: np.ndarray, m: int, D: np.ndarray) -> int:
    """``kernels.riccati`` with the transition ``G`` and the matching matrix ``D`` (k x n)."""
    nh, size = G.shape
    k = D.shape[0]
    n = nh - 1
    g_rows, g_columns = np.nonzero(G)
    d_rows, d_columns = np.nonzero(D)
    # the products with G visit its nonzeros only, and D' S D the nonzeros of D
    state_terms = (2 * k * k * n                                 # S D
                   + 2 * int(np.sum(n - d_columns))              # D' (S D), upper triangle
                   + 2 * k * n)                                  # D' l
    per_step = (2 * nh * g_rows.size                             # W G
                + 2 * int(np.sum(size - g_columns))               # G' (W G), upper triangle
                + (state_terms + n * (n + 1) // 2 + 2 * n if k else 0)   # added to Q
                + _cholesky(m)
                + nh * (m * (m - 1) + 2 * m) * 2          # forward and back substitution
                + 2 * m * nh * nh                         # W = Q_ss - Y'Y, whole rows
                + m                                       # log-determinant
                + sum(2 * (i - j) + 1 for j in range(m) for i in range(j, m))   # L^-1
                + 2 * sum(m - j for i in range(m) for j in range(i, m)))        # inv' inv
    terminal = state_terms if k else 0
    return (T - 1) * per_step + terminal


def forward_flops(T: int, A: np.ndarray, B: np.ndarray) -> int:
    """``kernels.propagate`` with the dynamics ``A`` (n x n) and control matrix ``B`` (n x m)."""
    n, m = B.shape
    sparse = int(np.count_nonzero(A)) + int(np.count_nonzero(B))
    per_step = (2 * m * n * n                      # K S
                + 2 * m * n + 2 * m * n            # tr(K S K'), K mean
                + 2 * sparse                       # the mean: A mean + B (K mean + k)
                + 2 * sparse * n                   # Acl S = A S + B (K S), nonzeros of A, B
                + 2 * m * n * n                    # K H
                + 2 * int(np.count_nonzero(B)) * m   # Sigma_pi B'
                + 2 * sparse * n)                  # S' = A H + B F, whole rows
    return (T - 1) * per_step


def state_terms_flops(T: int, D: np.ndarray, clipped: int) -> int:
    """``kernels.covariance_state_terms`` with ``clipped`` steps eigendecomposed."""
    k, n = D.shape
    tri = k * (k + 1) // 2
    per_step = (2 * int(np.count_nonzero(D)) * n + 2 * n * tri   # D Sigma, D Sigma D'
                + _cholesky(k) + k                   # L_p and log|Sigma_p~|
                + sum(2 * (i - j + 1) for i in range(k) for j in range(i + 1))   # trace
                + k * (k * (k - 1) + k)              # Y = L_p^{-1} L_q
                + 2 * k * tri                        # S^w = (I - Y'Y) / 2
                + _cholesky(k)                       # the "needs no clipping" test
                + 2 * k * k * k + 2 * k * tri)       # S = L_q^-T S^w L_q^-1
    per_clip = 9 * k ** 3 + 2 * k * tri + 3 * k      # dsyevd, rebuild, the clip itself
    return T * per_step + clipped * per_clip


def evaluation_flops(T: int, G: np.ndarray, B: np.ndarray, D: np.ndarray,
                     clipped: int) -> dict:
    """Flops of one split-MSD evaluation, by kernel, and their total."""
    n, m = B.shape
    A = G[:n, m:m + n]
    parts = {'backward': backward_flops(T, G, m, D), 'forward': forward_flops(T, A, B),
             'state_terms': state_terms_flops(T, D, clipped)}
    parts['total'] = sum(parts.values())
    return parts


def anderson_flops(size: int, depth: int) -> int:
    """One Anderson step on a ``size``-vector with ``depth`` differences (and 3 norms)."""
    return (2 * size * depth           # the differences
            + 2 * size * depth * depth  # dR' dR
            + 2 * size * depth          # dR' r
            + 2 * size * depth          # the combination
            + 3 * 2 * size)             # residual norms


def numpy_backward(reward_af, S, lin, D, G, m, alpha):
    """``kernels.riccati`` (soft) with numpy calls per step: ``(solution, policy_cov, W)``."""
    T, size = reward_af.shape[0], reward_af.shape[1]
    nh = size - m
    n = nh - 1
    W = np.empty((T, nh, nh))
    solution = np.zeros((T - 1, m, nh))
    policy_cov = np.zeros((T - 1, m, m))

    def state_block(t):
        block = np.zeros((nh, nh))
        block[:n, :n] = D.T @ S[t] @ D
        linear = D.T @ lin[t]
        block[:n, n] -= 0.5 * linear
        block[n, :n] -= 0.5 * linear
        return block

    W[T - 1] = reward_af[T - 1, m:, m:] + state_block(T - 1)
    for t in range(T - 2, -1, -1):
        Q = reward_af[t] + G.T @ W[t + 1] @ G
        Q[m:, m:] += state_block(t)
        Q = 0.5 * (Q + Q.T)
        L = np.linalg.cholesky(Q[:m, :m])
        Y = np.linalg.solve(L, Q[:m, m:])
        solution[t] = np.linalg.solve(L.T, Y)
        W[t] = Q[m:, m:] - Y.T @ Y
        inv = np.linalg.inv(L)
        policy_cov[t] = 0.5 * alpha * inv.T @ inv
    return solution, policy_cov, W


def numpy_forward(A, B, b, noise, K, k, policy_cov, mean0, cov0):
    """``kernels.propagate`` with numpy calls per step: ``(mean, cov)``."""
    T, n = K.shape[0] + 1, A.shape[0]
    mean, cov = np.empty((T, n)), np.empty((T, n, n))
    mean[0], cov[0] = mean0, 0.5 * (cov0 + cov0.T)
    for t in range(T - 1):
        Acl = A + B @ K[t]
        mean[t + 1] = Acl @ mean[t] + B @ k[t] + b
        cov[t + 1] = Acl @ cov[t] @ Acl.T + B @ policy_cov[t] @ B.T + noise
    return mean, cov


def numpy_state_terms(cov, D, chol_q, inv_chol_q, eps):
    """``kernels.covariance_state_terms`` (smooth clip, all coordinates) with numpy calls."""
    T, k = cov.shape[0], D.shape[0]
    S = np.zeros((T, k, k))
    for t in range(T):
        Lp = np.linalg.cholesky(D @ cov[t] @ D.T)
        Y = np.linalg.solve(Lp, chol_q[t])
        white = 0.5 * (np.eye(k) - Y.T @ Y)
        values, vectors = np.linalg.eigh(white)
        if values[0] < eps:
            values = np.where(values >= eps, values, eps * np.exp(np.minimum(values / eps - 1,
                                                                             0.0)))
            white = (vectors * values) @ vectors.T
        S[t] = inv_chol_q[t].T @ white @ inv_chol_q[t]
    return S
