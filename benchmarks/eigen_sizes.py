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
Where Jacobi rotations beat LAPACK's ``dsyevd`` on small symmetric matrices, in one process.

The clipping kernels eigendecompose one ``k x k`` matrix per clipped step
(``kernels._symmetric_eigen``).  This times the product's Jacobi kernel and numba's
``np.linalg.eigh`` (LAPACK ``dsyevd``) on the same random symmetric matrices of every
size up to ``--largest``, best of ``--rounds``, and prints the time per matrix, the
ratio and the largest reconstruction error.  ``kernels.JACOBI_MAX_SIZE`` is the largest
size where the ratio is clearly below 1.

    python benchmarks/eigen_sizes.py
"""

import argparse
import time

from irl_msd_ros.core import kernels
import numba
import numpy as np


@numba.njit(cache=True)
def _all_jacobi(M):
    count, k = M.shape[0], M.shape[1]
    work, vectors, values = np.empty((k, k)), np.empty((k, k)), np.empty(k)
    total = 0.0
    for t in range(count):
        for i in range(k):
            for j in range(k):
                work[i, j] = M[t, i, j]
        kernels._jacobi_eigen(work, k, values, vectors)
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
        values, vectors = np.empty(k), np.empty((k, k))
        kernels._jacobi_eigen(matrix.copy(), k, values, vectors)
        error = np.abs((vectors * values) @ vectors.T - matrix).max() / np.abs(matrix).max()
        worst = max(worst, error)
    return worst


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--largest', type=int, default=8)
    parser.add_argument('--count', type=int, default=1000)
    parser.add_argument('--rounds', type=int, default=5)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(1)
    print(f'JACOBI_MAX_SIZE = {kernels.JACOBI_MAX_SIZE}')
    for k in range(1, args.largest + 1):
        X = rng.standard_normal((args.count, k, k))
        M = 1e-3 * (X @ np.swapaxes(X, 1, 2))
        M[:, 0, 0] -= 0.01                        # indefinite, as a clipped step is
        jacobi = _seconds(_all_jacobi, M, args.rounds)
        lapack = _seconds(_all_lapack, M, args.rounds)
        print(f'k = {k}: Jacobi {1e6 * jacobi:.3f} us, LAPACK {1e6 * lapack:.3f} us, '
              f'ratio {jacobi / lapack:.2f}; largest error {_worst_error(M):.1e} of the '
              'largest entry')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
