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
Compiled kernels of the sequential LQG recursions (numba, cached on disk).

These are the only loops over time steps in the core.  At the sizes of an arm (``n`` up
to about 30) a step is a few small dense products, so an interpreted loop is bound by
Python call overhead, not arithmetic; compiled, a step costs what its floating-point
operations cost (``benchmarks/bench_core.py`` prints the ratio to the machine's
matrix-multiply rate).  The kernels work on plain float64 arrays with the shapes stated
in each docstring; validation, the dataclasses and the math live in :mod:`lqg` and
:mod:`irl_msd`, which are the public interface.  ``docs/math.md`` section 2 gives the
recursions.

``cache=True`` stores the machine code next to this file (or, where that is not
writable, in numba's per-user cache directory), so only the first process on a machine
compiles; ``irl_msd_ros.core.kernels.warm_up()`` compiles everything eagerly.
"""

import math

import numba
import numpy as np

_JIT = {'cache': True, 'nogil': True}


@numba.njit(**_JIT)
def _cholesky_inplace(a, size):
    """Lower Cholesky factor of ``a[:size, :size]`` in place; False if not positive definite."""
    for j in range(size):
        diagonal = a[j, j]
        for k in range(j):
            diagonal -= a[j, k] * a[j, k]
        if not diagonal > 0.0:
            return False
        root = math.sqrt(diagonal)
        a[j, j] = root
        for i in range(j + 1, size):
            value = a[i, j]
            for k in range(j):
                value -= a[i, k] * a[j, k]
            a[i, j] = value / root
    for j in range(size):
        for i in range(j):
            a[i, j] = 0.0
    return True


@numba.njit(**_JIT)
def _nonzeros_by_row(X):
    """Return the nonzeros of ``X`` row by row, columns ascending: ``(start, column, value)``."""
    rows, columns = X.shape
    start = np.zeros(rows + 1, dtype=np.int64)
    column = np.empty(rows * columns, dtype=np.int64)
    value = np.empty(rows * columns)
    count = 0
    for i in range(rows):
        for j in range(columns):
            if X[i, j] != 0.0:
                column[count] = j
                value[count] = X[i, j]
                count += 1
        start[i + 1] = count
    return start, column, value


@numba.njit(**_JIT)
def _riccati(reward_af, state_cost, linear, D, transition, m, alpha, soft):
    """
    Backward pass in homogeneous, action-first coordinates ``z = [a; s; 1]``.

    Step ``t`` (0-based, ``t < T-1``) uses the reward ``-z' M_t z`` with
    ``M_t = reward_af[t]`` plus the state terms ``-(Ds)' S_t (Ds) + (Ds)' l_t`` on the matched
    coordinates ``Ds``; the last step uses ``reward_af[T-1]`` (action rows zero) likewise.
    ``V_t(s) = -[s;1]' W_t [s;1]``.

    :param reward_af: shape ``(T, m+n+1, m+n+1)``.
    :param state_cost: ``S_t``, shape ``(T, k, k)``; :param linear: ``l_t``, shape ``(T, k)``.
    :param D: the matching matrix, shape ``(k, n)`` (``k = 0``: no state terms).
    :param transition: ``G`` with ``[s'; 1] = G z``, shape ``(n+1, m+n+1)``.
    :param m: action dimension.
    :param alpha: temperature (used only when ``soft``).
    :param soft: also return the soft policy's action covariance ``alpha/2 Q_aa^{-1}``.
    :return: ``(solution, chol_qaa, policy_cov, logdet_qaa, W, bad)`` with ``solution =
        Q_aa^{-1} Q_a[s;1]`` of shape ``(T-1, m, n+1)`` (the gains are its negative), the
        lower Cholesky factors of ``Q_aa`` ``(T-1, m, m)``, ``policy_cov`` ``(T-1, m, m)``,
        ``logdet_qaa`` ``(T-1,)``, ``W`` ``(T, n+1, n+1)`` and ``bad`` = the 0-based step
        where ``Q_aa`` is not positive definite, or -1.
    """
    T = reward_af.shape[0]
    size = reward_af.shape[1]
    nh = size - m
    n = nh - 1
    k = D.shape[0]
    solution = np.zeros((T - 1, m, nh))
    chol = np.zeros((T - 1, m, m))
    policy_cov = np.zeros((T - 1, m, m))
    logdet = np.zeros(T - 1)
    W = np.empty((T, nh, nh))
    Q = np.empty((size, size))
    WG = np.empty((nh, size))
    GW = np.empty((size, nh))
    L = np.empty((m, m))
    Linv = np.empty((m, m))
    Y = np.empty((m, nh))
    SD = np.empty((k, n))
    extra = np.zeros((n, n))
    extra_linear = np.zeros(n)
    # The products with G visit only its nonzeros (a double integrator's G is about 90%
    # zeros), and the dense products run their innermost loop along whole rows, so they
    # vectorise.  Each entry still sums the same nonzero terms in the same order as the
    # textbook loop (a skipped term is an exact zero), so the results are the same numbers.
    column_start, column_row, column_value = _nonzeros_by_row(transition.T)
    # terminal value: the state block of the last reward (no action at step T)
    for i in range(nh):
        for j in range(nh):
            W[T - 1, i, j] = reward_af[T - 1, m + i, m + j]
    if k:
        _state_terms(D, state_cost[T - 1], linear[T - 1], SD, extra, extra_linear)
        for i in range(n):
            for j in range(n):
                W[T - 1, i, j] += extra[i, j]
            W[T - 1, i, n] -= 0.5 * extra_linear[i]
            W[T - 1, n, i] -= 0.5 * extra_linear[i]
    for t in range(T - 2, -1, -1):
        Wn = W[t + 1]
        # W G over the nonzeros of each column j of G, computed as the rows of G' W (W is
        # exactly symmetric, so GW[j, i] sums the same products as (W G)[i, j], in the
        # same order) so that the innermost loop runs along whole rows, then transposed
        for j in range(size):
            target = GW[j]
            for i in range(nh):
                target[i] = 0.0
            for p in range(column_start[j], column_start[j + 1]):
                weight = column_value[p]
                source = Wn[column_row[p]]
                for i in range(nh):
                    target[i] += source[i] * weight
        for i in range(nh):
            for j in range(size):
                WG[i, j] = GW[j, i]
        # Q = M_t + G' (W G), upper triangle: Q[i, j] = M[i, j] + sum_c G[c, i] WG[c, j]
        Mt = reward_af[t]
        for i in range(size):
            for j in range(i, size):
                Q[i, j] = Mt[i, j]
            for p in range(column_start[i], column_start[i + 1]):
                weight = column_value[p]
                row = WG[column_row[p]]
                for j in range(i, size):
                    Q[i, j] += weight * row[j]
        if k:
            _state_terms(D, state_cost[t], linear[t], SD, extra, extra_linear)
            for i in range(n):
                for j in range(i, n):
                    Q[m + i, m + j] += extra[i, j]
                Q[m + i, size - 1] -= 0.5 * extra_linear[i]
        for i in range(size):
            for j in range(i):
                Q[i, j] = Q[j, i]
        for i in range(m):
            for j in range(m):
                L[i, j] = Q[i, j]
        if not _cholesky_inplace(L, m):
            return solution, chol, policy_cov, logdet, W, t
        # Y = L^{-1} Q_a[s;1], then solution = L^{-T} Y: substitution row by row, all
        # right-hand sides at once
        for i in range(m):
            for j in range(nh):
                Y[i, j] = Q[i, m + j]
            for c in range(i):
                weight = L[i, c]
                for j in range(nh):
                    Y[i, j] -= weight * Y[c, j]
            diagonal = L[i, i]
            for j in range(nh):
                Y[i, j] = Y[i, j] / diagonal
        X = solution[t]
        for i in range(m - 1, -1, -1):
            for j in range(nh):
                X[i, j] = Y[i, j]
            for c in range(i + 1, m):
                weight = L[c, i]
                for j in range(nh):
                    X[i, j] -= weight * X[c, j]
            diagonal = L[i, i]
            for j in range(nh):
                X[i, j] = X[i, j] / diagonal
        # W = Q_ss - Q_as' Q_aa^{-1} Q_as = Q_ss - Y'Y, whole rows: entry (j, i) sums the
        # same products as (i, j) in the same order, so W is exactly symmetric
        Wt = W[t]
        for i in range(nh):
            for j in range(nh):
                Wt[i, j] = Q[m + i, m + j]
            for c in range(m):
                weight = Y[c, i]
                for j in range(nh):
                    Wt[i, j] -= weight * Y[c, j]
        total = 0.0
        for i in range(m):
            total += math.log(L[i, i])
            for j in range(i + 1):
                chol[t, i, j] = L[i, j]
        logdet[t] = 2.0 * total
        if soft:
            _inverse_spd_from_factor(L, m, Linv, policy_cov[t], 0.5 * alpha)
    return solution, chol, policy_cov, logdet, W, -1


@numba.njit(**_JIT)
def _state_terms(D, S, lin, SD, extra, extra_linear):
    """``extra = D' S D`` (n, n) and ``extra_linear = D' l`` (n,) (``SD``: work array)."""
    k, n = D.shape
    for a in range(k):
        for j in range(n):
            SD[a, j] = 0.0
        for c in range(k):
            weight = S[a, c]
            for j in range(n):
                SD[a, j] += weight * D[c, j]
    for i in range(n):
        for j in range(i, n):
            extra[i, j] = 0.0
        value = 0.0
        for a in range(k):
            weight = D[a, i]
            value += weight * lin[a]
            if weight != 0.0:
                for j in range(i, n):
                    extra[i, j] += weight * SD[a, j]
        extra_linear[i] = value
        for j in range(i + 1, n):
            extra[j, i] = extra[i, j]


@numba.njit(**_JIT)
def _inverse_spd_from_factor(L, size, inv, out, scale):
    """``out = scale (L L')^{-1}`` for a lower Cholesky factor ``L`` (``inv``: work array)."""
    for j in range(size):
        for i in range(j):
            inv[i, j] = 0.0
        inv[j, j] = 1.0 / L[j, j]
        for i in range(j + 1, size):
            value = 0.0
            for c in range(j, i):
                value -= L[i, c] * inv[c, j]
            inv[i, j] = value / L[i, i]
    for i in range(size):
        for j in range(i, size):
            value = 0.0
            for c in range(j, size):
                value += inv[c, i] * inv[c, j]
            out[i, j] = scale * value
            out[j, i] = scale * value


@numba.njit(**_JIT)
def _propagate(A, B, b, noise, K, k, policy_cov, mean0, cov0):
    """
    Forward pass ``m' = (A + B K) m + B k + b``, ``S' = Acl S Acl' + B Sigma_pi B' + noise``.

    :param A: ``(n, n)``; :param B: ``(n, m)``; :param b: ``(n,)``; :param noise: ``(n, n)``.
    :param K: ``(T-1, m, n)``; :param k: ``(T-1, m)``; :param policy_cov: ``(T-1, m, m)``.
    :param mean0: ``(n,)``; :param cov0: ``(n, n)``.
    :return: means ``(T, n)``, covariances ``(T, n, n)`` (symmetric by construction) and
        ``tr(K_t S_t K_t')`` ``(T-1,)`` (the feedback's action power, for the policy KL).
    """
    T = K.shape[0] + 1
    n = A.shape[0]
    m = B.shape[1]
    mean = np.empty((T, n))
    cov = np.empty((T, n, n))
    power = np.empty(T - 1)
    KS = np.empty((m, n))
    AclS = np.empty((n, n))
    H = np.empty((n, n))
    F = np.empty((m, n))
    action = np.empty(m)
    # Acl S Acl' is never formed from A + B K: both products go through the nonzeros of
    # A and B (a double integrator's are 3 and 1 per row of 2 N_a) and the dense K.
    #   Acl S = A S + B (K S),  S' = Acl (Acl S)' + ... = A H + B (K H + Sigma_pi B'),
    # with H = (Acl S)'.  This is the textbook product with the sum over A + B K split
    # into its two parts (docs/math.md section 2), so its rounding is of the same order:
    # each factor of Acl contributes eps |A| |S| |Acl|, as rounding A + B K did.
    a_start, a_column, a_value = _nonzeros_by_row(A)
    b_start, b_column, b_value = _nonzeros_by_row(B)
    mean[0] = mean0
    for i in range(n):
        for j in range(n):
            cov[0, i, j] = 0.5 * (cov0[i, j] + cov0[j, i])
    for t in range(T - 1):
        Kt = K[t]
        St = cov[t]
        Pt = policy_cov[t]
        for i in range(m):
            for j in range(n):
                KS[i, j] = 0.0
            for c in range(n):
                weight = Kt[i, c]
                for j in range(n):
                    KS[i, j] += weight * St[c, j]
        total = 0.0
        for i in range(m):
            value = k[t, i]
            for j in range(n):
                total += KS[i, j] * Kt[i, j]
                value += Kt[i, j] * mean[t, j]
            action[i] = value
        power[t] = total
        for i in range(n):
            value = b[i]
            for p in range(a_start[i], a_start[i + 1]):
                value += a_value[p] * mean[t, a_column[p]]
            for p in range(b_start[i], b_start[i + 1]):
                value += b_value[p] * action[b_column[p]]
            mean[t + 1, i] = value
        # Acl S = A S + B (K S), row by row, then H = (Acl S)'
        for i in range(n):
            row = AclS[i]
            for j in range(n):
                row[j] = 0.0
            for p in range(a_start[i], a_start[i + 1]):
                weight = a_value[p]
                source = St[a_column[p]]
                for j in range(n):
                    row[j] += weight * source[j]
            for p in range(b_start[i], b_start[i + 1]):
                weight = b_value[p]
                source = KS[b_column[p]]
                for j in range(n):
                    row[j] += weight * source[j]
        for i in range(n):
            for j in range(n):
                H[j, i] = AclS[i, j]
        # F = K H + Sigma_pi B'
        for i in range(m):
            for j in range(n):
                F[i, j] = 0.0
            for c in range(n):
                weight = Kt[i, c]
                source = H[c]
                for j in range(n):
                    F[i, j] += weight * source[j]
        for r in range(n):
            for p in range(b_start[r], b_start[r + 1]):
                weight = b_value[p]
                c = b_column[p]
                for i in range(m):
                    F[i, r] += Pt[i, c] * weight
        # S' = noise + A H + B F by whole rows, then the upper triangle mirrored
        Sn = cov[t + 1]
        for i in range(n):
            row = Sn[i]
            for j in range(n):
                row[j] = noise[i, j]
            for p in range(a_start[i], a_start[i + 1]):
                weight = a_value[p]
                source = H[a_column[p]]
                for j in range(n):
                    row[j] += weight * source[j]
            for p in range(b_start[i], b_start[i + 1]):
                weight = b_value[p]
                source = F[b_column[p]]
                for j in range(n):
                    row[j] += weight * source[j]
        for i in range(n):
            for j in range(i + 1, n):
                Sn[j, i] = Sn[i, j]
    return mean, cov, power


SMOOTH, HARD = 0, 1
"""Modes of :func:`covariance_state_terms`: the C^1 whitened clip of docs/math.md section 4,
or the thesis' floor on the eigenvalues of ``S``."""


@numba.njit(**_JIT)
def _householder_tridiagonalise(V, n, d, e):
    """
    Reduce the symmetric ``V[:n, :n]`` to tridiagonal form, accumulating the reflections.

    EISPACK's ``tred2`` (Householder, the lower triangle read row by row from the last):
    on return ``V`` holds the orthogonal ``Q``, ``d`` the diagonal and ``e[1:]`` the
    subdiagonal of ``Q' V Q`` (``e[0] = 0``).
    """
    for j in range(n):
        d[j] = V[n - 1, j]
    for i in range(n - 1, 0, -1):
        scale = 0.0
        h = 0.0
        for c in range(i):
            scale += abs(d[c])
        if scale == 0.0:
            e[i] = d[i - 1]
            for j in range(i):
                d[j] = V[i - 1, j]
                V[i, j] = 0.0
                V[j, i] = 0.0
        else:
            for c in range(i):
                d[c] /= scale
                h += d[c] * d[c]
            f = d[i - 1]
            g = math.sqrt(h)
            if f > 0.0:
                g = -g
            e[i] = scale * g
            h -= f * g
            d[i - 1] = f - g
            for j in range(i):
                e[j] = 0.0
            for j in range(i):
                f = d[j]
                V[j, i] = f
                g = e[j] + V[j, j] * f
                for c in range(j + 1, i):
                    g += V[c, j] * d[c]
                    e[c] += V[c, j] * f
                e[j] = g
            f = 0.0
            for j in range(i):
                e[j] /= h
                f += e[j] * d[j]
            hh = f / (h + h)
            for j in range(i):
                e[j] -= hh * d[j]
            for j in range(i):
                f = d[j]
                g = e[j]
                for c in range(j, i):
                    V[c, j] -= f * e[c] + g * d[c]
                d[j] = V[i - 1, j]
                V[i, j] = 0.0
        d[i] = h
    for i in range(n - 1):
        V[n - 1, i] = V[i, i]
        V[i, i] = 1.0
        h = d[i + 1]
        if h != 0.0:
            for c in range(i + 1):
                d[c] = V[c, i + 1] / h
            for j in range(i + 1):
                g = 0.0
                for c in range(i + 1):
                    g += V[c, i + 1] * V[c, j]
                for c in range(i + 1):
                    V[c, j] -= g * d[c]
        for c in range(i + 1):
            V[c, i + 1] = 0.0
    for j in range(n):
        d[j] = V[n - 1, j]
        V[n - 1, j] = 0.0
    V[n - 1, n - 1] = 1.0
    e[0] = 0.0


@numba.njit(**_JIT)
def _implicit_ql(V, n, d, e):
    """
    Diagonalise the tridiagonal ``(d, e[1:])`` by implicit QL steps, rotating ``V``'s columns.

    EISPACK's ``tql2`` with Wilkinson shifts: an off-diagonal entry counts as zero once it
    is below one unit in the last place of the tridiagonal's norm (``max |d_i| + |e_i|``),
    which makes the eigenvalues accurate to a few units of that norm.  (``tql2`` compares
    with the largest ``|d_i| + |e_i|`` of the rows seen so far: on a graded matrix such as
    ``[[1e-300, 1e-310], [1e-310, 1]]`` that keeps an off-diagonal entry the shift then
    divides into an infinity.)  The rotation
    lengths use ``sqrt(p^2 + e^2)``, not ``hypot`` (a third of the time at these sizes):
    :func:`_symmetric_eigen` scales its input to a largest entry near 1, where neither can
    overflow or underflow.  30 QL steps per eigenvalue are LAPACK's limit; NaN input ends
    by it (the callers check finiteness).
    """
    for i in range(1, n):
        e[i - 1] = e[i]
    e[n - 1] = 0.0
    shift = 0.0
    largest = 0.0
    for i in range(n):
        largest = max(largest, abs(d[i]) + abs(e[i]))
    unit = 2.0 ** -52
    for first in range(n):               # the top row of the block not yet split off
        m = first
        while m < n - 1 and abs(e[m]) > unit * largest:
            m += 1
        if m > first:
            for _ in range(30):
                g = d[first]
                p = (d[first + 1] - g) / (2.0 * e[first])
                r = math.sqrt(p * p + 1.0)
                if p < 0.0:
                    r = -r
                d[first] = e[first] / (p + r)
                d[first + 1] = e[first] * (p + r)
                dl1 = d[first + 1]
                h = g - d[first]
                for i in range(first + 2, n):
                    d[i] -= h
                shift += h
                p = d[m]
                c = 1.0
                c2 = 1.0
                c3 = 1.0
                el1 = e[first + 1]
                s = 0.0
                s2 = 0.0
                for i in range(m - 1, first - 1, -1):
                    c3 = c2
                    c2 = c
                    s2 = s
                    g = c * e[i]
                    h = c * p
                    r = math.sqrt(p * p + e[i] * e[i])
                    e[i + 1] = s * r
                    s = e[i] / r
                    c = p / r
                    p = c * d[i] - s * g
                    d[i + 1] = h + s * (c * g + s * d[i])
                    for row in range(n):
                        h = V[row, i + 1]
                        V[row, i + 1] = s * V[row, i] + c * h
                        V[row, i] = c * V[row, i] - s * h
                p = -s * s2 * c3 * el1 * e[first] / dl1
                e[first] = s * p
                d[first] = c * p
                if not abs(e[first]) > unit * largest:
                    break
        d[first] += shift
        e[first] = 0.0


@numba.njit(**_JIT)
def _symmetric_eigen(M, size, values, vectors, off):
    """
    Eigen-decompose the symmetric ``M`` (``size x size``, kept) into ``values``, ``vectors``.

    Column ``c`` of ``vectors`` belongs to ``values[c]``; not sorted.  ``off`` is a
    ``(size,)`` scratch array.  Householder tridiagonalisation and implicit QL (EISPACK's
    ``tred2``/``tql2``, what LAPACK's ``dsteqr`` path does), on ``M`` scaled by a power
    of two to a largest entry in [0.5, 1) (exact).  ``python benchmarks/eigen_sizes.py``
    (2026-12-24, one process): 0.45x-0.61x the time of LAPACK's ``dsyevd`` called from
    numba at every size from 2 to 14 (at these sizes its cost is its set-up), and 0.64x
    that of cyclic Jacobi rotations (the kernel before) at 6 and 0.32x at 14, but 1.36x at
    3 (0.13 us more per matrix): one algorithm at every size, no size switch.
    Non-finite input gives NaN values and vectors.
    """
    largest = 0.0
    finite = True
    for i in range(size):
        for j in range(size):
            entry = abs(M[i, j])
            finite = finite and entry < math.inf
            largest = max(largest, entry)
    if not finite:
        for i in range(size):
            values[i] = math.nan
            for j in range(size):
                vectors[i, j] = math.nan
        return
    if largest == 0.0:
        for i in range(size):
            values[i] = 0.0
            for j in range(size):
                vectors[i, j] = 0.0
            vectors[i, i] = 1.0
        return
    if size == 1:
        values[0] = M[0, 0]
        vectors[0, 0] = 1.0
        return
    exponent = math.frexp(largest)[1]
    down, up = math.ldexp(1.0, -exponent), math.ldexp(1.0, exponent)
    for i in range(size):
        for j in range(size):
            vectors[i, j] = M[i, j] * down
    _householder_tridiagonalise(vectors, size, values, off)
    _implicit_ql(vectors, size, values, off)
    for i in range(size):
        values[i] *= up


@numba.njit(**_JIT)
def _symmetric_clip(M, size, floor, values, vectors, off):
    """
    Raise the eigenvalues of the symmetric ``M`` below ``floor`` to ``floor``, in place.

    ``values`` and ``off`` ``(size,)``, ``vectors`` ``(size, size)``: scratch arrays.
    """
    _symmetric_eigen(M, size, values, vectors, off)
    for c in range(size):
        values[c] = max(values[c], floor)
    for i in range(size):
        for j in range(i, size):
            entry = 0.0
            for c in range(size):
                entry += vectors[i, c] * values[c] * vectors[j, c]
            M[i, j] = entry
            M[j, i] = entry


@numba.njit(**_JIT)
def _covariance_state_terms(cov, D, chol_q, inv_chol_q, eps, floors, mode, influenced):
    """
    Return the quadratic MSD state terms ``S_t = 1/2 (Sigma_q~^{-1} - Sigma_p~^{-1})``, clipped.

    ``mode == SMOOTH`` (docs/math.md section 4): clipping acts on the whitened matrix
    ``S^w = L_q' S L_q = 1/2 (I - L_q' Sigma_p~^{-1} L_q)`` (``L_q`` the Cholesky factor of
    ``Sigma_q~``); each eigenvalue ``e < eps`` becomes ``eps exp(e / eps - 1)``, continuous
    with a continuous derivative at ``eps``.  ``mode == HARD`` is the thesis' clipping:
    the eigenvalues of ``S`` itself below ``floors[t]`` are raised to it.  A step whose
    shifted matrix has a Cholesky factor needs no eigendecomposition.

    :param cov: the model's state covariances ``Sigma_p``, ``(T, n, n)``.
    :param D: the matching matrix, ``(k, n)``: ``Sigma_p~ = D Sigma_p D'``.
    :param chol_q: ``L_q``, ``(T, k, k)``; :param inv_chol_q: ``L_q^{-1}``, ``(T, k, k)``;
        both lower triangular (the triangle above the diagonal is not read).
    :param eps: the smooth clip level, dimensionless.
    :param floors: the hard floors per step, ``(T,)``.
    :param influenced: ``(T, k)`` of 0/1: the matched coordinates whose state terms are
        kept.  The block of ``S_t`` between two others is zero (a constant of ``J``:
        docs/math.md section 3); a step with none is skipped.
    :return: ``(S, logdet_p, trace_qp, clipped, bad)``: ``S`` ``(T, k, k)``, ``log|Sigma_p~|``
        ``(T,)``, ``tr(Sigma_q~^{-1} Sigma_p~)`` ``(T,)``, whether clipping acted per step
        ``(T,)``, and the first step whose ``Sigma_p~`` is not positive definite, or -1.
    """
    T = cov.shape[0]
    k, n = D.shape
    S = np.zeros((T, k, k))
    DS = np.empty((k, n))
    logdet_p = np.zeros(T)
    trace_qp = np.zeros(T)
    clipped = np.zeros(T, dtype=np.bool_)
    Lp = np.empty((k, k))
    Y = np.empty((k, k))
    Sw = np.empty((k, k))
    shifted = np.empty((k, k))
    Z = np.empty((k, k))
    values = np.empty(k)
    eigenvalues = np.empty(k)
    vectors = np.empty((k, k))
    off = np.empty(k)
    for t in range(T):
        # D Sigma by whole rows, skipping D's zeros (the same sums in the same order)
        St = cov[t]
        for i in range(k):
            for j in range(n):
                DS[i, j] = 0.0
            for c in range(n):
                weight = D[i, c]
                if weight != 0.0:
                    for j in range(n):
                        DS[i, j] += weight * St[c, j]
        for i in range(k):
            for j in range(i, k):
                value = 0.0
                for c in range(n):
                    value += DS[i, c] * D[j, c]
                Lp[i, j] = value
                Lp[j, i] = value
        if not _cholesky_inplace(Lp, k):
            return S, logdet_p, trace_qp, clipped, t
        total = 0.0
        for i in range(k):
            total += math.log(Lp[i, i])
        logdet_p[t] = 2.0 * total
        # tr(Sigma_q^{-1} Sigma_p) = |L_q^{-1} L_p|_F^2 (both lower triangular)
        value = 0.0
        for i in range(k):
            for j in range(i + 1):
                entry = 0.0
                for c in range(j, i + 1):
                    entry += inv_chol_q[t, i, c] * Lp[c, j]
                value += entry * entry
        trace_qp[t] = value
        reachable = 0.0
        for i in range(k):
            reachable += influenced[t, i]
        if reachable == 0.0:
            continue
        # Y = L_p^{-1} L_q, so that L_q' Sigma_p^{-1} L_q = Y'Y; Y, L_p, L_q and L_q^{-1}
        # are lower triangular, and the sums below skip their zeros (exact zeros: the
        # same sums)
        for j in range(k):
            for i in range(j):
                Y[i, j] = 0.0
            for i in range(j, k):
                entry = chol_q[t, i, j]
                for c in range(j, i):
                    entry -= Lp[i, c] * Y[c, j]
                Y[i, j] = entry / Lp[i, i]
        for i in range(k):
            for j in range(i, k):
                entry = 0.0
                for c in range(j, k):
                    entry += Y[c, i] * Y[c, j]
                entry = -0.5 * entry
                if i == j:
                    entry += 0.5
                Sw[i, j] = entry
                Sw[j, i] = entry
        if mode == SMOOTH:
            for i in range(k):
                for j in range(k):
                    shifted[i, j] = Sw[i, j]
                shifted[i, i] -= eps
            if not _cholesky_inplace(shifted, k):
                clipped[t] = True
                _symmetric_eigen(Sw, k, eigenvalues, vectors, off)
                for c in range(k):
                    e = eigenvalues[c]
                    values[c] = e if e >= eps else eps * math.exp(e / eps - 1.0)
                for i in range(k):
                    for j in range(i, k):
                        entry = 0.0
                        for c in range(k):
                            entry += vectors[i, c] * values[c] * vectors[j, c]
                        Sw[i, j] = entry
                        Sw[j, i] = entry
        # S = L_q^{-T} S^w L_q^{-1}
        for i in range(k):
            for j in range(k):
                entry = 0.0
                for c in range(j, k):
                    entry += Sw[i, c] * inv_chol_q[t, c, j]
                Z[i, j] = entry
        for i in range(k):
            for j in range(i, k):
                entry = 0.0
                for c in range(i, k):
                    entry += inv_chol_q[t, c, i] * Z[c, j]
                S[t, i, j] = entry
                S[t, j, i] = entry
        if mode == HARD:
            for i in range(k):
                for j in range(k):
                    shifted[i, j] = S[t, i, j]
                shifted[i, i] -= floors[t]
            if not _cholesky_inplace(shifted, k):
                clipped[t] = True
                _symmetric_clip(S[t], k, floors[t], values, vectors, off)
        for i in range(k):
            for j in range(k):
                # only the block between two excluded coordinates is a constant of J
                S[t, i, j] *= 1.0 - (1.0 - influenced[t, i]) * (1.0 - influenced[t, j])
    return S, logdet_p, trace_qp, clipped, -1


@numba.njit(**_JIT)
def _psd_projection(S, tolerance):
    """
    Project each ``S_t`` on the positive semi-definite matrices (eigenvalues floored at 0).

    A step whose ``S_t + tolerance tr|S_t| I`` has a Cholesky factor is kept as it is
    (only rounding-level negative eigenvalues, if any); the others are eigendecomposed.

    :param S: symmetric matrices, shape ``(T, k, k)``; returned as a new array.
    :param tolerance: relative, dimensionless (e.g. 1e-12).
    """
    T, k = S.shape[0], S.shape[1]
    out = S.copy()
    trial = np.empty((k, k))
    values = np.empty(k)
    vectors = np.empty((k, k))
    off = np.empty(k)
    for t in range(T):
        scale = 0.0
        for i in range(k):
            scale += abs(S[t, i, i])
        for i in range(k):
            for j in range(k):
                trial[i, j] = S[t, i, j]
            trial[i, i] += tolerance * scale + 1e-300
        if not _cholesky_inplace(trial, k):
            _symmetric_clip(out[t], k, 0.0, values, vectors, off)
    return out


@numba.njit(**_JIT)
def _noise_floor_lift(W):
    """
    Return ``V diag(max(1 - w, 0)) V'`` of each ``W_t = V diag(w) V'``: it raises ``W_t`` to ``I``.

    A step whose ``W_t - I`` has a Cholesky factor (every eigenvalue above 1, the common
    case: a covariance the dynamics produced holds their noise) gets zero without an
    eigendecomposition.

    :param W: ``(T, r, r)``, symmetric.
    :return: ``(T, r, r)``, symmetric positive semi-definite.
    """
    T, r = W.shape[0], W.shape[1]
    lift = np.zeros((T, r, r))
    trial = np.empty((r, r))
    values = np.empty(r)
    vectors = np.empty((r, r))
    off = np.empty(r)
    for t in range(T):
        for i in range(r):
            for j in range(r):
                trial[i, j] = W[t, i, j]
            trial[i, i] -= 1.0
        if _cholesky_inplace(trial, r):
            continue
        _symmetric_eigen(W[t], r, values, vectors, off)
        for c in range(r):
            values[c] = max(1.0 - values[c], 0.0)
        for i in range(r):
            for j in range(i, r):
                entry = 0.0
                for c in range(r):
                    entry += vectors[i, c] * values[c] * vectors[j, c]
                lift[t, i, j] = entry
                lift[t, j, i] = entry
    return lift


@numba.njit(**_JIT)
def _expected_policy_kl(K, k, policy_cov, logdet_pi, K0, k0, precision0, logdet0, mean, cov):
    """
    ``E_{p_t} KL(pi_t || q0_t)`` per step, both policies linear-Gaussian in the state.

    ``1/2 (tr(P0 (Sigma_pi + dK Sigma_t dK')) + d' P0 d - m + log|Sigma_0| - log|Sigma_pi|)``
    with ``dK = K - K0``, ``d = dK mu_t + k - k0`` and ``P0 = Sigma_0^{-1}``.

    :param K, K0: ``(T-1, m, n)``; :param k, k0: ``(T-1, m)``; :param policy_cov:
        ``Sigma_pi`` ``(T-1, m, m)``; :param logdet_pi, logdet0: ``(T-1,)``;
        :param precision0: ``(T-1, m, m)``; :param mean: ``(T, n)``; :param cov:
        ``(T, n, n)`` (step ``T``'s unused).
    :return: ``(T-1,)``.
    """
    T1, m, n = K.shape
    out = np.empty(T1)
    dK = np.empty((m, n))
    d = np.empty(m)
    dKS = np.empty((m, n))
    for t in range(T1):
        for i in range(m):
            value = k[t, i] - k0[t, i]
            for j in range(n):
                dK[i, j] = K[t, i, j] - K0[t, i, j]
                value += dK[i, j] * mean[t, j]
            d[i] = value
        for i in range(m):
            for j in range(n):
                value = 0.0
                for c in range(n):
                    value += dK[i, c] * cov[t, c, j]
                dKS[i, j] = value
        total = 0.0
        for i in range(m):
            for j in range(m):
                spread = policy_cov[t, i, j]
                for c in range(n):
                    spread += dKS[i, c] * dK[j, c]
                total += precision0[t, j, i] * spread + d[i] * precision0[t, i, j] * d[j]
        out[t] = 0.5 * (total - m + logdet0[t] - logdet_pi[t])
    return out


def as_kernel_array(value):
    """
    Return ``value`` as the kernels take it: a C-contiguous, writeable float64 array.

    Numba would compile, and cache, another specialisation for each layout or read-only
    flag it meets.  An array that already qualifies is returned as it is, not copied, so
    callers convert their constant inputs once.
    """
    if type(value) is np.ndarray and value.dtype == np.float64:
        flags = value.flags
        if flags.c_contiguous and flags.writeable:
            return value
    # a fresh C-ordered copy is writeable, and cheaper to make than np.require's
    return np.array(value, dtype=np.float64, order='C')


_array = as_kernel_array


def riccati(reward_af, state_cost, linear, D, transition, m: int, alpha: float, soft: bool):
    """Backward pass (:func:`_riccati`: shapes and results)."""
    return _riccati(_array(reward_af), _array(state_cost), _array(linear), _array(D),
                    _array(transition), int(m), float(alpha), bool(soft))


def propagate(A, B, b, noise, K, k, policy_cov, mean0, cov0):
    """Forward pass (:func:`_propagate`: shapes and results)."""
    return _propagate(_array(A), _array(B), _array(b), _array(noise), _array(K), _array(k),
                      _array(policy_cov), _array(mean0), _array(cov0))


def covariance_state_terms(cov, D, chol_q, inv_chol_q, eps: float, floors, mode: int,
                           influenced):
    """Clipped state terms (:func:`_covariance_state_terms`: shapes and results)."""
    return _covariance_state_terms(_array(cov), _array(D), _array(chol_q), _array(inv_chol_q),
                                   float(eps), _array(floors), int(mode), _array(influenced))


def psd_projection(S, tolerance: float):
    """Positive semi-definite projection (:func:`_psd_projection`: shapes and results)."""
    return _psd_projection(_array(S), float(tolerance))


def noise_floor_lift(W):
    """Return what raises each ``W_t`` to at least ``I`` (:func:`_noise_floor_lift`: shapes)."""
    return _noise_floor_lift(_array(W))


def expected_policy_kl(K, k, policy_cov, logdet_pi, K0, k0, precision0, logdet0, mean, cov):
    """``E_p KL(pi || q0)`` per step (:func:`_expected_policy_kl`: shapes and results)."""
    return _expected_policy_kl(*(_array(value) for value in (
        K, k, policy_cov, logdet_pi, K0, k0, precision0, logdet0, mean, cov)))


def warm_up() -> None:
    """Compile (or load from the cache) every kernel on tiny inputs."""
    m, n, T = 1, 2, 3
    D = np.eye(n)
    G = np.zeros((n + 1, m + n + 1))
    G[:n, m:m + n] = np.eye(n)
    G[:n, :m] = 1.0
    G[n, -1] = 1.0
    reward = np.zeros((T, m + n + 1, m + n + 1))
    reward[:-1, :m, :m] = np.eye(m)
    riccati(reward, np.zeros((T, n, n)), np.zeros((T, n)), D, G, m, 1.0, True)
    propagate(np.eye(n), np.ones((n, m)), np.zeros(n), np.eye(n), np.zeros((T - 1, m, n)),
              np.zeros((T - 1, m)), np.zeros((T - 1, m, m)), np.zeros(n), np.eye(n))
    chol = np.broadcast_to(np.eye(n), (T, n, n)).copy()
    for mode in (SMOOTH, HARD):
        covariance_state_terms(chol, D, chol, chol, 1e-3, np.full(T, 1e-3), mode,
                               np.ones((T, n)))
    psd_projection(chol, 1e-12)
    noise_floor_lift(chol)
    gains, offsets = np.zeros((T - 1, m, n)), np.zeros((T - 1, m))
    unit = np.broadcast_to(np.eye(m), (T - 1, m, m)).copy()
    expected_policy_kl(gains, offsets, unit, np.zeros(T - 1), gains, offsets, unit,
                       np.zeros(T - 1), np.zeros((T, n)), chol[:, :n, :n])
