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
How far rounding-level changes of its targets move MaxCausalEnt-IRL's unconverged answer.

On the built-in task, for each seed: the targets of ``--demonstrations`` sampled
demonstrations, and the same with every covariance entry scaled by ``1 + 1e-15 z``
(``z ~ N(0, 1)``, symmetrised: a change of the size rounding makes) ``--perturbations``
times; MaxCausalEnt-IRL's expected-reward gap after ``--iterations`` (the suite's 500)
with full-state matching for each, the accepted steps, and the spread of the gaps
relative to the unperturbed one.  The suite's MaxCausalEnt-IRL records change by this
much whenever anything upstream changes in its last bit (MSD's do not: see README,
evaluation suite).

    python benchmarks/maxent_sensitivity.py
"""

import argparse

from irl_msd_ros.core.containers import GaussianSequence, symmetrize
from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.inference import solve
from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.core.targets import estimate_targets
from irl_msd_ros.core.task import DEFAULT_TASK
import numpy as np


def gaps(seed: int, demonstrations: int, perturbations: int, iterations: int,
         rng: np.random.Generator) -> tuple[list, list]:
    """Return the gaps and accepted steps: unperturbed first, then each perturbation."""
    task = DEFAULT_TASK
    expert = make_expert(task)
    true_reward = task.true_reward()
    config = SolverConfig.from_mapping({'method': 'maxcausalent', 'matching': 'full',
                                        'max_iterations': iterations})
    targets = estimate_targets(sample_demonstrations(expert, demonstrations,
                                                     seed=seed).states)
    found, accepted = [], []
    for trial in range(perturbations + 1):
        cov = targets.cov
        if trial:
            cov = symmetrize(cov * (1.0 + 1e-15 * rng.standard_normal(cov.shape)))
        result = solve(task, GaussianSequence(targets.mean, cov, targets.samples), config,
                       true_reward=true_reward)
        reward = result.history['expected_true_reward'][-1]
        found.append(abs(expert.expected_reward - reward) / abs(expert.expected_reward))
        accepted.append(int(sum(result.history['accepted'][1:])))   # [0]: the start
    return found, accepted


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seeds', type=int, default=3)
    parser.add_argument('--demonstrations', type=int, default=7)
    parser.add_argument('--perturbations', type=int, default=3)
    parser.add_argument('--iterations', type=int, default=500)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    for seed in range(args.seeds):
        found, accepted = gaps(seed, args.demonstrations, args.perturbations,
                               args.iterations, rng)
        spread = (max(found) - min(found)) / found[0]
        print(f'seed {seed}: gap {100 * found[0]:.3f}% unperturbed, perturbed '
              + ', '.join(f'{100 * gap:.3f}%' for gap in found[1:])
              + f'; spread {100 * spread:.2f}% of the gap; accepted steps '
              + ', '.join(str(count) for count in accepted))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
