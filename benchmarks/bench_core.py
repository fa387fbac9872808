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
Benchmark of the numerical core (a script, not a test): ``make bench``.

Prints, in one run, and writes ``--json``:

1. the machine's matrix-multiply rate (numpy, batched small matrices of the kernels'
   size and one large product);
2. per ``(T, N_a)``: the time per iteration (the slope between a short solve and the
   method's own, so that a solve's set-up, reported beside it, is not spread over its
   iterations, and iterations past convergence are not counted) and the
   time to a converged answer of every method under its defaults (known expert
   statistics); for MSD-REG the counted flops of
   one evaluation (``kernel_reference.evaluation_flops``) over its time, beside the
   matrix-multiply rates, and the same evaluation written in numpy (timed, checked equal);
3. the issue's case: 7 joints, T = 100, 30 demonstrations, positions only: a cold solve
   and warm-started online updates (iterations and time per update);
4. on the default task: MaxCausalEnt-IRL's gap after ``--maxent-iterations`` and the
   time MSD-REG / MSD-ACL need to reach it at sigma0^2 = 1e3 and 1e5, with the ratios
   (MSD-ACL also with the steps :data:`ACL_STEPS_SHOWN`), with the default matching and
   with the full state (:data:`RATIO_MATCHINGS`), each time the best of two alternations
   of the two methods (:func:`maxent_ratio`);
5. the kernels' compile cost in a fresh process (empty numba cache), their load time in
   a second process, and that second process's first solve against a warmed one.
"""

import argparse
import json
import os
from pathlib import Path
import platform
import subprocess
import sys
import tempfile
import time

from irl_msd_ros.core import kernels
from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.inference import solve, targets_from_states
from irl_msd_ros.core.irl_msd import make_problem
from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.core.task import default_projection, DEFAULT_TASK, DEFAULT_TASK_DICT, \
    task_from_dict
from irl_msd_ros.evaluation.tasks import arm7_task
import kernel_reference
import numpy as np

SIZES = ((50, 1), (50, 3), (50, 7), (200, 1), (200, 3), (200, 7), (500, 7), (1000, 1),
         (1000, 3), (1000, 7), (2000, 7))
METHODS = ('msd-reg', 'msd-acl', 'maxcausalent')
ACL_STEPS_SHOWN = (1.0, 3.0)
RATIO_MATCHINGS = {'maxent_ratio': None, 'maxent_ratio_full_state': 'full'}
"""Report keys of the MaxCausalEnt-IRL comparisons and their matching (``None``: the
default).  Full-state matching is the thesis' comparison (its Fig. 5.4), and the one the
ratio was first measured on (511x, when full was the default)."""
"""MSD-ACL steps timed against MaxCausalEnt-IRL besides the default: the thesis' (1) and
a larger one (3; on the suite's screen steps 2 and 4 made most tasks worse: README,
defaults)."""
CONVERGENCE_LIMITS = {'maxcausalent': 3000}
"""Iteration limit of the time-to-converged runs where the default (10,000) would take
hours at T = 1000; the status says whether the run converged."""


def make_task(horizon: int, joints: int):
    """Return the default task scaled to ``horizon`` steps and ``joints`` joints."""
    data = dict(DEFAULT_TASK_DICT, horizon=horizon, joints=joints,
                initial_mean=[0.0] * (2 * joints),
                projection=default_projection(joints).tolist(),
                via_points=[{'step': horizon // 2, 'goal': [10.0, -5.0, 3.0], 'weight': 5e4},
                            {'step': horizon, 'goal': [20.0, 5.0, -4.0], 'weight': 5e4}])
    return task_from_dict(data)


def best_of(function, repeat: int) -> float:
    """Return the fastest of ``repeat`` runs of ``function()``, in seconds."""
    best = np.inf
    for _ in range(repeat):
        started = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - started)
    return best


def matmul_rates() -> dict:
    """GFLOP/s of numpy's matmul: batched 22 x 22 (an arm's ``m + n + 1``) and 1024^2."""
    rng = np.random.default_rng(0)
    small = rng.standard_normal((2000, 22, 22))
    seconds = best_of(lambda: np.matmul(small, small), 20)
    large = rng.standard_normal((1024, 1024))
    seconds_large = best_of(lambda: large @ large, 5)
    return {'batched_22_gflops': 2 * 22 ** 3 * 2000 / seconds / 1e9,
            'large_1024_gflops': 2 * 1024 ** 3 / seconds_large / 1e9}


def run_method(task, targets, method: str, **values):
    config = SolverConfig.from_mapping({'method': method, **values})
    started = time.perf_counter()
    result = solve(task, targets, config)
    return result, time.perf_counter() - started


def iteration_cost(task, targets, method: str, iterations: int) -> dict:
    """
    Time per iteration and the set-up of one solve, from a short and a long run.

    ``ms_per_iteration`` is the slope between a solve of 2 iterations and the method's own
    solve, stopped by its tolerance or after ``iterations``: what one more iteration of a
    real solve costs (iterations past convergence cost about the same: on 2026-12-21
    MSD-REG's slope was 0.509 ms over its 13 real iterations and 0.527 over 100 without a
    stop at T = 50 / N_a = 3, 5.36 and 5.90 ms over 13 and 30 at T = 500 / N_a = 7).  A
    solve that stops within 4 iterations is timed over ``iterations`` without a stop.
    ``setup_ms`` is what a solve costs besides its iterations (the targets' checks, the
    covariance support, the exact mean, the final reward, policy and marginals): the
    2-iteration solve minus 2 slopes.  ``ms_per_iteration_with_setup`` divides the long
    solve, set-up included, by its iterations.  Each run is the best of 3.
    """
    def best(**values):
        runs = [run_method(task, targets, method, **values) for _ in range(3)]
        return runs[0][0].iterations, min(seconds for _, seconds in runs)

    run_method(task, targets, method, max_iterations=2, tolerance=1e-300)   # warm-up
    short_count, short = best(max_iterations=2, tolerance=1e-300)
    long_count, long = best(max_iterations=iterations)
    if long_count <= 4:
        long_count, long = best(max_iterations=iterations, tolerance=1e-300)
    slope = (long - short) / max(long_count - short_count, 1)
    return {'ms_per_iteration': 1e3 * slope,
            'setup_ms': 1e3 * max(short - short_count * slope, 0.0),
            'ms_per_iteration_with_setup': 1e3 * long / max(long_count, 1),
            'timed_iterations': long_count}


def evaluation_cost(task, targets, rates: dict) -> dict:
    """One MSD-REG evaluation at its fixed point: time, counted flops, numpy's time."""
    config = SolverConfig()
    result = solve(task, targets, config)
    problem = make_problem(task.dynamics(), task.initial_mean, task.initial_cov, targets,
                           config, None, task.projection)
    # the warm start stores the cost whitened (L_q' S L_q); the problem unwhitens it
    theta = problem.initial_theta(result.warm_start)
    evaluation = problem.evaluate(theta)
    repeat = max(3, int(200 * 50 / task.horizon / max(task.joints, 1)))
    seconds = best_of(lambda: problem.evaluate(theta), repeat)
    clipped = int(problem.covariance_terms(evaluation.payload[0])[3].sum())
    flops = kernel_reference.evaluation_flops(task.horizon, problem.transition,
                                              task.dynamics().B, problem.D, clipped)
    size = theta.size
    flops['anderson'] = kernel_reference.anderson_flops(size, config.anderson_depth)
    numpy_seconds = numpy_evaluation_seconds(problem, theta, max(1, repeat // 20))
    gflops = flops['total'] / seconds / 1e9
    return {'evaluation_ms': 1e3 * seconds, 'numpy_evaluation_ms': 1e3 * numpy_seconds,
            'numba_speedup': numpy_seconds / seconds, 'flops': flops,
            'clipped_steps': clipped, 'gflops': gflops,
            'fixed_point_residual': problem.residual(evaluation),
            'fraction_of_batched_matmul': gflops / rates['batched_22_gflops'],
            'fraction_of_large_matmul': gflops / rates['large_1024_gflops']}


def numpy_evaluation_seconds(problem, theta, repeat: int) -> float:
    """Time the numpy version of the evaluation's three passes; check it equals the kernels."""
    S = theta.reshape(problem.T, problem.k, problem.k)
    zero = np.zeros((problem.T, problem.k))
    d, t = problem.dynamics, problem.targets

    def passes():
        solution, policy_cov, _ = kernel_reference.numpy_backward(
            problem.reference_af, S, zero, problem.D, problem.transition, problem.m,
            problem.alpha)
        K = -solution[:, :, :problem.n]
        _, cov = kernel_reference.numpy_forward(d.A, d.B, d.b, d.noise, K,
                                                np.zeros((problem.T - 1, problem.m)),
                                                policy_cov, problem.initial_mean,
                                                problem.initial_cov)
        return kernel_reference.numpy_state_terms(cov, problem.D, t.chol, t.inv_chol,
                                                  problem.clip_level), cov
    numpy_terms, cov = passes()
    compiled = problem.covariance_terms(cov)[0]
    influenced = problem.influenced
    keep = influenced[:, :, None] * influenced[:, None, :] > 0
    difference = np.linalg.norm(np.where(keep, numpy_terms - compiled, 0.0))
    # S_t = (Sigma_q~^{-1} - Sigma_p~^{-1}) / 2 nearly cancels at the fixed point, so its
    # rounding is measured against the precisions it is the difference of (at T = 2000 /
    # N_a = 7: 6.6e-8 of them, 1.05e-6 of |S| itself; 3.6e-8 and 5.8e-7 before this
    # session's kernels)
    scale = np.linalg.norm(np.where(keep, t.precision, 0.0))
    assert difference <= 1e-6 * scale, 'numpy and kernels differ'
    return best_of(passes, repeat)


def grid(sizes, iterations: int, rates: dict, log) -> list:
    rows = []
    for horizon, joints in sizes:
        task = make_task(horizon, joints)
        targets = make_expert(task).marginals
        # the cap of the long run (a method that stops on its tolerance stops earlier):
        # non-stopping methods need enough iterations for the slope to rise above the
        # set-up's noise (at T = 1000 / N_a = 7 the set-up is about 5 iterations' worth)
        count = max(30, iterations * 50 // horizon)
        row = {'horizon': horizon, 'joints': joints, 'methods': {}}
        for method in METHODS:
            if method == 'maxcausalent' and horizon > 1000:
                continue
            entry = iteration_cost(task, targets, method, count)
            limit = CONVERGENCE_LIMITS.get(method, 0)
            if method != 'maxcausalent' or horizon <= 200:
                result, seconds = run_method(task, targets, method, max_iterations=limit)
                entry.update({'status': result.status, 'iterations': result.iterations,
                              'seconds_to_converged': seconds})
            row['methods'][method] = entry
        row['msd_reg_evaluation'] = evaluation_cost(task, targets, rates)
        rows.append(row)
        cost = row['msd_reg_evaluation']
        log(f'T={horizon:5d} N_a={joints}: ' + '; '.join(
            f"{m} {e['ms_per_iteration']:.3f} ms/it (set-up {e['setup_ms']:.1f} ms)" +
            (f", {e['status']} in {e['iterations']} it / {e['seconds_to_converged']:.3f} s"
             if 'status' in e else '') for m, e in row['methods'].items()) +
            f"; evaluation {cost['evaluation_ms']:.3f} ms = {cost['gflops']:.2f} GFLOP/s "
            f"({100 * cost['fraction_of_batched_matmul']:.1f}% of batched matmul), numpy "
            f"{cost['numpy_evaluation_ms']:.1f} ms ({cost['numba_speedup']:.0f}x)")
    return rows


def arm_case(count: int = 30, seed: int = 0) -> dict:
    """7 joints, T = 100, ``count`` demonstrations, positions only: cold and online."""
    task = arm7_task().task
    states = sample_demonstrations(make_expert(task), count, seed).states
    out = {}
    for matching in ('positions', 'task'):
        config = SolverConfig(matching=matching)
        targets = targets_from_states(states, config)
        solve(task, targets, config)   # warm-up
        started = time.perf_counter()
        result = solve(task, targets, config)
        cold = time.perf_counter() - started
        # online: one update per new demonstration, each from the last one's warm start
        warm, iterations, seconds, cold_iterations = None, [], [], []
        for n in range(2, count + 1):
            targets_n = targets_from_states(states[:n], config)
            started = time.perf_counter()
            update = solve(task, targets_n, config, warm_start=warm)
            seconds.append(time.perf_counter() - started)
            iterations.append(update.iterations)
            cold_iterations.append(solve(task, targets_n, config).iterations)
            warm = update.warm_start
        out[matching] = {'cold_seconds': cold, 'cold_iterations': result.iterations,
                         'converged': result.converged,
                         'update_iterations_median': float(np.median(iterations)),
                         'update_iterations_cold_median': float(np.median(cold_iterations)),
                         'update_ms_median': 1e3 * float(np.median(seconds)),
                         'update_ms_max': 1e3 * float(np.max(seconds))}
    return out


def maxent_ratio(maxent_iterations: int, matching: str | None = None,
                 rounds: int = 2) -> dict:
    """
    Time MSD's runs to MaxCausalEnt-IRL's final gap on the default task (same run).

    Every method with ``matching`` (``None``: the default), each with its defaults.  This
    host's speed drifts by up to 1.7x within seconds (a 6 ms solve took 10.5 ms for 160
    runs in a row, then 6.2 ms, on 2026-12-24), so a single MaxCausalEnt-IRL run against
    MSD's best of 5 moments later measures the drift as much as the methods: both are
    timed in ``rounds`` alternations (one MaxCausalEnt-IRL run, then every MSD run best of
    5), and each time is its best over the rounds (``maxent_seconds_runs``: every round).
    """
    task = DEFAULT_TASK
    expert = make_expert(task)
    targets = expert.marginals
    true_reward = task.true_reward()
    matched = {} if matching is None else {'matching': matching}

    def curve(values):
        config = SolverConfig.from_mapping({**values, **matched, 'tolerance': 1e-300})
        result = solve(task, targets, config, true_reward=true_reward)
        rewards = np.asarray(result.history['expected_true_reward'])
        return np.abs((expert.expected_reward - rewards) / expert.expected_reward)

    maxent = curve({'method': 'maxcausalent', 'max_iterations': maxent_iterations})
    goal = float(maxent[-1])
    out = {'matching': SolverConfig.from_mapping(matched).matching,
           'maxent_iterations': maxent_iterations, 'maxent_gap': goal, 'methods': {}}
    runs = [(method, sigma0_sq, {}) for method in ('msd-reg', 'msd-acl')
            for sigma0_sq in (1e3, 1e5)]
    # MSD-ACL's time to the gap is nearly inversely proportional to its step (docs/math.md
    # section 6): the thesis' step and a larger one beside the default, which the suite
    # chose; the targets read the defaults' rows only (``summary.py``: keys that end in
    # the sigma0^2)
    runs += [('msd-acl', 1e3, {'acl_step': step}) for step in ACL_STEPS_SHOWN
             if step != SolverConfig.from_mapping(matched).acl_step_in_effect]
    timed = {}
    for method, sigma0_sq, extra in runs:
        values = {'method': method, 'sigma0_sq': sigma0_sq, 'max_iterations': 1000,
                  **extra}
        gaps = curve(values)
        hits = np.flatnonzero(gaps <= goal)
        key = f'{method} sigma0^2={sigma0_sq:g}' + ''.join(
            f', {name}={value:g}' for name, value in extra.items())
        if not hits.size:
            out['methods'][key] = {'iterations': None, 'best_gap': float(gaps.min())}
            continue
        out['methods'][key] = {}                    # filled below, in this order
        timed[key] = {'method': method, 'sigma0_sq': sigma0_sq,
                      'max_iterations': max(int(hits[0]), 1), **extra}
    maxent_runs, best = [], {key: np.inf for key in timed}
    for _ in range(rounds):
        maxent_runs.append(run_method(task, targets, 'maxcausalent', **matched,
                                      max_iterations=maxent_iterations,
                                      tolerance=1e-300)[1])
        for key, values in timed.items():
            best[key] = min(best[key], best_of(lambda: run_method(
                task, targets, **values, tolerance=1e-300, **matched), 5))
    out['maxent_seconds'] = maxent_seconds = min(maxent_runs)
    out['maxent_seconds_runs'] = maxent_runs
    for key, values in timed.items():
        out['methods'][key].update(iterations=values['max_iterations'], seconds=best[key],
                                   ratio=maxent_seconds / best[key])
    return out


COMPILE_PROBE = """
import time
started = time.perf_counter()
from irl_msd_ros.core import kernels
kernels.warm_up()
warm_up = time.perf_counter() - started
from irl_msd_ros.core.expert import make_expert
from irl_msd_ros.core.inference import solve
from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.core.task import DEFAULT_TASK
targets = make_expert(DEFAULT_TASK).marginals
started = time.perf_counter()
solve(DEFAULT_TASK, targets, SolverConfig())
first = time.perf_counter() - started
started = time.perf_counter()
solve(DEFAULT_TASK, targets, SolverConfig())
print(warm_up, first, time.perf_counter() - started)
"""


def compile_cost() -> dict:
    """Fresh process, empty cache: compile; second process, same cache: load (seconds)."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        runs = []
        for _ in range(2):
            output = subprocess.run([sys.executable, '-c', COMPILE_PROBE], env=env,
                                    capture_output=True, text=True, check=True).stdout
            runs.append([float(v) for v in output.split()])
    (compile_s, first_cold, _), (load_s, first_second, warmed) = runs
    return {'first_process_warm_up_s': compile_s, 'first_process_first_solve_s': first_cold,
            'second_process_warm_up_s': load_s,
            'second_process_first_solve_s': first_second,
            'warmed_solve_s': warmed,
            'second_process_first_over_warmed': first_second / warmed}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--sizes', default=','.join(f'{t}x{j}' for t, j in SIZES),
                        help='comma-separated TxN_a pairs')
    parser.add_argument('--iterations', type=int, default=100,
                        help='iterations per timing run at T = 50 (fewer for longer T)')
    parser.add_argument('--maxent-iterations', type=int, default=10000)
    parser.add_argument('--json', default='benchmarks/results_core.json')
    args = parser.parse_args(argv)
    log = (lambda line: print(line, flush=True))
    sizes = [tuple(int(v) for v in item.split('x')) for item in args.sizes.split(',')]
    kernels.warm_up()
    rates = matmul_rates()
    log(f"numpy matmul: {rates['batched_22_gflops']:.2f} GFLOP/s batched 22x22, "
        f"{rates['large_1024_gflops']:.1f} GFLOP/s 1024x1024")
    report = {'machine': {'python': platform.python_version(), 'numpy': np.__version__,
                          'numba': __import__('numba').__version__,
                          'processor': platform.processor() or platform.machine(),
                          'cpus': os.cpu_count()},
              'matmul': rates, 'grid': grid(sizes, args.iterations, rates, log)}
    report['arm7_30_demonstrations'] = arm = arm_case()
    for matching, entry in arm.items():
        log(f"arm7, 30 demonstrations, {matching}: cold solve {1e3 * entry['cold_seconds']:.0f} "
            f"ms ({entry['cold_iterations']} iterations); online updates median "
            f"{entry['update_iterations_median']:.0f} iterations (cold "
            f"{entry['update_iterations_cold_median']:.0f}), {entry['update_ms_median']:.0f} "
            f"ms, max {entry['update_ms_max']:.0f} ms")
    for name, matching in RATIO_MATCHINGS.items():
        report[name] = ratio = maxent_ratio(args.maxent_iterations, matching)
        log(f"{ratio['matching']} matching: MaxCausalEnt-IRL after "
            f"{ratio['maxent_iterations']} iterations: gap {100 * ratio['maxent_gap']:.3f}% "
            f"in {ratio['maxent_seconds']:.1f} s")
        for key, entry in ratio['methods'].items():
            if entry['iterations'] is None:
                log(f"  {key}: never reaches it (best gap {100 * entry['best_gap']:.3f}%)")
            else:
                log(f"  {key}: {entry['iterations']} iterations, "
                    f"{1e3 * entry['seconds']:.1f} ms -> {entry['ratio']:.0f}x shorter")
    report['compile'] = cost = compile_cost()
    log(f"kernels: compile {cost['first_process_warm_up_s']:.1f} s in a fresh process, "
        f"load {cost['second_process_warm_up_s']:.2f} s in the next; its first solve "
        f"{1e3 * cost['second_process_first_solve_s']:.1f} ms vs "
        f"{1e3 * cost['warmed_solve_s']:.1f} ms warmed")
    Path(args.json).write_text(json.dumps(report, indent=1), encoding='utf-8')
    log(f'wrote {args.json}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
