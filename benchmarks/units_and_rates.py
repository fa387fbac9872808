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
Whether the answer changes with a task's units and its sampling rate.

A task in millimetres instead of metres (``rescaled``) is the same task: its expert has
the same expected reward, and an answer that changes with the units is the solver's
doing.  The same task sampled at a higher rate (``resampled``: the same times, noise and
action cost per second) is a finer model of it, which a robot running at 100 Hz gives.
This solves a task (default the built-in one) at every ``--scales`` and ``--rates`` with
the defaults and with ``--against`` (default ``sigma0_sq=100000``, the fixed default
before ac1a6ad), on exact statistics and on ``--seeds`` sets of ``--demos``
demonstrations, and prints the worst gap to the expert and the worst via-point goal error
of each.  About 20 s for the defaults (the 100 Hz task has 491 steps).

    python benchmarks/units_and_rates.py
    python benchmarks/units_and_rates.py --task arm7 --method msd-acl
    python benchmarks/units_and_rates.py --method maxcausalent --rates 10 --against ''

A task is one of the suite's by name or ``gen-N`` (the suite's generator, any seed).
"""

import argparse
import sys

from irl_msd_ros.cli import parse_overrides
from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.inference import solve, summarize, targets_from_states
from irl_msd_ros.core.options import MATCHINGS, METHODS, SolverConfig
from irl_msd_ros.evaluation.metrics import score
from irl_msd_ros.evaluation.suite import demonstration_seed
from irl_msd_ros.evaluation.tasks import named_task, resampled, rescaled
import numpy as np


def base_task(name: str):
    """Return the named task (module docstring); ``SystemExit`` with a message otherwise."""
    try:
        return named_task(name).task
    except KeyError as error:
        raise SystemExit(error.args[0]) from None


def variants(task, scales, rates) -> list[tuple[str, object]]:
    """``(label, task)`` for each scale (at the task's rate), then each rate (in its units)."""
    rows = [(f'lengths x{scale:g}', rescaled(task, scale)) for scale in scales]
    for rate in rates:
        dt = 1.0 / rate
        try:
            rows.append((f'{rate:g} Hz (T = {resampled(task, dt).horizon})',
                         resampled(task, dt)))
        except ValueError as error:
            raise SystemExit(f'--rates {rate:g}: {error}') from None
    return rows


def worst_scores(task, config: SolverConfig, demos: int, seeds: int,
                 name: str) -> tuple[tuple[float, float], tuple[float, float]]:
    """((gap, goal error) on exact statistics, the worst over the sampled sets)."""
    expert = make_expert(task)

    def one(targets):
        result = solve(task, targets, config)
        goals = summarize(task, targets, result, config) if result.reward is not None else None
        found = score(task, expert, result, goals, targets.mean, 0.0, 0.0)
        return found.gap, found.goal_error

    exact = one(expert.marginals)
    sampled = [one(targets_from_states(sample_demonstrations(
        expert, demos, demonstration_seed(name, seed)).states, config))
        for seed in range(seeds)]
    return exact, (max(g for g, _ in sampled), max(e for _, e in sampled))


def main(argv=None) -> int:
    """Print the table (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--task', default='builtin')
    parser.add_argument('--method', default='msd-reg', choices=METHODS)
    parser.add_argument('--matching', default='positions', choices=MATCHINGS)
    parser.add_argument('--scales', type=float, nargs='+', default=[1e-3, 1e-1, 1, 10, 1e3])
    parser.add_argument('--rates', type=float, nargs='*', default=[20, 50, 100],
                        help="sampling rates in Hz, each a whole multiple of the task's")
    parser.add_argument('--demos', type=int, default=20)
    parser.add_argument('--seeds', type=int, default=3)
    parser.add_argument('--against', default='sigma0_sq=100000',
                        help="options of the second column ('' for the defaults only)")
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        help='another option of every solve (e.g. max_iterations=500)')
    args = parser.parse_args(argv)
    common = dict(parse_overrides(args.set), method=args.method, matching=args.matching)
    configs = [('defaults', SolverConfig.from_mapping(common))]
    if args.against:
        against = parse_overrides(args.against.split(','))
        configs.append((args.against, SolverConfig.from_mapping({**common, **against})))
    task = base_task(args.task)
    print(f'{args.task}, {args.method}, {args.matching} matching; worst gap / worst goal '
          f'error, exact statistics and {args.seeds} sets of {args.demos} demonstrations')
    header = ' | '.join(f'{label}: exact | {label}: N = {args.demos}' for label, _ in configs)
    print(f'| task | {header} |')
    print('|---|' + '---|' * (2 * len(configs)))
    for label, variant in variants(task, args.scales, args.rates):
        cells = []
        for _, config in configs:
            for gap, error in worst_scores(variant, config, args.demos, args.seeds,
                                           args.task):
                cells.append(f'{100 * gap:.1f}% / {100 * error:.1f}%'
                             if np.isfinite(gap) else 'failed')
        print(f'| {label} | ' + ' | '.join(cells) + ' |', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
