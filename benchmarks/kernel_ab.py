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
This tree's compiled kernels against another version's, in one process, interleaved.

A host whose speed drifts (this project's hosts have changed speed by 2x between and
within sessions) makes two ``make bench`` runs a poor measure of a kernel change.  This
script loads a second ``kernels.py`` (e.g. from a worktree of the commit before the
change), swaps its four kernels in and out of ``irl_msd_ros.core.kernels``, and times
a solve (``--method``, default MSD-REG, and ``--matching``, default the solver's) of
``bench_core``'s task with known statistics (fixed iterations, no early stop) under each,
alternating, ``--rounds`` times.  Prints the best ms per
iteration of each and their ratio, and whether both give the same reward (else their
largest difference relative to the reward's largest entry).

    git worktree add /tmp/before HEAD~1
    python benchmarks/kernel_ab.py /tmp/before/irl_msd_ros/core/kernels.py
    python benchmarks/kernel_ab.py /tmp/before/irl_msd_ros/core/kernels.py \
        --method msd-acl --matching full --grid 50x3,100x7
"""

import argparse
import importlib.util
import time

from bench_core import make_task, run_method
from irl_msd_ros.core import kernels
from irl_msd_ros.core.expert import make_expert
import numba
import numpy as np

KERNELS = ('_riccati', '_propagate', '_covariance_state_terms', '_psd_projection')


def load_kernels(path: str) -> dict:
    """
    Return the four kernels of the ``kernels.py`` at ``path``, compiled without a cache.

    Machine code numba cached for a module loaded by path names a module it cannot
    import again (``No module named '<dynamic>'`` on the second run), so the other
    version's kernels are compiled afresh in every run.
    """
    spec = importlib.util.spec_from_file_location('other_kernels', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for value in vars(module).values():
        if isinstance(value, numba.core.registry.CPUDispatcher):
            value._cache = numba.core.caching.NullCache()
    return {name: getattr(module, name) for name in KERNELS}


def use(chosen: dict) -> None:
    for name, function in chosen.items():
        setattr(kernels, name, function)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('other', help='path of the other kernels.py')
    parser.add_argument('--grid', default='50x3,1000x7',
                        help='T x N_a pairs (default %(default)s)')
    parser.add_argument('--rounds', type=int, default=5)
    parser.add_argument('--method', default='msd-reg')
    parser.add_argument('--matching', default=None, help="default: the solver's")
    args = parser.parse_args(argv)
    versions = {'other': load_kernels(args.other),
                'this': {name: getattr(kernels, name) for name in KERNELS}}
    for cell in args.grid.split(','):
        horizon, joints = (int(value) for value in cell.split('x'))
        iterations = max(30, int(400 * 50 / horizon / joints))
        task = make_task(horizon, joints)
        targets = make_expert(task).marginals
        options = {'max_iterations': iterations, 'tolerance': 1e-300}
        if args.matching is not None:
            options['matching'] = args.matching
        rewards, times = {}, {label: [] for label in versions}
        for label, chosen in versions.items():     # compile or load, and the reward
            use(chosen)
            result, _ = run_method(task, targets, args.method, **options)
            rewards[label] = result.reward.M
        for _ in range(args.rounds):
            for label, chosen in versions.items():
                use(chosen)
                started = time.perf_counter()
                result, _ = run_method(task, targets, args.method, **options)
                times[label].append(1e3 * (time.perf_counter() - started)
                                    / max(result.iterations, 1))
        use(versions['this'])
        best = {label: min(values) for label, values in times.items()}
        this, other = rewards['this'], rewards['other']
        if np.array_equal(this, other):
            same = 'equal to the last bit'
        else:
            change = np.max(np.abs(this - other)) / max(np.max(np.abs(other)), 1e-300)
            same = f'largest difference {change:.1e} of the largest entry'
        print(f'{args.method}, T = {horizon}, N_a = {joints}, {iterations} iterations, best of '
              f'{args.rounds}: other {best["other"]:.3f} ms/it, this {best["this"]:.3f} '
              f'ms/it, ratio {best["this"] / best["other"]:.2f}; reward: {same}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
