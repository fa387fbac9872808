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
MSD-REG's bias on exact statistics against the temperature, at a fixed action cost.

MSD-REG's learned action cost is ``H = alpha / (2 sigma0^2)`` and its soft policy's
action noise ``(alpha/2) Q_aa^{-1}`` is at most ``sigma0^2`` (the reference policy's,
where the reward has no curvature).  The suite's demonstrator is a deterministic LQG
controller, so every bit of that noise is noise the demonstrations do not have, and the
learner buys it back with state cost: at the default (``alpha = 1``,
``sigma0^2 = 1e5``) ``dt^2 sigma0^2`` is 1000 velocity units per step against 0.3-3 of
dynamics noise, and on a long stretch without via points (gen-01, gen-09, gen-10) the
learned weights there are as large as the via point's (docs/math.md section 3,
"Noise of the soft policy").  This script solves every suite task on its exact
statistics (``count 0`` of the suite) for a list of ``alpha`` values with ``sigma0^2``
chosen so that ``H`` stays at ``--action-cost``, and prints the gap and iterations;
``--demos N`` solves ``--seeds`` seeded sets of ``N`` demonstrations instead (the suite's
sets).  About 2 minutes for exact statistics, 5 for ``--demos 20``.

    python benchmarks/policy_noise_bias.py
    python benchmarks/policy_noise_bias.py --alpha 1 0.01 --demos 20 --matching positions
"""

import argparse
from concurrent.futures import ProcessPoolExecutor
from functools import partial

from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.inference import solve, targets_from_states
from irl_msd_ros.core.options import BY_NAME, MATCHINGS, SolverConfig
from irl_msd_ros.core.results import hard_controller_scores, relative_gap
from irl_msd_ros.evaluation.suite import demonstration_seed
from irl_msd_ros.evaluation.tasks import suite_tasks
import numpy as np

DEFAULT_ACTION_COST = BY_NAME['alpha'].default / (2.0 * BY_NAME['sigma0_sq'].default)


def configs(alphas, action_cost: float, matching: str) -> list[SolverConfig]:
    """One MSD-REG configuration per ``alpha``, each with ``alpha / (2 sigma0^2) = H``."""
    return [SolverConfig(matching=matching, alpha=alpha,
                         sigma0_sq=alpha / (2.0 * action_cost)) for alpha in alphas]


def gaps_of_task(suite_task, alphas, action_cost, matching, demos, seeds):
    """Per ``alpha``: the worst gap over the sets and the iteration range (negative: limit)."""
    task = suite_task.task
    expert = make_expert(task)
    if demos == 0:
        sets = [None]
    else:
        sets = [sample_demonstrations(expert, demos,
                                      demonstration_seed(suite_task.name, seed)).states
                for seed in range(seeds)]
    rows = []
    for config in configs(alphas, action_cost, matching):
        gaps, iterations = [], []
        for states in sets:
            targets = expert.marginals if states is None else \
                targets_from_states(states, config)
            result = solve(task, targets, config)
            value = hard_controller_scores(task.dynamics(), result.policy,
                                           [task.true_reward()], task.initial_mean,
                                           task.initial_cov)[0]
            gaps.append(relative_gap(value, expert.expected_reward))
            converged = result.status == 'converged'
            iterations.append(result.iterations if converged else -result.iterations)
        rows.append((max(gaps), min(iterations, key=abs), max(iterations, key=abs),
                     all(i > 0 for i in iterations)))
    return suite_task.name, rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--alpha', type=float, nargs='+', default=[1.0, 0.1, 0.01])
    parser.add_argument('--action-cost', type=float, default=DEFAULT_ACTION_COST,
                        help='H = alpha / (2 sigma0^2), held fixed (default: the '
                        "defaults' %(default)g)")
    parser.add_argument('--matching', choices=MATCHINGS, default=BY_NAME['matching'].default)
    parser.add_argument('--demos', type=int, default=0,
                        help='0 = exact statistics (default)')
    parser.add_argument('--seeds', type=int, default=4)
    parser.add_argument('--jobs', type=int, default=2)
    args = parser.parse_args(argv)
    run = partial(gaps_of_task, alphas=args.alpha, action_cost=args.action_cost,
                  matching=args.matching, demos=args.demos, seeds=args.seeds)
    what = 'exact statistics' if args.demos == 0 else \
        f'{args.demos} demonstrations, worst of {args.seeds} seeds'
    print(f'MSD-REG, {args.matching} matching, {what}, H = {args.action_cost:g}')
    print('worst gap (iterations; a minus sign: stopped at the iteration limit)')
    header = ' | '.join(f'alpha {a:g}, sigma0^2 {a / (2 * args.action_cost):g}'
                        for a in args.alpha)
    print(f'| task | {header} |')
    print('|---' * (len(args.alpha) + 1) + '|')
    worst = np.zeros(len(args.alpha))
    all_converged = np.ones(len(args.alpha), dtype=bool)
    with ProcessPoolExecutor(args.jobs) as pool:
        for name, rows in pool.map(run, suite_tasks()):
            cells = []
            for j, (gap, low, high, converged) in enumerate(rows):
                worst[j] = max(worst[j], gap)
                all_converged[j] &= converged
                span = f'{low}' if low == high else f'{low}..{high}'
                cells.append(f'{100 * gap:.1f}% ({span})')
            print(f'| {name} | ' + ' | '.join(cells) + ' |', flush=True)
    print('| worst | ' + ' | '.join(
        f'{100 * w:.1f}%{"" if c else ", not all converged"}'
        for w, c in zip(worst, all_converged)) + ' |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
