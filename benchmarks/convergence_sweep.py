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
Convergence sweep of MSD-REG's adaptive step on sampled targets (a script, not a test).

For N in {7, 20, 50} demonstrations, 20 seeds each, with and without velocities, it
runs MSD-REG (sigma0^2 = 1e4, adaptive step, at most 2000 iterations) and prints how many
runs converged, how many iterations they took, and on how many iterations the step fell
back to a damped step.  ``python benchmarks/convergence_sweep.py [adaptive|anderson]``
(about 2 minutes).
"""

import sys

from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.irl_msd import irl_msd, MsdOptions
from irl_msd_ros.core.targets import estimate_targets
from irl_msd_ros.core.task import DEFAULT_TASK
import numpy as np


def main() -> int:
    task = DEFAULT_TASK
    expert = make_expert(task)
    dynamics = task.dynamics()
    total = converged = 0
    step = sys.argv[1] if len(sys.argv) > 1 else 'adaptive'
    print(f'step rule: {step}')
    for count in (7, 20, 50):
        for ignore_velocities in (True, False):
            iterations, fallbacks, ok = [], [], 0
            for seed in range(20):
                targets = estimate_targets(sample_demonstrations(expert, count, seed).states)
                result = irl_msd(dynamics, task.initial_mean, task.initial_cov, targets,
                                 MsdOptions(sigma0_sq=1e4, ignore_velocities=ignore_velocities,
                                            max_iterations=2000, step=step))
                ok += result.converged
                iterations.append(result.iterations)
                fallbacks.append(sum(result.history['fallback']))
            total += 20
            converged += ok
            label = 'positions' if ignore_velocities else 'full state'
            print(f'N={count:3d} {label:10s}: {ok}/20 converged, iterations median '
                  f'{int(np.median(iterations))} (max {max(iterations)}), runs with '
                  f'fallback steps {sum(f > 0 for f in fallbacks)}/20', flush=True)
    print(f'total: {converged}/{total} converged')
    return 0 if converged == total else 1


if __name__ == '__main__':
    raise SystemExit(main())
