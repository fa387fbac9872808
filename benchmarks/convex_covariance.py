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
MSD-REG's covariance part as a convex program, solved by an interior-point solver.

With the mean part solved exactly (the split formulation, docs/math.md section 5) what
MSD-REG still minimises over the feedback gains ``K_t`` and the policy noise
``Sigma_pi,t`` is

    J_cov = sum_{t>=2} 1/2 [tr(Sigma_q~^{-1} D Sigma_t D') - log|D Sigma_t D'|]
          + alpha/2 sum_{t<T} [(tr Sigma_pi,t + tr K_t Sigma_t K_t') / sigma0^2 - log|Sigma_pi,t|]

subject to ``Sigma_{t+1} = (A + B K_t) Sigma_t (A + B K_t)' + B Sigma_pi,t B' + Sigma_dyn``.
In ``U_t = K_t Sigma_t`` and ``Y_t >= U_t Sigma_t^{-1} U_t'`` (an LMI: ``[[Y, U], [U', Sigma]]``
positive semi-definite) the dynamics are linear,
``Sigma_{t+1} = A Sigma A' + A U' B' + B U A' + B (Y + Sigma_pi) B' + Sigma_dyn``, and the
objective is linear plus ``-log det`` terms, so the program is convex.  The relaxation is
tight: a slack ``Y - U Sigma^{-1} U'`` acts as extra policy noise of the same action power
and less entropy, so at the optimum ``K = U Sigma^{-1}`` is a policy and no policy does
better.  The fixed-point iteration's answer must therefore be this program's optimum.

The program is written in scaled variables (``Sigma_t = C_t Sigma^_t C_t'`` with ``C_t`` the
Cholesky factor of the demonstrated state covariance, actions in units of ``sigma0``):
unscaled, the covariances span ten orders of magnitude and the solvers stop at
objectives 0.3% (Clarabel) to 8% (SCS) above the fixed point's.

This is a reference, not a solver of the product: cvxpy builds the program in a few
seconds and Clarabel's generic interior-point method solves it in about as long, against
milliseconds for the fixed point, and it fails or is inaccurate on some sampled problems.
Beside it the script runs the ascent on the program's concave dual in the state cost
(:mod:`irl_msd_ros.core.covariance_dual`, L-BFGS), which needs one backward and one
forward pass per trial.  What it measures is whether the fixed point finds the optimum,
and what a solver that does not slow down as ``alpha`` falls (the map's stiffness,
``benchmarks/map_spectrum.py``) would give.  Prints, per ``alpha`` (with ``sigma0^2`` so
that the action cost ``alpha / (2 sigma0^2)`` stays at the default's) and per answer
(fixed point, dual ascent, program): status, iterations, seconds, ``J_cov``, the hard
controller's gap to the expert, the relative distance of the gains from the fixed
point's and, for the dual, the smallest eigenvalue of its state cost (negative: the
unconstrained optimum is indefinite where the product clips).

    python benchmarks/convex_covariance.py --task builtin --alpha 1 0.1 0.01
    python benchmarks/convex_covariance.py --task gen-01 --demos 20 --seed 0 --alpha 1 0.1
    python benchmarks/convex_covariance.py --task all --demos 20 --seed 0 1 2 3 --jobs 2
        --matching positions --alpha 1 0.1 0.01 --no-program       (one command line)
"""

import argparse
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
import time

import cvxpy as cp
from irl_msd_ros.core.containers import LinearGaussianPolicy
from irl_msd_ros.core.covariance_dual import covariance_objective, maximise_covariance_dual
from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.inference import solve, targets_from_states
from irl_msd_ros.core.irl_msd import make_problem, SplitMsd
from irl_msd_ros.core.options import BY_NAME, MATCHINGS, SolverConfig
from irl_msd_ros.core.results import hard_controller_scores, relative_gap
from irl_msd_ros.core.targets import reachable_targets
from irl_msd_ros.core.task import DEFAULT_TASK
from irl_msd_ros.evaluation.suite import demonstration_seed
from irl_msd_ros.evaluation.tasks import suite_tasks
import numpy as np

DEFAULT_ACTION_COST = BY_NAME['alpha'].default / (
    2.0 * SolverConfig().reference_variance(DEFAULT_TASK.dynamics()))
"""The built-in task's default ``H = alpha / (2 sigma0^2)`` (5e-6), held for every task."""


@dataclass(frozen=True)
class ConvexAnswer:
    """The program's optimum as a policy."""

    K: np.ndarray
    """Feedback gains ``U_t Sigma_t^{-1}``, ``(T-1, m, n)``."""
    k: np.ndarray
    """Offsets that keep the mean on the exact mean part's path, ``(T-1, m)``."""
    policy_cov: np.ndarray
    """``Sigma_pi,t``, ``(T-1, m, m)``."""
    status: str
    seconds: float
    """Building and solving the program."""


def mean_path_offsets(problem: SplitMsd, K: np.ndarray) -> np.ndarray:
    """Return ``k_t = abar_t - K_t mu*_t``, which keeps the mean on the mean part's path."""
    return problem.mean_actions - np.einsum('tij,tj->ti', K, problem.mean_path[:-1])


def solve_program(problem: SplitMsd, scale_cov: np.ndarray,
                  solver: str = 'CLARABEL') -> ConvexAnswer:
    """
    Solve the covariance program (module docstring) of a split MSD-REG problem.

    :param scale_cov: per-step state covariances ``(T, n, n)`` that set the scale of
        ``Sigma_t`` (the demonstrated ones); step 1 is the fixed initial covariance.
    """
    started = time.perf_counter()
    dynamics = problem.dynamics
    A, B, noise = dynamics.A, dynamics.B, dynamics.noise
    T, n, m, D = problem.T, problem.n, problem.m, problem.D
    unit = np.sqrt(problem.sigma0_sq)
    scales = [np.eye(n)] + [
        np.linalg.cholesky(0.5 * (c + c.T) + 1e-12 * np.trace(c) * np.eye(n))
        for c in scale_cov[1:]]
    inverses = [np.linalg.inv(c) for c in scales]
    cov = [cp.Constant(problem.initial_cov)] + [
        cp.Variable((n, n), symmetric=True) for _ in range(T - 1)]
    U = [cp.Variable((m, n)) for _ in range(T - 1)]
    Y = [cp.Variable((m, m), symmetric=True) for _ in range(T - 1)]
    noise_pi = [cp.Variable((m, m), symmetric=True) for _ in range(T - 1)]
    constraints, objective = [], 0
    for t in range(T - 1):
        A_s = inverses[t + 1] @ A @ scales[t]
        B_s = unit * inverses[t + 1] @ B
        noise_s = inverses[t + 1] @ noise @ inverses[t + 1].T
        constraints.append(cov[t + 1] == A_s @ cov[t] @ A_s.T + A_s @ U[t].T @ B_s.T +
                           B_s @ U[t] @ A_s.T + B_s @ (Y[t] + noise_pi[t]) @ B_s.T +
                           0.5 * (noise_s + noise_s.T))
        constraints.append(cp.bmat([[Y[t], U[t]], [U[t].T, cov[t]]]) >> 0)
        # in units of sigma0 the action cost is tr(.) and log|Sigma_pi| shifts by a constant
        objective += 0.5 * problem.alpha * (cp.trace(noise_pi[t]) + cp.trace(Y[t]) -
                                            cp.log_det(noise_pi[t]))
    for t in range(1, T):
        M = D @ scales[t]
        matched = M @ cov[t] @ M.T
        objective += 0.5 * (cp.trace(problem.targets.precision[t] @ matched) -
                            cp.log_det(0.5 * (matched + matched.T)))
    program = cp.Problem(cp.Minimize(objective), constraints)
    program.solve(solver=solver)
    covariances = [problem.initial_cov] + [scales[t] @ cov[t].value @ scales[t].T
                                           for t in range(1, T)]
    K = np.array([unit * U[t].value @ scales[t].T @ np.linalg.pinv(covariances[t])
                  for t in range(T - 1)])
    policy_cov = np.array([problem.sigma0_sq * 0.5 * (v.value + v.value.T) for v in noise_pi])
    return ConvexAnswer(K, mean_path_offsets(problem, K), policy_cov, program.status,
                        time.perf_counter() - started)


def policy_of_state_cost(problem: SplitMsd, S: np.ndarray) -> LinearGaussianPolicy:
    """Return the soft policy of the state cost ``S``, its mean on the exact mean part's path."""
    policy, error = problem.soft_policy(problem.reference_af, S, problem.zero_linear)
    if policy is None:
        raise ValueError(error)
    K = policy[0]
    return LinearGaussianPolicy(K, mean_path_offsets(problem, K), policy[2])


def compare(task, targets, config: SolverConfig, *, program: bool = True) -> dict:
    """
    Solve one problem three ways: the product's fixed point, the dual ascent, the program.

    Returns, per answer, its ``J_cov``, the hard controller's gap to the expert, the
    seconds taken and its status (the program's ``None`` without ``program``).
    """
    expert = make_expert(task)
    # the targets the product's solve works on (it raises covariances below the noise);
    # solve() itself gets the given ones, so that it runs exactly as in the product
    reachable = reachable_targets(targets, task.dynamics())
    problem = make_problem(task.dynamics(), task.initial_mean, task.initial_cov, reachable,
                           config, None, task.projection)
    if not isinstance(problem, SplitMsd):
        raise ValueError('the program is the split formulation: MSD-REG with exact_mean')

    def scored(policy: LinearGaussianPolicy, status: str, seconds: float, **extra) -> dict:
        value = hard_controller_scores(task.dynamics(), policy, [task.true_reward()],
                                       task.initial_mean, task.initial_cov)[0]
        return dict(extra, status=status, seconds=seconds,
                    objective=covariance_objective(problem, np.asarray(policy.K),
                                                   np.asarray(policy.cov)),
                    gap=relative_gap(value, expert.expected_reward),
                    K=np.asarray(policy.K))

    started = time.perf_counter()
    result = solve(task, targets, config)
    row = {'alpha': config.alpha,
           'fixed': scored(result.policy, result.status, time.perf_counter() - started,
                           iterations=result.iterations)}
    started = time.perf_counter()
    ascent = maximise_covariance_dual(problem, tolerance=config.tolerance,
                                      max_iterations=config.iteration_limit)
    seconds = time.perf_counter() - started
    row['dual'] = scored(policy_of_state_cost(problem, ascent.S), ascent.status, seconds,
                         iterations=ascent.iterations, evaluations=ascent.evaluations,
                         value=ascent.value,
                         smallest=float(np.linalg.eigvalsh(ascent.S[1:]).min()))
    row['program'] = None
    if program:
        try:
            answer = solve_program(problem, reachable.cov)
            row['program'] = scored(LinearGaussianPolicy(answer.K, answer.k,
                                                         answer.policy_cov),
                                    answer.status, answer.seconds)
        except cp.error.SolverError as error:
            # Clarabel gives up on some sampled problems (gen-09, arm7 from 20 samples)
            row['program'] = {'status': f'failed ({error})'}
    return row


def describe(name: str, answer: dict | None, reference: np.ndarray) -> str:
    """One answer of :func:`compare` as text."""
    if answer is None:
        return f'{name}: not run'
    if 'objective' not in answer:
        return f"{name}: {answer['status']}"
    work = ''
    if 'iterations' in answer:
        work = f", {answer['iterations']} iterations"
    if 'evaluations' in answer:
        work += f" ({answer['evaluations']} passes)"
    text = (f"{name}: {answer['status']}{work}, {answer['seconds']:.2f} s, J_cov "
            f"{answer['objective']:.6f}, gap {100 * answer['gap']:.2f}%")
    if answer['K'] is not reference:
        difference = np.linalg.norm(answer['K'] - reference) / np.linalg.norm(reference)
        text += f", gains {difference:.1e} from the fixed point's"
    if 'smallest' in answer:
        text += f", smallest eigenvalue of S {answer['smallest']:.1e}"
    return text


NAMES = {'fixed': 'fixed point', 'dual': 'dual ascent', 'program': 'program'}


def solves_of_set(task_name: str, seed: int, args) -> tuple[str, list[str], list[dict]]:
    """Every ``alpha`` on one task and set: the printed lines and the rows (no gains)."""
    task = {s.name: s for s in suite_tasks()}[task_name].task
    expert = make_expert(task)
    states = None if args.demos == 0 else sample_demonstrations(
        expert, args.demos, demonstration_seed(task_name, seed)).states
    data = 'exact statistics' if states is None else \
        f'{args.demos} demonstrations, seed {seed}'
    lines = [f'{task_name}, {data}, {args.matching} matching, action cost '
             f'{args.action_cost:g}']
    rows = []
    for alpha in args.alpha:
        # the dual is that of the objective matching every step's covariance
        config = SolverConfig.from_mapping({
            'matching': args.matching, 'alpha': alpha, 'support': 'all',
            'sigma0_sq': alpha / (2.0 * args.action_cost),
            'max_iterations': args.max_iterations})
        targets = expert.marginals if states is None else targets_from_states(states, config)
        row = compare(task, targets, config, program=not args.no_program)
        reference = row['fixed']['K']
        lines.append(f'alpha {alpha:g}:')
        lines.extend('  ' + describe(NAMES[name], row[name], reference) for name in NAMES)
        for answer in (row['fixed'], row['dual'], row['program']):
            if answer is not None:
                answer.pop('K', None)
        rows.append(row)
    return task_name, lines, rows


def summary(results: list, alphas) -> str:
    """Markdown: per task and ``alpha``, worst gap and iteration range of both methods."""
    out = ['| task | alpha | fixed point: worst gap | iterations | not converged | '
           'dual ascent: worst gap | iterations | not converged | dual J_cov lower |',
           '|---|---|---|---|---|---|---|---|---|']
    by_task = {}
    for task_name, _, rows in results:
        by_task.setdefault(task_name, []).append(rows)
    for task_name, sets in by_task.items():
        for index, alpha in enumerate(alphas):
            cells = []
            for name in ('fixed', 'dual'):
                answers = [rows[index][name] for rows in sets]
                iterations = [a['iterations'] for a in answers]
                cells += [f"{100 * max(a['gap'] for a in answers):.1f}%",
                          f'{min(iterations)}-{max(iterations)}',
                          str(sum(a['status'] != 'converged' for a in answers))]
            lower = sum(rows[index]['dual']['objective'] < rows[index]['fixed']['objective']
                        for rows in sets)
            out.append(f'| {task_name} | {alpha:g} | ' + ' | '.join(cells) +
                       f' | {lower}/{len(sets)} |')
    return '\n'.join(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--task', nargs='+', default=['builtin'],
                        help="suite task names ('all': every one)")
    parser.add_argument('--alpha', type=float, nargs='+', default=[1.0, 0.1])
    parser.add_argument('--action-cost', type=float, default=DEFAULT_ACTION_COST)
    parser.add_argument('--matching', choices=MATCHINGS, default=BY_NAME['matching'].default)
    parser.add_argument('--demos', type=int, default=0, help='0 = exact statistics')
    parser.add_argument('--seed', type=int, nargs='+', default=[0],
                        help="the suite's seeds of the sets")
    parser.add_argument('--max-iterations', type=int, default=3000,
                        help='of the fixed point and of the dual ascent')
    parser.add_argument('--no-program', action='store_true',
                        help='skip the cvxpy program (seconds to minutes per solve)')
    parser.add_argument('--jobs', type=int, default=1)
    args = parser.parse_args(argv)
    names = [s.name for s in suite_tasks()]
    wanted = names if args.task == ['all'] else args.task
    unknown = sorted(set(wanted) - set(names))
    if unknown:
        parser.error(f'unknown task(s) {", ".join(unknown)}; the suite has {", ".join(names)}')
    jobs = [(name, seed) for name in wanted for seed in args.seed]
    with ProcessPoolExecutor(max_workers=max(args.jobs, 1)) as pool:
        results = list(pool.map(solves_of_set, *zip(*jobs), [args] * len(jobs)))
    for _, lines, _ in results:
        print('\n'.join(lines))
    if len(jobs) > 1:
        print()
        print(summary(results, args.alpha))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
