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
The thesis' evaluation (chapter 5) re-run on this implementation: the experiments.

:func:`compute` runs every experiment on the default task (known expert statistics,
section 5.1 of the thesis, and 20 seeded sets of 7 demonstrations, seeds 0..19, section
5.2) with the thesis' solver settings (:data:`THESIS_SOLVER`) and returns plain, JSON-ready
records: curves are a list of records carrying their ``method`` and ``sigma0_sq``
(:func:`find_curve` looks one up), never dictionaries keyed by formatted numbers.
Expected rewards are those of the deterministic optimal controller of the learned reward,
scored on the *true* reward (closed form, no sampling), as in the thesis.
"""


from dataclasses import asdict, dataclass, replace
import platform
import time

from irl_msd_ros.core.expert import Expert, make_expert, sample_demonstrations
from irl_msd_ros.core.extraction import extract_goals, reading_stride
from irl_msd_ros.core.irl_msd import irl_msd
from irl_msd_ros.core.lqg import hard_backward_pass, state_marginals
from irl_msd_ros.core.maxent_irl import maxent_irl
from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.core.targets import estimate_targets
from irl_msd_ros.core.task import DEFAULT_TASK, Task
import numpy as np

# The thesis' numbers (chapter 5), for comparison only.
THESIS = {
    'table_5_1': {'steps': [23, 24, 25, 26, 27, 48, 49, 50],
                  'actual': [0, 0, 10, 0, 0, 0, 0, 20],
                  'msd-reg': [4.1, 7.4, 9.9893, 11.5, 12.2, 17.9, 19, 19.9991],
                  'maxcausalent': [1.2e5, -174.6, 238.8, 12.2, 10.5, 7.4e3, -7.9e5, 891]},
    'table_5_2': {'matching velocities': (-90884, 24974),
                  'ignoring velocities': (-69314, 10583),
                  'expert demonstrations': (-67418, 26437)},
    'table_5_3': {'msd-reg': [112.1, 5.1, 10.1015, 4.6, 111.9, -11.3, -119.1, 20.7220],
                  'maxcausalent': [1.2e4, 31.9, 13.4, 65.8, 41.2, 3.6, 35.5, 43.1]},
}
TABLE_STEPS = THESIS['table_5_1']['steps']   # 1-based, as in the thesis
WINDOWS = ((20, 27), (45, 50))               # steps shown around the via points (Fig 5.6)
ACL_FIGURE_SIGMA = 10.0   # MSD-ACL's sigma0^2 in Figures 5.3 and 5.4, as in the thesis
FULL_BUDGET = 1e-300      # a tolerance that never stops a run: fixed iteration budgets
THESIS_SOLVER = {'matching': 'full', 'exact_mean': False, 'clip': 'hard', 'clip_level': 1e-9,
                 'tolerance': 1e-8, 'sigma0_sq': 1e4, 'support': 'all', 'acl_step': 1.0}
"""Algorithm 1 as the thesis runs it: the coupled iteration on the full state with the
eigenvalue floor (``docs/math.md`` sections 6-7), MSD-ACL's literal step ``acl_step = 1``;
MSD-REG takes the adaptive step."""


def thesis_config(method: str = 'msd-reg', **values) -> SolverConfig:
    """Return the thesis' solver settings with ``values`` on top."""
    defaults = dict(THESIS_SOLVER)
    if method == 'msd-reg':
        defaults['step'] = 'adaptive'
    elif method == 'maxcausalent':
        defaults = {'tolerance': 1e-8, 'matching': 'full'}
    return SolverConfig.from_mapping({**defaults, 'method': method, **values})


@dataclass(frozen=True)
class ReportConfig:
    """How much to run; :meth:`quick` is a small version for tests."""

    sets: int = 20
    samples: int = 7
    reg_sigmas: tuple = (1e3, 1e4, 1e5)
    acl_sigmas: tuple = (1.0, 10.0, 100.0, 1e3, 1e4, 1e5)
    known_iterations: int = 5000
    """MSD iterations on known statistics (the thesis shows 5000)."""
    maxent_iterations: int = 10000
    """MaxCausalEnt-IRL iterations on known statistics (the thesis shows 10,000)."""
    sample_iterations: int = 1000
    """MSD-REG, MSD-ACL and MaxCausalEnt-IRL iterations per sample set (Table 5.2: 1000)."""
    table_sigma: float = 1e4
    """sigma0^2 of the MSD-REG goals of Tables 5.1 and 5.3 and of Table 5.2."""

    @classmethod
    def quick(cls) -> 'ReportConfig':
        return cls(sets=3, reg_sigmas=(1e4,), acl_sigmas=(ACL_FIGURE_SIGMA, 1000.0),
                   known_iterations=30,
                   maxent_iterations=60, sample_iterations=20)


def gap_of(value: float, expert: float) -> float:
    """Relative shortfall of an expected reward against the expert's (0.05 = 5% worse)."""
    return (expert - value) / abs(expert)


def _padded(values, length: int) -> list:
    """Return a per-iteration curve of exactly ``length`` entries (held at its last value)."""
    values = list(values)[:length]
    return values + [values[-1]] * (length - len(values))


def _timed_msd(task: Task, targets, options: SolverConfig, *, prefix: int = 50,
               repeats: int = 5):
    """
    Run without scoring; return (result, wall seconds at each accepted iterate).

    The first ``prefix`` iterates take milliseconds, where one scheduler hiccup on a shared
    machine doubles the time: they are re-run ``repeats`` times and the fastest kept.
    """
    def timed(opts):
        stamps = []
        started = time.perf_counter()
        result = irl_msd(task.dynamics(), task.initial_mean, task.initial_cov, targets, opts,
                         projection=task.projection,
                         callback=lambda i, record: stamps.append(time.perf_counter() -
                                                                  started))
        return result, np.asarray(stamps)

    result, stamps = timed(options)
    short = replace(options, max_iterations=min(prefix, options.iteration_limit))
    for _ in range(repeats):
        _, again = timed(short)
        n = min(len(again), len(stamps))
        stamps[:n] = np.minimum(stamps[:n], again[:n])
    return result, np.maximum.accumulate(stamps).tolist()


def _timed_maxent(task: Task, targets, options: SolverConfig):
    stamps = [0.0]
    started = time.perf_counter()
    result = maxent_irl(task.dynamics(), task.initial_mean, task.initial_cov, targets,
                        np.diag(task.action_cost), options,
                        callback=lambda i, record: stamps.append(time.perf_counter() - started))
    return result, stamps


def _scored_msd(task: Task, targets, options: SolverConfig):
    return irl_msd(task.dynamics(), task.initial_mean, task.initial_cov, targets, options,
                   projection=task.projection, true_reward=task.true_reward())


def _scored_maxent(task: Task, targets, options: SolverConfig):
    return maxent_irl(task.dynamics(), task.initial_mean, task.initial_cov, targets,
                      np.diag(task.action_cost), options, true_reward=task.true_reward())


def controller_distribution(task: Task, reward) -> dict:
    """First task-space coordinate (mean, 2 sd) under the hard controller of ``reward``."""
    policy = hard_backward_pass(task.dynamics(), reward).policy
    marginals = state_marginals(task.dynamics(), policy, task.initial_mean, task.initial_cov)
    return _task_space_first(task, marginals.mean, marginals.cov)


def _task_space_first(task: Task, mean, cov) -> dict:
    row = task.projection[0]
    joints = task.joints
    m = mean[:, :joints] @ row
    v = np.einsum('i,tij,j->t', row, cov[:, :joints, :joints], row)
    return {'mean': m.tolist(), 'two_sd': (2 * np.sqrt(np.maximum(v, 0))).tolist()}


def _goal_rows(task: Task, state_cost, state_linear, targets) -> dict:
    """
    First task-space goal coordinate and two weights of it per step.

    The goals are the thesis' ``R^+ r / 2`` at every step (goal threshold 0, measured from
    the demonstrated mean: ``docs/math.md`` section 8).  ``weight`` is ``R^TS[0, 0]`` with
    the velocity maximised out (what the package reports); ``weight_position_block`` maps
    the plain position block ``R_xx`` to task space.  They differ when the reward sits on
    ``x + c v`` (a predictive reward): a rank-deficient ``R`` whose velocity can cancel any
    position error has zero weight in the first sense and a large one in the second.
    """
    goals = extract_goals(state_cost, state_linear, task.projection, targets.mean,
                          targets.cov, threshold=0.0, reach=None,
                          stride=reading_stride(task.dt))
    pinv = np.linalg.pinv(task.projection)
    joints = task.joints
    block = np.einsum('ji,tjk,kl->til', pinv, state_cost[:, :joints, :joints], pinv)
    return {'goal': goals.goals_task[:, 0].tolist(),
            'weight': goals.weights_task[:, 0, 0].tolist(),
            'weight_position_block': block[:, 0, 0].tolist(),
            'critical_steps': [int(t) for t in goals.critical_steps]}


def sparsity(weights, via_steps) -> float:
    """Smallest via-point weight over the median |weight| of all other steps."""
    weights = np.asarray(weights)
    via = [s - 1 for s in via_steps]
    others = np.delete(weights, via)
    return float(min(weights[via]) / max(np.median(np.abs(others)), 1e-300))


def via_share(weights, via_steps) -> float:
    """Share of the total |weight| that sits on the via-point steps themselves."""
    weights = np.abs(np.asarray(weights))
    return float(weights[[s - 1 for s in via_steps]].sum() / max(weights.sum(), 1e-300))


def known_statistics(task: Task, expert: Expert, config: ReportConfig, log) -> dict:
    """Section 5.1: the expert's exact state marginals are the targets."""
    targets = expert.marginals
    out = {'curves': [], 'distributions': {}, 'goals': {}}
    length = config.known_iterations + 1
    runs = [('msd-reg', s, thesis_config('msd-reg', sigma0_sq=s,
                                         max_iterations=config.known_iterations))
            for s in config.reg_sigmas]
    # MSD-ACL runs its whole budget, as in the thesis: its stopping rule (relative change
    # below the tolerance) fires while sigma0^2 = 1 is still improving slowly
    runs += [('msd-acl', s, thesis_config('msd-acl', sigma0_sq=s, tolerance=FULL_BUDGET,
                                          max_iterations=config.known_iterations))
             for s in config.acl_sigmas]
    for method, sigma, options in runs:
        log(f'known statistics: {method} sigma0^2={sigma:g}')
        scored = _scored_msd(task, targets, options)
        timed, stamps = _timed_msd(task, targets, options)
        out['curves'].append({
            'method': method, 'sigma0_sq': sigma, 'iterations': scored.iterations,
            'converged': scored.converged, 'status': scored.status,
            'fallbacks': int(sum(scored.history['fallback'])),
            'expected_true_reward': _padded(scored.history['expected_true_reward'], length),
            'seconds': stamps, 'ms_per_iteration': 1e3 * stamps[-1] / max(len(stamps) - 1, 1)})
        if method == 'msd-reg' and sigma == config.table_sigma:
            out['goals']['msd-reg'] = _goal_rows(task, scored.state_cost,
                                                 scored.state_linear, targets)
            out['distributions']['msd-reg final'] = controller_distribution(task, scored.reward)
        if method == 'msd-acl' and sigma == ACL_FIGURE_SIGMA:
            out['distributions']['msd-acl final'] = controller_distribution(task, scored.reward)
    # iteration 1, literal (the thesis' update): Fig 5.3's red curves
    for method, sigma in (('msd-reg', config.table_sigma), ('msd-acl', ACL_FIGURE_SIGMA)):
        first = irl_msd(task.dynamics(), task.initial_mean, task.initial_cov, targets,
                        thesis_config(method, sigma0_sq=sigma, step='literal',
                                      max_iterations=1), projection=task.projection)
        out['distributions'][f'{method} iteration 1'] = controller_distribution(task,
                                                                                first.reward)
    # the literal first MSD-REG update, the thesis' best iterate, per sigma0^2
    out['literal_iteration_1'] = []
    for sigma in sorted(set(config.reg_sigmas) | {1e3}):
        literal = _scored_msd(task, targets, thesis_config(sigma0_sq=sigma, step='literal',
                                                           max_iterations=1))
        goals = extract_goals(literal.state_cost, literal.state_linear, task.projection,
                              targets.mean, targets.cov, threshold=0.0, reach=None,
                              stride=reading_stride(task.dt))
        out['literal_iteration_1'].append({
            'sigma0_sq': sigma,
            'gap': float(gap_of(literal.history['expected_true_reward'][1],
                                expert.expected_reward)),
            'goals': [float(goals.goals_task[s - 1, 0]) for s in
                      (v.step for v in task.via_points)]})

    log(f'known statistics: MaxCausalEnt-IRL, {config.maxent_iterations} iterations')
    maxent_options = thesis_config('maxcausalent', max_iterations=config.maxent_iterations,
                                   tolerance=FULL_BUDGET)
    scored = _scored_maxent(task, targets, maxent_options)
    timed, stamps = _timed_maxent(task, targets, maxent_options)
    out['curves'].append({
        'method': 'maxcausalent', 'sigma0_sq': None, 'iterations': scored.iterations,
        'converged': scored.converged, 'status': scored.status, 'fallbacks': 0,
        'expected_true_reward': _padded(scored.history['expected_true_reward'],
                                        config.maxent_iterations + 1),
        'seconds': stamps, 'ms_per_iteration': 1e3 * stamps[-1] / max(len(stamps) - 1, 1)})
    out['goals']['maxcausalent'] = _goal_rows(task, scored.state_cost, scored.state_linear,
                                              targets)
    out['distributions']['maxcausalent final'] = controller_distribution(task, scored.reward)
    early = min(1000, config.maxent_iterations // 10 or 1)
    partial = maxent_irl(task.dynamics(), task.initial_mean, task.initial_cov, targets,
                         np.diag(task.action_cost),
                         thesis_config('maxcausalent', max_iterations=early,
                                       tolerance=FULL_BUDGET))
    out['distributions']['maxcausalent early'] = controller_distribution(task,
                                                                         partial.reward)
    out['maxent_early_iterations'] = early
    out['distributions']['expert'] = _task_space_first(task, expert.marginals.mean,
                                                       expert.marginals.cov)
    out['time_to_target'] = _time_to_target(out['curves'], expert.expected_reward)
    return out


def find_curve(curves: list, method: str, sigma0_sq: float | None = None) -> dict:
    """Return the curve of ``method`` (at ``sigma0_sq``) from a list of curve records."""
    for curve in curves:
        if curve['method'] == method and (sigma0_sq is None or
                                          curve['sigma0_sq'] == sigma0_sq):
            return curve
    raise KeyError(f'no curve of {method} at sigma0^2 = {sigma0_sq}')


def curve_label(curve: dict) -> str:
    """Return ``'msd-acl sigma0^2=10'`` (or the method alone for MaxCausalEnt-IRL)."""
    if curve['sigma0_sq'] is None:
        return curve['method']
    return f"{curve['method']} sigma0^2={curve['sigma0_sq']:g}"


def _time_to_target(curves: list, expert_value: float) -> dict:
    """Wall time to MaxCausalEnt-IRL's final gap, per MSD run, and the speedups."""
    maxent = find_curve(curves, 'maxcausalent')
    values = np.asarray(maxent['expected_true_reward'])
    target = abs(gap_of(values[-1], expert_value))

    def seconds_to(curve):
        gaps = np.abs(gap_of(np.asarray(curve['expected_true_reward']), expert_value))
        hits = np.flatnonzero(gaps <= target)
        if not hits.size or hits[0] >= len(curve['seconds']):
            return None, None
        return int(hits[0]), float(curve['seconds'][hits[0]])

    base_iteration, base_seconds = seconds_to(maxent)
    out = {'target_gap': float(target), 'maxcausalent': {'iteration': base_iteration,
                                                         'seconds': base_seconds},
           'runs': []}
    for curve in curves:
        if curve['method'] == 'maxcausalent':
            continue
        iteration, seconds = seconds_to(curve)
        out['runs'].append({
            'method': curve['method'], 'sigma0_sq': curve['sigma0_sq'],
            'iteration': iteration, 'seconds': seconds,
            'speedup': (base_seconds / seconds if seconds and base_seconds else None)})
    return out


def from_samples(task: Task, expert: Expert, config: ReportConfig, log) -> dict:
    """Section 5.2: targets estimated from ``config.sets`` seeded sets of 7 demonstrations."""
    true_reward = task.true_reward()
    length = config.sample_iterations + 1
    out = {'seeds': list(range(config.sets)), 'samples': config.samples}
    curves = {'msd-acl full': [], 'msd-acl positions': [], 'maxcausalent': []}
    table = {'matching velocities': [], 'ignoring velocities': [], 'expert demonstrations': [],
             'maxcausalent': []}
    goals = {'msd-reg positions': [], 'msd-reg full': [], 'maxcausalent': []}
    weights = {key: [] for key in goals}
    blocks = {key: [] for key in goals}
    maxent_status = []
    for seed in out['seeds']:
        log(f'samples: set {seed + 1}/{config.sets}')
        demos = sample_demonstrations(expert, config.samples, seed=seed)
        targets = estimate_targets(demos.states)
        table['expert demonstrations'].append(
            float(true_reward.evaluate(demos.states, demos.actions).sum(axis=1).mean()))
        if seed == 0:
            out['set_0_estimate'] = _task_space_first(task, targets.mean, targets.cov)
            row = task.projection[0]
            out['set_0_trajectories'] = (demos.states[:, :, :task.joints] @ row).tolist()
        for name, positions in (('full', False), ('positions', True)):
            result = _scored_msd(task, targets, thesis_config(
                sigma0_sq=config.table_sigma, matching='positions' if positions else 'full',
                max_iterations=config.sample_iterations))
            label = 'ignoring velocities' if positions else 'matching velocities'
            table[label].append(result.history['expected_true_reward'][-1])
            rows = _goal_rows(task, result.state_cost, result.state_linear, targets)
            goals[f'msd-reg {name}'].append(rows['goal'])
            weights[f'msd-reg {name}'].append(rows['weight'])
            blocks[f'msd-reg {name}'].append(rows['weight_position_block'])
        for name, positions, sigma in (('full', False, 10.0), ('positions', True, 1.0)):
            result = _scored_msd(task, targets, thesis_config(
                'msd-acl', sigma0_sq=sigma, matching='positions' if positions else 'full',
                tolerance=FULL_BUDGET, max_iterations=config.sample_iterations))
            curves[f'msd-acl {name}'].append(_padded(result.history['expected_true_reward'],
                                                     length))
        result = _scored_maxent(task, targets, thesis_config(
            'maxcausalent', max_iterations=config.sample_iterations, tolerance=FULL_BUDGET))
        maxent_status.append(result.status)
        curves['maxcausalent'].append(_padded(result.history['expected_true_reward'], length))
        table['maxcausalent'].append(result.history['expected_true_reward'][-1])
        rows = _goal_rows(task, result.state_cost, result.state_linear, targets)
        goals['maxcausalent'].append(rows['goal'])
        weights['maxcausalent'].append(rows['weight'])
        blocks['maxcausalent'].append(rows['weight_position_block'])

    def mean_2sd(values):
        values = np.asarray(values, dtype=float)
        return {'mean': float(values.mean()), 'two_sd': float(2 * values.std(ddof=1))
                if values.size > 1 else 0.0}

    out['table_5_2'] = {key: mean_2sd(v) for key, v in table.items()}
    out['curves'] = {key: {'mean': np.mean(v, axis=0).tolist(),
                           'two_sd': (2 * np.std(v, axis=0, ddof=1)).tolist()
                           if len(v) > 1 else [0.0] * length}
                     for key, v in curves.items()}
    out['goals'] = {key: {'mean': np.mean(v, axis=0).tolist(),
                          'median': np.median(v, axis=0).tolist(),
                          'two_sd': (2 * np.std(v, axis=0, ddof=1)).tolist()
                          if len(v) > 1 else [0.0] * task.horizon,
                          'weight_median': np.median(weights[key], axis=0).tolist(),
                          'weight_position_block_median':
                              np.median(blocks[key], axis=0).tolist()}
                    for key, v in goals.items()}
    out['maxent_status'] = {status: maxent_status.count(status)
                            for status in sorted(set(maxent_status))}
    # timing for Fig 5.8's wall-time axis: one set, unscored
    targets = estimate_targets(sample_demonstrations(expert, config.samples, seed=0).states)
    _, acl = _timed_msd(task, targets, thesis_config('msd-acl', sigma0_sq=10.0,
                                                     tolerance=FULL_BUDGET,
                                                     max_iterations=config.sample_iterations))
    _, maxent = _timed_maxent(task, targets, thesis_config(
        'maxcausalent', max_iterations=config.sample_iterations, tolerance=FULL_BUDGET))
    out['ms_per_iteration'] = {'msd-acl full': 1e3 * acl[-1] / max(len(acl) - 1, 1),
                               'maxcausalent': 1e3 * maxent[-1] / max(len(maxent) - 1, 1)}
    return out


def compute(config: ReportConfig = ReportConfig(), task: Task = DEFAULT_TASK,
            log=print) -> dict:
    """Run every experiment; return JSON-ready numbers and curves."""
    started = time.perf_counter()
    expert = make_expert(task)
    data = {'config': asdict(config), 'thesis': THESIS,
            'machine': {'python': platform.python_version(), 'numpy': np.__version__,
                        'processor': platform.processor() or platform.machine()},
            'expert_expected_reward': expert.expected_reward,
            'via_steps': [int(v.step) for v in task.via_points],
            'known': known_statistics(task, expert, config, log),
            'samples': from_samples(task, expert, config, log)}
    data['seconds'] = time.perf_counter() - started
    return data
