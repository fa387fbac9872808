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
Where one MSD-REG iteration's time goes, on the benchmark grid's task of a (T, N_a).

Runs a fixed number of iterations (no early stop) on ``bench_core``'s task with known
statistics, as ``bench_core`` times them, once plainly (the ms per iteration) and once
under cProfile, and prints per iteration the time inside each compiled pass and
everything else.  cProfile adds its own overhead to the Python part, so read that part
as an upper bound.  Seconds.

    python benchmarks/profile_solve.py --horizon 1000 --joints 7 --iterations 30
"""

import argparse
import cProfile
import pstats
import time

from bench_core import make_task, run_method
from irl_msd_ros.core.expert import make_expert

KERNELS = {'_riccati': 'backward pass', '_propagate': 'forward pass',
           '_covariance_state_terms': 'state terms', '_psd_projection': 'PSD projection'}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--horizon', type=int, default=50)
    parser.add_argument('--joints', type=int, default=3)
    parser.add_argument('--iterations', type=int, default=400)
    args = parser.parse_args(argv)
    task = make_task(args.horizon, args.joints)
    targets = make_expert(task).marginals
    options = {'max_iterations': args.iterations, 'tolerance': 1e-300}
    run_method(task, targets, 'msd-reg', max_iterations=2, tolerance=1e-300)   # warm-up
    started = time.perf_counter()
    result, _ = run_method(task, targets, 'msd-reg', **options)
    plain = time.perf_counter() - started
    count = max(result.iterations, 1)
    profile = cProfile.Profile()
    profile.runcall(run_method, task, targets, 'msd-reg', **options)
    stats = pstats.Stats(profile).stats
    total = max(entry[3] for entry in stats.values())
    print(f'T = {args.horizon}, N_a = {args.joints}, {count} iterations: '
          f'{1e3 * plain / count:.3f} ms per iteration (without the profiler)')
    inside = 0.0
    for (_, _, name), (_, calls, own, _, _) in sorted(stats.items()):
        if name in KERNELS:
            inside += own
            print(f'  {KERNELS[name]:15s} {1e3 * own / count:8.3f} ms per iteration, '
                  f'{calls / count:.2f} calls per iteration')
    print(f'  {"the rest":15s} {1e3 * (total - inside) / count:8.3f} ms per iteration '
          '(Python, numpy, the step rule; with profiler overhead)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
