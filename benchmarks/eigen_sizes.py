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
The product's small symmetric eigensolver against LAPACK and Jacobi rotations, per size.

The clipping kernels eigendecompose one ``k x k`` matrix per clipped step
(``kernels._symmetric_eigen``: Householder tridiagonalisation and implicit QL).  This
times it, numba's ``np.linalg.eigh`` (LAPACK ``dsyevd``) and cyclic Jacobi rotations (the
product's kernel up to ``k = 6`` before 2026-12-24, kept here only for this comparison)
on the same random indefinite symmetric matrices of every size up to ``--largest``, best
of ``--rounds``, and prints the time per matrix, the ratios and the kernel's largest
reconstruction error.

    python benchmarks/eigen_sizes.py
"""

import argparse
import math
import time

from irl_msd_ros.core import kernels
import numba
import numpy as np


@numba.njit(cache=True)
def jacobi_eigen(a, size, values, vectors):
    """
    Eigenvalues and eigenvectors of the symmetric ``a[:size, :size]`` (destroyed).

    Cyclic Jacobi: each rotation zeroes one off-diagonal entry; an entry too small to
    change either diagonal entry it couples (``100 |a_pq|`` below their last bit) is set
    to zero, so the sweeps end when every off-diagonal entry is zero.  Convergence is
    quadratic (a few sweeps at these sizes); the 50-sweep cap ends input that cannot
    converge (NaN), whose result the callers' finiteness checks reject.
    Rounding: the eigenvectors are orthonormal and ``V diag(values) V'`` reproduces ``a``
    to a few units of its largest entry's last bit.  ``values`` is not sorted; column
    ``c`` of ``vectors`` belongs to ``values[c]``.
    """
    for i in range(size):
        for j in range(size):
            vectors[i, j] = 0.0
        vectors[i, i] = 1.0
    for _ in range(50):
        nonzero = False
        for p in range(size - 1):
            for q in range(p + 1, size):
                if a[p, q] != 0.0:
                    nonzero = True
        if not nonzero:
            break
        for p in range(size - 1):
            for q in range(p + 1, size):
                apq = a[p, q]
                if apq == 0.0:
                    continue
                app = a[p, p]
                aqq = a[q, q]
                small = 100.0 * abs(apq)
                if abs(app) + small == abs(app) and abs(aqq) + small == abs(aqq):
                    a[p, q] = 0.0
                    a[q, p] = 0.0
                    continue
                # the rotation angle's tangent, the smaller root (Rutishauser's form)
                theta = 0.5 * (aqq - app) / apq
                tangent = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    tangent = -tangent
                cosine = 1.0 / math.sqrt(tangent * tangent + 1.0)
                sine = tangent * cosine
                a[p, p] = app - tangent * apq
                a[q, q] = aqq + tangent * apq
                a[p, q] = 0.0
                a[q, p] = 0.0
                for r in range(size):
                    if r != p and r != q:
                        arp = a[r, p]
                        arq = a[r, q]
                        a[r, p] = cosine * arp - sine * arq
                        a[p, r] = a[r, p]
                        a[r, q] = sine * arp + cosine * arq
                        a[q, r] = a[r, q]
                for r in range(size):
                    vrp = vectors[r, p]
                    vrq = vectors[r, q]
                    vectors[r, p] = cosine * vrp - sine * vrq
                    vectors[r, q] = sine * vrp + cosine * vrq
    for i in range(size):
        values[i] = a[i, i]


@numba.njit(cache=True)
def _all_kernel(M):
    count, k = M.shape[0], M.shape[1]
    vectors, values, off = np.empty((k, k)), np.empty(k), np.empty(k)
    total = 0.0
    for t in range(count):
        kernels._symmetric_eigen(M[t], k, values, vectors, off)
        total += values[0]
    return total


@numba.njit(cache=True)
def _all_jacobi(M):
    count, k = M.shape[0], M.shape[1]
    work, vectors, values = np.empty((k, k)), np.empty((k, k)), np.empty(k)
    total = 0.0
    for t in range(count):
        for i in range(k):
            for j in range(k):
                work[i, j] = M[t, i, j]
        jacobi_eigen(work, k, values, vectors)
        total += values[0]
    return total


@numba.njit(cache=True)
def _all_lapack(M):
    total = 0.0
    for t in range(M.shape[0]):
        values, _ = np.linalg.eigh(M[t])
        total += values[0]
    return total


def _seconds(function, M, rounds: int) -> float:
    function(M)                                   # compile or load
    best = np.inf
    for _ in range(rounds):
        started = time.perf_counter()
        function(M)
        best = min(best, time.perf_counter() - started)
    return best / M.shape[0]


def _worst_error(M) -> float:
    k = M.shape[1]
    worst = 0.0
    for matrix in M[:100]:
        values, vectors, off = np.empty(k), np.empty((k, k)), np.empty(k)
        kernels._symmetric_eigen(matrix, k, values, vectors, off)
        error = np.abs((vectors * values) @ vectors.T - matrix).max() / np.abs(matrix).max()
        worst = max(worst, error)
    return worst


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--largest', type=int, default=14, help="default: 7 joints' full state")
    parser.add_argument('--count', type=int, default=1000)
    parser.add_argument('--rounds', type=int, default=5)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(1)
    for k in range(1, args.largest + 1):
        X = rng.standard_normal((args.count, k, k))
        M = 1e-3 * (X @ np.swapaxes(X, 1, 2))
        M[:, 0, 0] -= 0.01                        # indefinite, as a clipped step is
        kernel = _seconds(_all_kernel, M, args.rounds)
        lapack = _seconds(_all_lapack, M, args.rounds)
        jacobi = _seconds(_all_jacobi, M, args.rounds)
        print(f'k = {k}: kernel {1e6 * kernel:.3f} us, LAPACK {1e6 * lapack:.3f} us, '
              f'Jacobi {1e6 * jacobi:.3f} us; kernel/LAPACK {kernel / lapack:.2f}, '
              f'kernel/Jacobi {kernel / jacobi:.2f}; largest error '
              f'{_worst_error(M):.1e} of the largest entry')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
