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
The spectrum of MSD-REG's fixed-point map at its solution, against the temperature.

MSD-REG iterates ``S <- F(S)`` (docs/math.md section 5).  How fast any step rule can
converge is set by the linearisation ``dF/dS`` at the fixed point: a damped step
``S + beta (F(S) - S)`` contracts only for ``beta`` below ``min 2 Re(1 - lambda) /
|1 - lambda|^2`` over its eigenvalues ``lambda`` (``2 / (1 - lambda_min)`` for a real
spectrum).  This script solves one suite task (exact statistics, or ``--demos N`` of
the suite's seeded sets) for each ``alpha`` at a fixed action cost ``H = alpha / (2
sigma0^2)``, as ``policy_noise_bias.py`` does, builds ``dF/dS`` at the solution by
forward differences on the symmetric entries of ``S_2..S_T`` (one evaluation per
entry), and prints its most negative and its largest real eigenvalue, that damping
limit and the iterations the default rule (Anderson) needed.  Measured: 4 s for the
built-in task and three values of ``alpha``; 11 s for gen-10 with 20 demonstrations and
positions matching (678 entries).

    python benchmarks/map_spectrum.py --task gen-10 --demos 20 --seed 2 --alpha 1 0.1
"""

import argparse
from dataclasses import dataclass

from irl_msd_ros.cli import parse_overrides
from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.inference import solve, targets_from_states
from irl_msd_ros.core.irl_msd import make_problem
from irl_msd_ros.core.options import BY_NAME, MATCHINGS, SolverConfig
from irl_msd_ros.core.targets import reachable_targets
from irl_msd_ros.core.task import DEFAULT_TASK
from irl_msd_ros.evaluation.suite import demonstration_seed
from irl_msd_ros.evaluation.tasks import suite_tasks
import numpy as np

DEFAULT_ACTION_COST = BY_NAME['alpha'].default / (
    2.0 * SolverConfig().reference_variance(DEFAULT_TASK.dynamics()))
"""The built-in task's default ``H = alpha / (2 sigma0^2)`` (5e-6), held for every task."""
RELATIVE_STEP = 1e-7


@dataclass
class Spectrum:
    """The linearised map at a solve's last iterate."""

    status: str
    iterations: int
    residual: float            # |F(S) - S| / |F(S)| at the point
    eigenvalues: np.ndarray    # of dF/dS, ascending real part

    @property
    def damping_limit(self) -> float:
        """Largest ``beta`` for which the damped map contracts (0 if none does)."""
        mu = 1.0 - self.eigenvalues
        if np.any(mu.real <= 0.0):
            return 0.0
        return float(np.min(2.0 * mu.real / np.abs(mu) ** 2))


class SymmetricCoordinates:
    """The upper-triangle entries of ``S_2..S_T``: the free coordinates of the map."""

    def __init__(self, horizon: int, size: int):
        self.T, self.k = horizon, size
        self.rows, self.cols = np.triu_indices(size)

    def vector(self, theta: np.ndarray) -> np.ndarray:
        """Return the free entries ``((T-1) k (k+1)/2,)`` of ``theta`` ``(T k k,)``."""
        S = theta.reshape(self.T, self.k, self.k)
        return S[1:, self.rows, self.cols].ravel()

    def matrices(self, x: np.ndarray) -> np.ndarray:
        """Return ``theta`` ``(T k k,)`` of the free entries: ``S_1 = 0``, symmetric."""
        S = np.zeros((self.T, self.k, self.k))
        entries = x.reshape(self.T - 1, -1)
        S[1:, self.rows, self.cols] = entries
        S[1:, self.cols, self.rows] = entries
        return S.ravel()


def linearised_map(problem, theta: np.ndarray) -> tuple[np.ndarray, SymmetricCoordinates]:
    """Forward-difference ``dF/dS`` at ``theta`` in the symmetric coordinates."""
    coords = SymmetricCoordinates(problem.T, problem.k)
    base = problem.evaluate(theta)
    if base.error:
        raise ValueError(f'the point cannot be evaluated: {base.error}')
    x = coords.vector(theta)
    image = coords.vector(base.proposal)
    # entries differ by orders of magnitude (via points against flat stretches): each
    # gets a step relative to itself, with a floor relative to the largest one
    floor = 1e-4 * max(float(np.abs(x).max()), 1e-12)
    jacobian = np.empty((x.size, x.size))
    for column in range(x.size):
        h = RELATIVE_STEP * max(abs(x[column]), floor)
        shifted = x.copy()
        shifted[column] += h
        trial = problem.evaluate(coords.matrices(shifted))
        if trial.error:
            raise ValueError(f'a shifted point cannot be evaluated: {trial.error}')
        jacobian[:, column] = (coords.vector(trial.proposal) - image) / h
    return jacobian, coords


def targets_of(suite_task, demos: int, seed: int, config: SolverConfig):
    """Exact statistics (``demos`` 0) or the suite's seeded set of ``demos``."""
    expert = make_expert(suite_task.task)
    if demos == 0:
        return expert.marginals
    states = sample_demonstrations(expert, demos,
                                   demonstration_seed(suite_task.seed_name, seed)).states
    return targets_from_states(states, config)


def solved_problem(task, targets, config: SolverConfig):
    """Solve; return the result, its MSD-REG problem and the last iterate ``theta``."""
    result = solve(task, targets, config)
    dynamics = task.dynamics()
    problem = make_problem(dynamics, task.initial_mean, task.initial_cov,
                           reachable_targets(targets, dynamics), config,
                           projection=task.projection)
    return result, problem, problem.initial_theta(result.warm_start)


def spectrum(suite_task, config: SolverConfig, demos: int = 0, seed: int = 0) -> Spectrum:
    """Solve with ``config`` and linearise the map at the last iterate."""
    targets = targets_of(suite_task, demos, seed, config)
    result, problem, theta = solved_problem(suite_task.task, targets, config)
    residual = problem.residual(problem.evaluate(theta))
    jacobian, _ = linearised_map(problem, theta)
    values = np.linalg.eigvals(jacobian)
    return Spectrum(result.status, result.iterations, residual,
                    values[np.argsort(values.real)])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--task', default='builtin', help='a suite task (default builtin)')
    parser.add_argument('--alpha', type=float, nargs='+', default=[1.0, 0.1])
    parser.add_argument('--action-cost', type=float, default=DEFAULT_ACTION_COST,
                        help="H = alpha / (2 sigma0^2), held fixed (default: the defaults' "
                        '%(default)g)')
    parser.add_argument('--matching', choices=MATCHINGS, default=BY_NAME['matching'].default)
    parser.add_argument('--demos', type=int, default=0, help='0 = exact statistics')
    parser.add_argument('--seed', type=int, default=0, help='which seeded set of --demos')
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        help='another solver option (repeatable)')
    args = parser.parse_args(argv)
    tasks = {suite_task.name: suite_task for suite_task in suite_tasks()}
    if args.task not in tasks:
        parser.error(f'unknown task {args.task}; the suite has {", ".join(tasks)}')
    overrides = parse_overrides(args.set)
    what = 'exact statistics' if args.demos == 0 else \
        f'{args.demos} demonstrations, seed {args.seed}'
    print(f'{args.task}, MSD-REG, {args.matching} matching, {what}, '
          f'H = {args.action_cost:g}')
    print('| alpha | sigma0^2 | solve | residual | most negative eigenvalue | '
          'largest real part | damping limit |')
    print('|---|---|---|---|---|---|---|')
    for alpha in args.alpha:
        # the map of the objective matching every step's covariance unless overridden
        config = SolverConfig.from_mapping(dict(
            {'support': 'all', **overrides}, method='msd-reg', matching=args.matching, alpha=alpha,
            sigma0_sq=alpha / (2.0 * args.action_cost)))
        result = spectrum(tasks[args.task], config, args.demos, args.seed)
        low, high = result.eigenvalues[0], result.eigenvalues[-1]
        print(f'| {alpha:g} | {config.sigma0_sq:g} | {result.status}, '
              f'{result.iterations} iterations | {result.residual:.1e} | '
              f'{low.real:.4g} | {high.real:.4g} | {result.damping_limit:.3g} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
