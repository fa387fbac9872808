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
learned weights there are comparable to the via point's (docs/math.md section 3,
"Noise of the soft policy").  This script solves every suite task (or ``--tasks``) on
its exact statistics (``count 0`` of the suite) for a list of ``alpha`` values with
``sigma0^2`` chosen so that ``H`` stays at ``--action-cost``, and prints the gap and
iterations; ``--demos N`` solves ``--seeds`` seeded sets of ``N`` demonstrations instead
(the suite's sets); ``--set NAME=VALUE`` changes another option of every solve (a step
rule, an iteration limit).  ``--explain TASK`` prints, per ``alpha``, where the gap of
that task's exact-statistics solve comes from: the learned weight at step 3 against the
first via point's, and the action spent before it by the learned controller and by the
expert.  About 25 s for exact statistics and four values of ``alpha``, 2 minutes for
``--demos 20`` and two.

    python benchmarks/policy_noise_bias.py
    python benchmarks/policy_noise_bias.py --alpha 1 0.01 --demos 20 --matching positions
    python benchmarks/policy_noise_bias.py --explain gen-01 --alpha 1 0.1
    python benchmarks/policy_noise_bias.py --explain gen-205 --set support=critical

A task outside the suite is named by its generator seed (``gen-205``).
"""

import argparse
from concurrent.futures import ProcessPoolExecutor
from functools import partial

from irl_msd_ros.cli import parse_overrides
from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.inference import solve, summarize, targets_from_states
from irl_msd_ros.core.lqg import expected_rewards, state_marginals
from irl_msd_ros.core.options import BY_NAME, MATCHINGS, SolverConfig
from irl_msd_ros.core.results import hard_controller_scores, relative_gap
from irl_msd_ros.core.task import DEFAULT_TASK
from irl_msd_ros.evaluation.suite import demonstration_seed
from irl_msd_ros.evaluation.tasks import named_task, suite_tasks
import numpy as np

DEFAULT_ACTION_COST = BY_NAME['alpha'].default / (
    2.0 * SolverConfig().reference_variance(DEFAULT_TASK.dynamics()))
"""The built-in task's default ``H = alpha / (2 sigma0^2)`` (5e-6), held for every task."""


def configs(alphas, action_cost: float, matching: str,
            overrides: dict) -> list[SolverConfig]:
    """
    One MSD-REG configuration per ``alpha``, each with ``alpha / (2 sigma0^2) = H``.

    The bias measured here is that of matching every step's covariance (``support =
    'all'``, the thesis' objective) unless ``overrides`` say otherwise.
    """
    return [SolverConfig.from_mapping({'support': 'all', **overrides, 'matching': matching,
                                       'alpha': alpha,
                                       'sigma0_sq': alpha / (2.0 * action_cost)})
            for alpha in alphas]


def explain(suite_task, config: SolverConfig) -> str:
    """Weight at step 3 over the first via point's, and the action spent before it."""
    task = suite_task.task
    expert = make_expert(task)
    result = solve(task, expert.marginals, config)
    weights = summarize(task, expert.marginals, result, config).weight_trace
    via = task.via_points[0].step
    hard = result.policy.deterministic()
    marginals = state_marginals(task.dynamics(), hard, task.initial_mean, task.initial_cov)
    reward = task.true_reward()
    # before the first via point the true reward is the action cost alone
    learned = -expected_rewards(reward, marginals, hard)[:via - 1].sum()
    demonstrated = -expected_rewards(reward, expert.marginals, expert.policy)[:via - 1].sum()
    return (f'alpha {config.alpha:g}, sigma0^2 {config.sigma0_sq:g} ({result.status}, '
            f'{result.iterations} iterations): task-space weight at step 3 '
            f'{weights[2]:.3g}, at step {via} {weights[via - 1]:.3g} (ratio '
            f'{weights[2] / weights[via - 1]:.2f}); action cost before step {via}: learned '
            f'controller {learned:.3g}, expert {demonstrated:.3g}')


def gaps_of_task(suite_task, alphas, action_cost, matching, demos, seeds, overrides):
    """Per ``alpha``: the worst gap over the sets and the iteration range (negative: limit)."""
    task = suite_task.task
    expert = make_expert(task)
    if demos == 0:
        sets = [None]
    else:
        sets = [sample_demonstrations(expert, demos,
                                      demonstration_seed(suite_task.seed_name, seed)).states
                for seed in range(seeds)]
    rows = []
    for config in configs(alphas, action_cost, matching, overrides):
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
    parser.add_argument('--tasks', nargs='+',
                        help='suite task names, or gen-N for any generator seed N (default: '
                        'the suite)')
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        help='another solver option for every solve (repeatable)')
    parser.add_argument('--explain', metavar='TASK',
                        help='where the gap of one task comes from (exact statistics)')
    args = parser.parse_args(argv)
    overrides = parse_overrides(args.set)
    tasks = {suite_task.name: suite_task for suite_task in suite_tasks()}
    wanted = [args.explain] if args.explain else (args.tasks or list(tasks))
    for name in wanted:
        # a generated task outside the suite, by its generator seed (gen-205)
        if name not in tasks and name.startswith('gen-'):
            try:
                tasks[name] = named_task(name)
            except KeyError:
                pass               # refused below, with the suite's names
    unknown = sorted(set(wanted) - set(tasks))
    if unknown:
        parser.error(f'unknown task(s) {", ".join(unknown)}; the suite has '
                     f'{", ".join(tasks)}, and gen-N is the generated task of seed N')
    if args.explain:
        print(f'{args.explain}: {tasks[args.explain].description}')
        for config in configs(args.alpha, args.action_cost, args.matching, overrides):
            print(explain(tasks[args.explain], config))
        return 0
    run = partial(gaps_of_task, alphas=args.alpha, action_cost=args.action_cost,
                  matching=args.matching, demos=args.demos, seeds=args.seeds,
                  overrides=overrides)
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
        for name, rows in pool.map(run, [tasks[name] for name in wanted]):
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
