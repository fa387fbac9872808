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

Measures in one process, on known expert statistics:

1. the time per iteration of MSD-REG, MSD-ACL and MaxCausalEnt-IRL for
   ``(T, N_a)`` in ``--sizes`` (default: T in {50, 200, 1000} x N_a in {1, 3, 7}), over
   ``--iterations`` iterations at T = 50 and proportionally fewer for longer horizons;
2. on the default task, the iterations and wall time each method needs to get within 1%
   of the expert's expected reward, and within the gap MaxCausalEnt-IRL reaches after
   ``--maxent-iterations`` (default 10,000) iterations, with the ratios.

Writes a JSON (``--json``) and prints a table.  Timings exclude the scoring on the true
reward: the target iteration is found first, then that many iterations are re-run and
timed without scoring.
"""

import argparse
import json
import platform
import time

from irl_msd_ros.core.expert import make_expert
from irl_msd_ros.core.irl_msd import irl_msd, MsdOptions
from irl_msd_ros.core.maxent_irl import maxent_irl, MaxEntOptions
from irl_msd_ros.core.task import default_projection, DEFAULT_TASK, DEFAULT_TASK_DICT, \
    task_from_dict
import numpy as np

METHODS = {
    'msd-reg': {'method': 'msd-reg', 'sigma0_sq': 1e4},
    'msd-acl': {'method': 'msd-acl', 'sigma0_sq': 1e3},
    # with the re-centred clipping MSD-ACL is stable well above the thesis' sigma0^2
    # (docs/results: 5000 iterations at 1e4 and 1e5), and a larger one converges faster
    'msd-acl-1e5': {'method': 'msd-acl', 'sigma0_sq': 1e5},
}


def make_task(horizon: int, joints: int):
    """Return the default task scaled to ``horizon`` steps and ``joints`` joints."""
    data = dict(DEFAULT_TASK_DICT, horizon=horizon, joints=joints,
                initial_mean=[0.0] * (2 * joints),
                projection=default_projection(joints).tolist(),
                via_points=[{'step': horizon // 2, 'goal': [10.0, -5.0, 3.0], 'weight': 5e4},
                            {'step': horizon, 'goal': [20.0, 5.0, -4.0], 'weight': 5e4}])
    return task_from_dict(data)


def run(task, targets, method: str, iterations: int, *, score: bool = False):
    """Run ``iterations`` iterations (no early stop); return (result, seconds)."""
    dynamics = task.dynamics()
    true_reward = task.true_reward() if score else None
    started = time.perf_counter()
    if method == 'maxcausalent':
        result = maxent_irl(dynamics, task.initial_mean, task.initial_cov, targets,
                            np.diag(task.action_cost),
                            MaxEntOptions(max_iterations=iterations, tolerance=1e-300),
                            true_reward=true_reward)
    else:
        result = irl_msd(dynamics, task.initial_mean, task.initial_cov, targets,
                         MsdOptions(max_iterations=iterations, tolerance=1e-300,
                                    **METHODS[method]), true_reward=true_reward)
    return result, time.perf_counter() - started


def per_iteration(sizes, repeat_iterations: int) -> list:
    rows = []
    for horizon, joints in sizes:
        task = make_task(horizon, joints)
        targets = make_expert(task).marginals
        iterations = max(20, repeat_iterations * 50 // horizon)
        for method in ('msd-reg', 'msd-acl', 'maxcausalent'):
            run(task, targets, method, 2)  # warm-up
            result, seconds = run(task, targets, method, iterations)
            count = max(result.iterations, 1)
            rows.append({'horizon': horizon, 'joints': joints, 'method': method,
                         'iterations': result.iterations,
                         'ms_per_iteration': 1e3 * seconds / count})
            print(f'T={horizon:5d} N_a={joints}  {method:13s} '
                  f'{1e3 * seconds / count:8.3f} ms/iteration ({result.iterations} it.)',
                  flush=True)
    return rows


def first_reaching(history, expert_value: float, gap: float):
    values = np.asarray(history['expected_true_reward'])
    gaps = (expert_value - values) / abs(expert_value)
    hits = np.flatnonzero(np.abs(gaps) <= gap)
    return (int(hits[0]) if hits.size else None), gaps


def time_to_target(maxent_iterations: int, msd_iterations: int) -> dict:
    task = DEFAULT_TASK
    expert = make_expert(task)
    targets = expert.marginals
    out = {'expert_expected_reward': expert.expected_reward, 'methods': {}}
    scored = {}
    for method, iterations in (('maxcausalent', maxent_iterations),
                               ('msd-reg', msd_iterations), ('msd-acl', msd_iterations),
                               ('msd-acl-1e5', msd_iterations)):
        result, _ = run(task, targets, method, iterations, score=True)
        scored[method] = result
    _, maxent_gaps = first_reaching(scored['maxcausalent'].history, expert.expected_reward,
                                    0.0)
    maxent_final_gap = float(abs(maxent_gaps[-1]))
    out['maxent_gap_after_iterations'] = {'iterations': maxent_iterations,
                                          'gap': maxent_final_gap}
    for target_name, gap in (('1%', 0.01), ('maxent_final_gap', maxent_final_gap)):
        for method, result in scored.items():
            hit, gaps = first_reaching(result.history, expert.expected_reward, gap)
            entry = out['methods'].setdefault(method, {})
            if hit is None:
                entry[target_name] = {'iterations': None, 'seconds': None,
                                      'best_gap': float(np.min(np.abs(gaps)))}
                continue
            _, seconds = run(task, targets, method, max(hit, 1))
            # short runs are timed again (best of several) so that scheduler noise on a
            # shared machine does not decide the ratio
            for _ in range(min(20, int(0.5 / max(seconds, 1e-6)))):
                seconds = min(seconds, run(task, targets, method, max(hit, 1))[1])
            entry[target_name] = {'iterations': hit, 'seconds': seconds}
    for target_name in ('1%', 'maxent_final_gap'):
        base = out['methods']['maxcausalent'][target_name]['seconds']
        for method in ('msd-reg', 'msd-acl', 'msd-acl-1e5'):
            entry = out['methods'][method][target_name]
            if base is not None and entry['seconds']:
                entry['speedup_vs_maxcausalent'] = base / entry['seconds']
    return out


def profile_evaluation(task=DEFAULT_TASK, *, iterations: int = 1000,
                       repeat: int = 300) -> dict:
    """
    Where one MSD evaluation spends its time, in microseconds.

    The parts are timed at the iterate MSD-REG (sigma0^2 = 1e4) reaches after
    ``iterations`` iterations (its fixed point on the default task).  ``reference_terms``
    is recomputed every iteration by MSD-ACL only.
    """
    from irl_msd_ros.core import irl_msd as msd
    from irl_msd_ros.core.lqg import soft_backward_pass, state_marginals
    dynamics = task.dynamics()
    n, m, T = task.n_state, task.joints, task.horizon
    keep = np.arange(n)
    marginals_q = make_expert(task).marginals
    targets = msd._prepare_targets(marginals_q, keep, 1e-9)
    result = irl_msd(dynamics, task.initial_mean, task.initial_cov, marginals_q,
                     MsdOptions(sigma0_sq=1e4, max_iterations=iterations))
    reference = msd.reference_policy(T, n, m, 1e4)
    terms = msd.reference_terms(reference, 1.0, n)
    reward, policy, marginals = result.reward, result.policy, result.marginals
    S, lin, c = msd.state_terms(targets, marginals)
    parts = {
        'backward_pass': lambda: soft_backward_pass(dynamics, reward, 1.0),
        'forward_pass': lambda: state_marginals(dynamics, policy, task.initial_mean,
                                                task.initial_cov),
        'new_state_terms': lambda: msd.state_terms(targets, marginals),
        'build_reward': lambda: msd.build_reward(S, lin, c, keep, terms, n),
        'objective': lambda: msd._objective_parts(targets, marginals, policy, terms),
        'reference_terms': lambda: msd.reference_terms(policy, 1.0, n),
    }
    out = {}
    for name, function in parts.items():
        started = time.perf_counter()
        for _ in range(repeat):
            function()
        out[name] = 1e6 * (time.perf_counter() - started) / repeat
    steps = np.asarray(result.history['step'][1:])
    out['adaptive_iterations'] = result.iterations
    out['adaptive_mean_step'] = float(steps.mean())
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--sizes', default=','.join(f'{t}x{j}' for t in (50, 200, 1000)
                                                    for j in (1, 3, 7)),
                        help='comma-separated TxN_a pairs')
    parser.add_argument('--iterations', type=int, default=200,
                        help='iterations per timing run')
    parser.add_argument('--maxent-iterations', type=int, default=10000)
    parser.add_argument('--msd-iterations', type=int, default=1000)
    parser.add_argument('--json', default='benchmarks/results_core.json')
    args = parser.parse_args(argv)
    sizes = [tuple(int(v) for v in item.split('x')) for item in args.sizes.split(',')]
    report = {'machine': {'python': platform.python_version(), 'numpy': np.__version__,
                          'processor': platform.processor() or platform.machine()},
              'per_iteration': per_iteration(sizes, args.iterations)}
    report['profile_us'] = profile = profile_evaluation()
    report['profile_us_1000x7'] = long = profile_evaluation(make_task(1000, 7),
                                                            iterations=20, repeat=10)
    print('\none MSD evaluation (microseconds): default task | T=1000, N_a=7 (after 20 '
          'iterations)')
    for name, value in profile.items():
        print(f'  {name:22s} {value:10.1f} | {long[name]:10.1f}')
    report['time_to_target'] = target = time_to_target(args.maxent_iterations,
                                                       args.msd_iterations)
    print(f'\nMaxCausalEnt-IRL gap after {args.maxent_iterations} iterations: '
          f"{100 * target['maxent_gap_after_iterations']['gap']:.3f}%")
    for name in ('1%', 'maxent_final_gap'):
        print(f'\ntime to reach {name}:')
        for method, entry in target['methods'].items():
            cell = entry[name]
            if cell['iterations'] is None:
                print(f"  {method:13s} not reached (best gap {100 * cell['best_gap']:.3f}%)")
                continue
            ratio = cell.get('speedup_vs_maxcausalent')
            extra = f', {ratio:.0f}x faster than maxcausalent' if ratio else ''
            print(f"  {method:13s} {cell['iterations']:6d} iterations {cell['seconds']:9.3f} s"
                  f'{extra}')
    with open(args.json, 'w', encoding='utf-8') as stream:
        json.dump(report, stream, indent=1)
    print(f'\nwrote {args.json}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
