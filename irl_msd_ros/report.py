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
The thesis' evaluation (chapter 5) re-run on this implementation: ``irl-msd reproduce``.

:func:`compute` runs every experiment and returns plain numbers (JSON-ready);
:func:`plot` draws the figures (matplotlib, the optional ``report`` extra);
:func:`write_readme` writes ``README.md`` comparing each number with the thesis'.

Everything runs on the default task (:data:`irl_msd_ros.core.task.DEFAULT_TASK`, the
thesis' task): known expert statistics (section 5.1 of the thesis) and 20 seeded sets of
7 demonstrations, seeds 0..19 (section 5.2), with the thesis' solver settings
(:data:`THESIS_SOLVER`).  Expected rewards are always those of
the deterministic optimal controller of the learned reward, scored on the *true* reward
(closed form, no sampling), as in the thesis.
"""

from dataclasses import asdict, dataclass, replace
import json
from pathlib import Path
import platform
import time

from irl_msd_ros.core.expert import Expert, make_expert, sample_demonstrations
from irl_msd_ros.core.extraction import extract_goals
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
                 'tolerance': 1e-8, 'sigma0_sq': 1e4}
"""Algorithm 1 as the thesis runs it: the coupled iteration on the full state with the
eigenvalue floor (``docs/math.md`` sections 6-7); MSD-REG takes the adaptive step."""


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


def _gap(value: float, expert: float) -> float:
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
                          targets.cov, threshold=0.0)
    pinv = np.linalg.pinv(task.projection)
    joints = task.joints
    block = np.einsum('ji,tjk,kl->til', pinv, state_cost[:, :joints, :joints], pinv)
    return {'goal': goals.goals_task[:, 0].tolist(),
            'weight': goals.weights_task[:, 0, 0].tolist(),
            'weight_position_block': block[:, 0, 0].tolist(),
            'critical_steps': [int(t) for t in goals.critical_steps]}


def _sparsity(weights, via_steps) -> float:
    """Smallest via-point weight over the median |weight| of all other steps."""
    weights = np.asarray(weights)
    via = [s - 1 for s in via_steps]
    others = np.delete(weights, via)
    return float(min(weights[via]) / max(np.median(np.abs(others)), 1e-300))


def _via_share(weights, via_steps) -> float:
    """Share of the total |weight| that sits on the via-point steps themselves."""
    weights = np.abs(np.asarray(weights))
    return float(weights[[s - 1 for s in via_steps]].sum() / max(weights.sum(), 1e-300))


def known_statistics(task: Task, expert: Expert, config: ReportConfig, log) -> dict:
    """Section 5.1: the expert's exact state marginals are the targets."""
    targets = expert.marginals
    out = {'curves': {}, 'distributions': {}, 'goals': {}}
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
        key = f'{method} {sigma:g}'
        out['curves'][key] = {
            'method': method, 'sigma0_sq': sigma, 'iterations': scored.iterations,
            'converged': scored.converged, 'status': scored.status,
            'fallbacks': int(sum(scored.history['fallback'])),
            'expected_true_reward': _padded(scored.history['expected_true_reward'], length),
            'seconds': stamps, 'ms_per_iteration': 1e3 * stamps[-1] / max(len(stamps) - 1, 1)}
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
    out['literal_iteration_1'] = {}
    for sigma in sorted(set(config.reg_sigmas) | {1e3}):
        literal = _scored_msd(task, targets, thesis_config(sigma0_sq=sigma, step='literal',
                                                           max_iterations=1))
        goals = extract_goals(literal.state_cost, literal.state_linear, task.projection,
                              targets.mean, targets.cov, threshold=0.0)
        out['literal_iteration_1'][f'{sigma:g}'] = {
            'gap': float(_gap(literal.history['expected_true_reward'][1],
                              expert.expected_reward)),
            'goals': [float(goals.goals_task[s - 1, 0]) for s in
                      (v.step for v in task.via_points)]}

    log(f'known statistics: MaxCausalEnt-IRL, {config.maxent_iterations} iterations')
    maxent_options = thesis_config('maxcausalent', max_iterations=config.maxent_iterations,
                                   tolerance=FULL_BUDGET)
    scored = _scored_maxent(task, targets, maxent_options)
    timed, stamps = _timed_maxent(task, targets, maxent_options)
    out['curves']['maxcausalent'] = {
        'method': 'maxcausalent', 'iterations': scored.iterations, 'status': scored.status,
        'expected_true_reward': _padded(scored.history['expected_true_reward'],
                                        config.maxent_iterations + 1),
        'seconds': stamps, 'ms_per_iteration': 1e3 * stamps[-1] / max(len(stamps) - 1, 1)}
    out['goals']['maxcausalent'] = _goal_rows(task, scored.state_cost, scored.state_linear,
                                              targets)
    out['distributions']['maxcausalent final'] = controller_distribution(task, scored.reward)
    early = min(1000, config.maxent_iterations // 10 or 1)
    partial = maxent_irl(task.dynamics(), task.initial_mean, task.initial_cov, targets,
                         np.diag(task.action_cost),
                         thesis_config('maxcausalent', max_iterations=early,
                                       tolerance=FULL_BUDGET))
    out['distributions'][f'maxcausalent {early}'] = controller_distribution(task,
                                                                            partial.reward)
    out['maxent_early_iterations'] = early
    out['distributions']['expert'] = _task_space_first(task, expert.marginals.mean,
                                                       expert.marginals.cov)
    out['time_to_target'] = _time_to_target(out['curves'], expert.expected_reward)
    return out


def _time_to_target(curves: dict, expert_value: float) -> dict:
    """Wall time to MaxCausalEnt-IRL's final gap, per MSD run, and the speedups."""
    maxent = curves['maxcausalent']
    values = np.asarray(maxent['expected_true_reward'])
    target = abs(_gap(values[-1], expert_value))

    def seconds_to(curve):
        gaps = np.abs(_gap(np.asarray(curve['expected_true_reward']), expert_value))
        hits = np.flatnonzero(gaps <= target)
        if not hits.size or hits[0] >= len(curve['seconds']):
            return None, None
        return int(hits[0]), float(curve['seconds'][hits[0]])

    base_iteration, base_seconds = seconds_to(maxent)
    out = {'target_gap': float(target), 'maxcausalent': {'iteration': base_iteration,
                                                         'seconds': base_seconds}}
    for key, curve in curves.items():
        if key == 'maxcausalent':
            continue
        iteration, seconds = seconds_to(curve)
        out[key] = {'iteration': iteration, 'seconds': seconds,
                    'speedup': (base_seconds / seconds if seconds and base_seconds else None)}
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


# --- figures ------------------------------------------------------------------------

FIGURES = {
    'fig_5_1_expert_distribution.png': 'Expert state distribution, true and 7-sample estimate',
    'fig_5_2_msd_convergence.png': 'MSD-REG and MSD-ACL: expected true reward vs iteration '
                                   'and wall time',
    'fig_5_3_msd_state_distributions.png': 'State distributions of the MSD controllers',
    'fig_5_4_acl_vs_maxent.png': 'MSD vs MaxCausalEnt-IRL, known statistics',
    'fig_5_5_maxent_state_distributions.png': 'State distributions of MaxCausalEnt-IRL',
    'fig_5_6_goals_known.png': 'Learned goals and weights around the via points, known '
                               'statistics',
    'fig_5_7_acl_samples.png': 'MSD-ACL from 7 samples, matching and ignoring velocities',
    'fig_5_8_acl_vs_maxent_samples.png': 'MSD-ACL vs MaxCausalEnt-IRL from 7 samples',
    'fig_5_9_goals_samples.png': 'Learned goals and weights around the via points, 7 samples',
}


def _cost_axis(ax, expert_value, label='expert'):
    """Plot the magnitude of the (negative) expected reward on a log axis: lower is better."""
    ax.axhline(-expert_value, color='black', lw=1, ls='--', label=label)
    ax.set_yscale('log')
    ax.set_ylabel('- expected true reward')
    ax.grid(True, which='both', alpha=0.3)


def _band(ax, x, dist, color, label):
    mean, sd = np.asarray(dist['mean']), np.asarray(dist['two_sd'])
    ax.plot(x, mean, color=color, lw=1.5, label=label)
    ax.fill_between(x, mean - sd, mean + sd, color=color, alpha=0.2)


def plot(data: dict, out: Path) -> list:
    """Draw every figure into ``out``; return the paths (needs matplotlib)."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot as plt

    out = Path(out)
    known, samples = data['known'], data['samples']
    expert_value = data['expert_expected_reward']
    horizon = len(known['distributions']['expert']['mean'])
    steps = np.arange(1, horizon + 1)
    written = []

    def save(fig, name):
        fig.suptitle(FIGURES[name], fontsize=11)
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        written.append(out / name)

    # 5.1
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
    _band(axes[0], steps, known['distributions']['expert'], 'black', 'true (2 sd)')
    _band(axes[1], steps, samples['set_0_estimate'], 'tab:blue', 'estimate (2 sd)')
    for trajectory in samples['set_0_trajectories']:
        axes[1].plot(steps, trajectory, color='gray', lw=0.6, alpha=0.7)
    axes[0].set_title('true distribution')
    axes[1].set_title(f"estimate from {samples['samples']} samples (set 0)")
    for ax in axes:
        ax.set_xlabel('time step')
        ax.legend(loc='upper left', fontsize=8)
    axes[0].set_ylabel('task-space x')
    save(fig, 'fig_5_1_expert_distribution.png')

    # 5.2: iteration and wall time, MSD-REG and MSD-ACL
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    for col, method in enumerate(('msd-reg', 'msd-acl')):
        for key, curve in known['curves'].items():
            if curve['method'] != method:
                continue
            values = -np.asarray(curve['expected_true_reward'])
            label = f"sigma0^2 = {curve['sigma0_sq']:g}"
            n = len(curve['seconds'])
            axes[0, col].plot(np.arange(len(values)), values, label=label)
            axes[1, col].plot(curve['seconds'], values[:n], label=label)
        axes[0, col].set_xscale('symlog', linthresh=10)
        axes[1, col].set_xscale('log')
        axes[0, col].set_xlabel('iteration')
        axes[1, col].set_xlabel('wall time (s)')
        for row in range(2):
            _cost_axis(axes[row, col], expert_value)
            axes[row, col].set_title(method.upper())
            axes[row, col].legend(fontsize=8)
    save(fig, 'fig_5_2_msd_convergence.png')

    # 5.3
    dists = known['distributions']
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
    for ax, method in zip(axes, ('msd-reg', 'msd-acl')):
        _band(ax, steps, dists['expert'], 'black', 'true reward')
        _band(ax, steps, dists[f'{method} iteration 1'], 'tab:red', 'iteration 1')
        _band(ax, steps, dists[f'{method} final'], 'tab:blue', 'final')
        ax.set_title(method.upper())
        ax.set_xlabel('time step')
        ax.legend(loc='upper left', fontsize=8)
    axes[0].set_ylabel('task-space x')
    save(fig, 'fig_5_3_msd_state_distributions.png')

    # 5.4: MSD vs MaxCausalEnt, iteration and wall time
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    chosen = list(dict.fromkeys([f'msd-acl {ACL_FIGURE_SIGMA:g}',
                                 f"msd-acl {max(data['config']['acl_sigmas']):g}"]))
    chosen += [f"msd-reg {data['config']['table_sigma']:g}"] + ['maxcausalent']
    for key in chosen:
        curve = known['curves'][key]
        values = -np.asarray(curve['expected_true_reward'])
        n = len(curve['seconds'])
        axes[0].plot(np.arange(len(values)), values, label=key)
        axes[1].plot(curve['seconds'], values[:n], label=key)
    axes[0].set_xscale('symlog', linthresh=10)
    axes[0].set_xlabel('iteration')
    axes[1].set_xscale('log')
    axes[1].set_xlabel('wall time (s)')
    for ax in axes:
        _cost_axis(ax, expert_value)
        ax.legend(fontsize=8)
    save(fig, 'fig_5_4_acl_vs_maxent.png')

    # 5.5
    fig, ax = plt.subplots(figsize=(6, 3.6))
    early = known['maxent_early_iterations']
    _band(ax, steps, dists['expert'], 'black', 'true reward')
    _band(ax, steps, dists[f'maxcausalent {early}'], 'tab:red', f'{early} iterations')
    _band(ax, steps, dists['maxcausalent final'], 'tab:blue',
          f"{data['config']['maxent_iterations']} iterations")
    ax.set_xlabel('time step')
    ax.set_ylabel('task-space x')
    ax.legend(loc='upper left', fontsize=8)
    save(fig, 'fig_5_5_maxent_state_distributions.png')

    # 5.6 and 5.9
    def goals_figure(name, rows, truth):
        fig, axes = plt.subplots(2 * len(rows), 2, figsize=(10, 3.0 * len(rows) + 1.5),
                                 gridspec_kw={'height_ratios': [2, 1] * len(rows)})
        for r, (label, goal, weight) in enumerate(rows):
            for c, (lo, hi) in enumerate(WINDOWS):
                window = np.arange(lo, hi + 1)
                g = np.asarray(goal)[window - 1]
                w = np.abs(np.asarray(weight)[window - 1])
                top, bottom = axes[2 * r, c], axes[2 * r + 1, c]
                top.plot(window, g, 'o-', label=f'{label} goal')
                top.plot([s for s in truth if lo <= s <= hi],
                         [truth[s] for s in truth if lo <= s <= hi], 'k*', ms=12,
                         label='true via point')
                if np.max(np.abs(g)) > 200:   # wild goals (as in the thesis' MaxCausalEnt)
                    top.set_yscale('symlog', linthresh=30)
                top.set_title(f'{label}, steps {lo}-{hi}')
                top.legend(fontsize=7)
                top.grid(True, alpha=0.3)
                bottom.bar(window, np.maximum(w, 1e-12), color='tab:orange')
                bottom.set_yscale('log')
                bottom.set_ylabel("weight (P+' R_xx P+)[0,0]", fontsize=7)
                bottom.set_xlabel('time step')
        save(fig, name)

    truth = dict(zip(THESIS['table_5_1']['steps'], THESIS['table_5_1']['actual']))
    truth = {s: v for s, v in truth.items() if v}
    goals_figure('fig_5_6_goals_known.png', [
        ('MSD-REG', known['goals']['msd-reg']['goal'],
         known['goals']['msd-reg']['weight_position_block']),
        ('MaxCausalEnt-IRL', known['goals']['maxcausalent']['goal'],
         known['goals']['maxcausalent']['weight_position_block'])], truth)
    sg = samples['goals']
    goals_figure('fig_5_9_goals_samples.png', [
        ('MSD-REG, positions (median of sets)', sg['msd-reg positions']['median'],
         sg['msd-reg positions']['weight_position_block_median']),
        ('MaxCausalEnt-IRL (median of sets)', sg['maxcausalent']['median'],
         sg['maxcausalent']['weight_position_block_median'])], truth)

    # 5.7 and 5.8
    demos_value = samples['table_5_2']['expert demonstrations']['mean']

    def sample_curves(ax, keys, x_scale=1.0):
        for key in keys:
            curve = samples['curves'][key]
            mean, sd = -np.asarray(curve['mean']), np.asarray(curve['two_sd'])
            x = np.arange(len(mean)) * x_scale.get(key, 1.0) if isinstance(x_scale, dict) \
                else np.arange(len(mean))
            ax.plot(x, mean, label=key)
            ax.fill_between(x, np.maximum(mean - sd, 1.0), mean + sd, alpha=0.2)
        _cost_axis(ax, demos_value, 'expert demonstrations (mean)')
        ax.legend(fontsize=8)

    fig, ax = plt.subplots(figsize=(6.5, 4))
    sample_curves(ax, ['msd-acl full', 'msd-acl positions'])
    ax.set_xlabel('iteration')
    save(fig, 'fig_5_7_acl_samples.png')

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    sample_curves(axes[0], ['msd-acl full', 'maxcausalent'])
    axes[0].set_xlabel('iteration')
    per = {key: 1e-3 * value for key, value in samples['ms_per_iteration'].items()}
    sample_curves(axes[1], ['msd-acl full', 'maxcausalent'], per)
    axes[1].set_xlabel('wall time (s, from the mean time per iteration on set 0)')
    save(fig, 'fig_5_8_acl_vs_maxent_samples.png')
    return written


# --- README ---------------------------------------------------------------------------

def _fmt(value: float, precise: bool = False) -> str:
    if value is None or not np.isfinite(value):
        return 'n/a'
    if abs(value) >= 1e4:
        return f'{value:.1e}'
    return f'{value:.4f}' if precise else f'{value:.1f}'


def _goal_cells(values, via_steps) -> str:
    return ' | '.join(_fmt(values[s - 1], s in via_steps) for s in TABLE_STEPS)


def _thesis_cells(values, via_steps) -> str:
    return ' | '.join(_fmt(v, s in via_steps) for s, v in zip(TABLE_STEPS, values))


def summary(data: dict) -> dict:
    """Return the headline numbers (also used by the README and the tests)."""
    known, samples = data['known'], data['samples']
    expert_value = data['expert_expected_reward']
    rows = {}
    for key, curve in known['curves'].items():
        values = np.asarray(curve['expected_true_reward'])
        gaps = np.abs(_gap(values, expert_value))
        hits = np.flatnonzero(gaps <= 0.01)
        rows[key] = {'gap_iteration_1': float(gaps[1]) if len(gaps) > 1 else None,
                     'best_gap': float(gaps.min()), 'final_gap': float(gaps[-1]),
                     'iterations': curve['iterations'],
                     'iterations_to_1pct': int(hits[0]) if hits.size else None,
                     'ms_per_iteration': curve['ms_per_iteration']}
    via = data['via_steps']
    sparsity = {key: {'velocity_maximised': _sparsity(goals['weight'], via),
                      'position_block': _sparsity(goals['weight_position_block'], via),
                      'via_share_velocity_maximised': _via_share(goals['weight'], via),
                      'via_share_position_block': _via_share(goals['weight_position_block'],
                                                             via)}
                for key, goals in known['goals'].items()}
    return {'convergence': rows, 'sparsity': sparsity,
            'time_to_target': known['time_to_target'],
            'table_5_2': samples['table_5_2']}


def claims(data: dict) -> list:
    """
    Return the thesis' qualitative claims of chapter 5, each checked on this run.

    :return: ``[(claim, what was measured, reproduced: bool)]``.
    """
    known, samples = data['known'], data['samples']
    head = summary(data)
    conv = head['convergence']
    via = data['via_steps']
    truth = {s: v for s, v in zip(THESIS['table_5_1']['steps'], THESIS['table_5_1']['actual'])
             if v}
    out = []
    acl = {k: v for k, v in conv.items() if k.startswith('msd-acl')}
    reg = {k: v for k, v in conv.items() if k.startswith('msd-reg')}
    out.append(("MSD-ACL converges to the expert's expected reward (Fig. 5.2)",
                ', '.join(f"{k}: final gap {100 * v['final_gap']:.2f}%" for k, v in acl.items()),
                all(v['final_gap'] < 0.01 for v in acl.values())))
    # a run that never gets within 1% counts as the slowest
    speeds = [np.inf if v['iterations_to_1pct'] is None else v['iterations_to_1pct']
              for v in acl.values()]
    out.append(('MSD-ACL converges faster from a larger sigma0^2 (Fig. 5.2)',
                'iterations to 1%: ' + ', '.join(f"{k}: {v['iterations_to_1pct']}"
                                                 for k, v in acl.items()),
                all(a >= b for a, b in zip(speeds, speeds[1:])) and speeds[-1] < np.inf))
    literal = known['literal_iteration_1']
    pairs = [(f'{v["sigma0_sq"]:g}', conv[k]['final_gap']) for k, v in known['curves'].items()
             if k in reg]
    out.append(('MSD-REG is best after its first iteration and then converges to a slightly '
                'worse solution (Fig. 5.2)',
                ', '.join(f"sigma0^2 {s}: iteration 1 {100 * literal[s]['gap']:.2f}%, fixed "
                          f'point {100 * g:.2f}%' for s, g in pairs if s in literal),
                all(literal[s]['gap'] < g for s, g in pairs if s in literal)))
    ttt = known['time_to_target']
    faster = [v['speedup'] for k, v in ttt.items() if k.startswith('msd-') and
              isinstance(v, dict) and v.get('speedup')]
    out.append(('MSD-ACL converges significantly faster than MaxCausalEnt-IRL (Fig. 5.4)',
                f"to MaxCausalEnt-IRL's final gap: best speedup {max(faster, default=0):.0f}x "
                'in wall time', bool(faster) and max(faster) > 10))
    reg_goals = known['goals']['msd-reg']['goal']
    errors = {s: abs(reg_goals[s - 1] - v) / abs(v) for s, v in truth.items()}
    out.append(('MSD-REG recovers the true goals at the critical steps (Table 5.1)',
                ', '.join(f'step {s}: {reg_goals[s - 1]:.4f} (true {truth[s]})' for s in truth),
                all(e < 0.005 for e in errors.values())))
    maxent_goals = known['goals']['maxcausalent']['goal']
    wrong = {s: abs(maxent_goals[s - 1] - v) / abs(v) for s, v in truth.items()}
    out.append(('MaxCausalEnt-IRL learns wrong goals at the critical steps (Table 5.1)',
                ', '.join(f'step {s}: {maxent_goals[s - 1]:.4f}' for s in truth),
                any(e > 0.05 for e in wrong.values())))
    sp = head['sparsity']
    out.append(("MSD-REG's reward is sparser than MaxCausalEnt-IRL's (Fig. 5.6, 5.9)",
                f'min via weight / median other, velocity maximised out: '
                f"{sp['msd-reg']['velocity_maximised']:.0f}x vs "
                f"{sp['maxcausalent']['velocity_maximised']:.2g}x; position block: "
                f"{sp['msd-reg']['position_block']:.0f}x vs "
                f"{sp['maxcausalent']['position_block']:.0f}x",
                sp['msd-reg']['velocity_maximised'] > sp['maxcausalent']['velocity_maximised']
                and sp['msd-reg']['position_block'] > sp['maxcausalent']['position_block']))
    table = samples['table_5_2']
    out.append(('From samples, MSD-REG does better ignoring the velocities (Table 5.2)',
                f"{table['ignoring velocities']['mean']:.0f} vs "
                f"{table['matching velocities']['mean']:.0f}",
                table['ignoring velocities']['mean'] > table['matching velocities']['mean']))
    curves = samples['curves']
    full, positions = curves['msd-acl full']['mean'], curves['msd-acl positions']['mean']
    out.append(('From samples, MSD-ACL ignoring velocities converges slower but to a better '
                'solution (Fig. 5.7)',
                f'after {len(full) - 1} iterations: positions only {positions[-1]:.0f}, full '
                f'state {full[-1]:.0f}', positions[-1] > full[-1]))
    maxent = curves['maxcausalent']['mean']
    out.append(('From samples, MSD-ACL converges faster than MaxCausalEnt-IRL (Fig. 5.8)',
                f'after {len(full) - 1} iterations: MSD-ACL {full[-1]:.0f}, MaxCausalEnt-IRL '
                f'{maxent[-1]:.0f}', full[-1] > maxent[-1]))
    goals = samples['goals']['msd-reg positions']
    out.append(('From samples, MSD-REG approximately recovers the goals at the critical '
                'steps (Table 5.3)',
                ', '.join(f"step {s}: {goals['mean'][s - 1]:.2f} ± {goals['two_sd'][s - 1]:.2f}"
                          for s in via),
                all(abs(goals['mean'][s - 1] - truth[s]) / abs(truth[s]) < 0.05
                    for s in via if s in truth)))
    return out


def write_readme(data: dict, out: Path, command: str) -> Path:
    """``README.md`` in ``out``: every number next to the thesis' and the reasons."""
    out = Path(out)
    known, samples, config = data['known'], data['samples'], data['config']
    expert_value = data['expert_expected_reward']
    via = data['via_steps']
    head = summary(data)
    sigma = config['table_sigma']
    lines = [
        '# Chapter 5 of the thesis, re-run on irl_msd_ros',
        '',
        f'Generated by `{command}` in {data["seconds"]:.0f} s (Python '
        f'{data["machine"]["python"]}, numpy {data["machine"]["numpy"]}). Every number '
        'below is from that run and is also in `results.json`; thesis numbers are quoted '
        'from Arenz (2014), chapter 5. Expected rewards are those of the deterministic '
        'optimal controller of the learned reward, scored in closed form on the true reward.',
        '',
        f"The task is the package's default task (T = 50, N_a = 3, via points at steps "
        f'{via[0]} and {via[1]}). The thesis does not state its noise, via-point weights, '
        'projection, other goal coordinates or initial state, so absolute rewards differ: '
        f"our expert's expected reward is **{expert_value:.2f}** (closed form); the thesis "
        f"reports its demonstrations' average, {THESIS['table_5_2']['expert demonstrations'][0]}.",
        '',
        '## Known expert statistics (thesis section 5.1)',
        '',
        '### Convergence (Figures 5.2 and 5.4)',
        '',
        '| run | gap after iteration 1 | best gap | final gap | iterations run | '
        'iterations to 1% | ms / iteration |',
        '|---|---|---|---|---|---|---|',
    ]
    for key, row in head['convergence'].items():
        first = 'n/a' if row['gap_iteration_1'] is None else f"{100 * row['gap_iteration_1']:.3f}%"
        to1 = row['iterations_to_1pct'] if row['iterations_to_1pct'] is not None else 'not reached'
        lines.append(f"| {key} | {first} | {100 * row['best_gap']:.3f}% | "
                     f"{100 * row['final_gap']:.3f}% | {row['iterations']} | {to1} | "
                     f"{row['ms_per_iteration']:.2f} |")
    ttt = head['time_to_target']
    lines += [
        '',
        '"gap" is `(expert - learned) / |expert|` of the expected true reward. MSD-REG stops '
        'when its fixed point is reached (tolerance 1e-8); the other runs use their full '
        'iteration budget.',
        '',
        '![convergence](fig_5_2_msd_convergence.png)',
        '',
        f"**Time to MaxCausalEnt-IRL's final gap** ({100 * ttt['target_gap']:.3f}% after "
        f"{config['maxent_iterations']} iterations; it first reaches it after "
        f"{ttt['maxcausalent']['seconds']:.2f} s):",
        '',
        '| run | iterations | seconds | speedup |',
        '|---|---|---|---|',
    ]
    for key, entry in ttt.items():
        if key in ('target_gap', 'maxcausalent'):
            continue
        if entry['seconds'] is None:
            lines.append(f'| {key} | not reached | | |')
        else:
            lines.append(f"| {key} | {entry['iteration']} | {entry['seconds']:.4f} | "
                         f"{entry['speedup']:.0f}x |")
    lines += [
        '',
        'The thesis compares per iteration only ("both algorithms need approximately the '
        'same time per iteration"); here the wall-time axis is measured in a separate run '
        'without the scoring (scoring every iterate is not part of either algorithm); the '
        'first 50 MSD iterates are timed as the best of 6 runs. `make bench` measures the '
        'same ratios independently.',
        '',
        '![MSD vs MaxCausalEnt-IRL](fig_5_4_acl_vs_maxent.png)',
        '',
        '### State distributions (Figures 5.3 and 5.5)',
        '',
        '![MSD state distributions](fig_5_3_msd_state_distributions.png)',
        '![MaxCausalEnt-IRL state distributions](fig_5_5_maxent_state_distributions.png)',
        '',
        '### Goals and weights (Table 5.1, Figure 5.6)',
        '',
        f'First task-space goal coordinate; MSD-REG at sigma0^2 = {sigma:g} (fixed point), '
        f"MaxCausalEnt-IRL after {config['maxent_iterations']} iterations.",
        '',
        '| time step | ' + ' | '.join(str(s) for s in TABLE_STEPS) + ' |',
        '|---|' + '---|' * len(TABLE_STEPS),
        '| actual | ' + ' | '.join(str(v) for v in THESIS['table_5_1']['actual']) + ' |',
        '| MSD-REG (thesis) | ' + _thesis_cells(THESIS['table_5_1']['msd-reg'], via) + ' |',
        '| **MSD-REG (here)** | ' + _goal_cells(known['goals']['msd-reg']['goal'], via) + ' |',
        '| MaxCausalEnt-IRL (thesis) | ' +
        _thesis_cells(THESIS['table_5_1']['maxcausalent'], via) + ' |',
        '| **MaxCausalEnt-IRL (here)** | ' +
        _goal_cells(known['goals']['maxcausalent']['goal'], via) + ' |',
    ]
    for key, label in (('msd-reg', 'MSD-REG'), ('maxcausalent', 'MaxCausalEnt-IRL')):
        for field, name in (('weight', 'velocity maximised out'),
                            ('weight_position_block', 'position block')):
            lines.append(f'| weight, {name}, {label} | ' + ' | '.join(
                f"{known['goals'][key][field][s - 1]:.3g}" for s in TABLE_STEPS) + ' |')
    sp = head['sparsity']
    lines += [
        '',
        'Weights are the first diagonal entry of the task-space weight, either with the '
        "velocity maximised out, `P+' (R_xx - R_xv R_vv^+ R_vx) P+` (what the package "
        "reports), or of the position block alone, `P+' R_xx P+`. Sparsity (smallest "
        'via-point weight / median |weight| of the other steps): MSD-REG '
        f"{sp['msd-reg']['velocity_maximised']:.0f}x / {sp['msd-reg']['position_block']:.0f}x,"
        f" MaxCausalEnt-IRL {sp['maxcausalent']['velocity_maximised']:.2g}x / "
        f"{sp['maxcausalent']['position_block']:.0f}x. Share of the total weight on the "
        'via-point steps themselves: MSD-REG '
        f"{100 * sp['msd-reg']['via_share_velocity_maximised']:.0f}% / "
        f"{100 * sp['msd-reg']['via_share_position_block']:.0f}%, MaxCausalEnt-IRL "
        f"{100 * sp['maxcausalent']['via_share_velocity_maximised']:.0f}% / "
        f"{100 * sp['maxcausalent']['via_share_position_block']:.0f}%. Critical steps "
        'found by the '
        f"heuristic (`extract_goals`): MSD-REG {known['goals']['msd-reg']['critical_steps']}, "
        f"MaxCausalEnt-IRL {known['goals']['maxcausalent']['critical_steps']}.",
        '',
        "The literal MSD-REG update's first iterate (the thesis' update, before any damping):",
        '',
        '| sigma0^2 | gap | goal step ' + ' | goal step '.join(str(v) for v in via) + ' |',
        '|---|---|' + '---|' * len(via),
    ]
    for sigma_key, entry in known['literal_iteration_1'].items():
        lines.append(f"| {sigma_key} | {100 * entry['gap']:.3f}% | " +
                     ' | '.join(f'{g:.5f}' for g in entry['goals']) + ' |')
    lines += [
        '',
        '![goals, known statistics](fig_5_6_goals_known.png)',
        '',
        f"## From {samples['samples']} samples (thesis section 5.2)",
        '',
        f"{config['sets']} sets of {samples['samples']} demonstrations, seeds 0.."
        f"{config['sets'] - 1}; {config['sample_iterations']} iterations per set.",
        '',
        '![expert distribution](fig_5_1_expert_distribution.png)',
        '',
        f'### Expected reward (Table 5.2; MSD-REG, sigma0^2 = {sigma:g})',
        '',
        '| variant | thesis: mean | thesis: 2 sd | here: mean | here: 2 sd |',
        '|---|---|---|---|---|',
    ]
    for key in ('matching velocities', 'ignoring velocities', 'expert demonstrations'):
        thesis_mean, thesis_sd = THESIS['table_5_2'][key]
        ours = samples['table_5_2'][key]
        lines.append(f"| {key} | {thesis_mean} | ± {thesis_sd} | {ours['mean']:.0f} | "
                     f"± {ours['two_sd']:.0f} |")
    maxent = samples['table_5_2']['maxcausalent']
    lines += [
        f"| MaxCausalEnt-IRL ({config['sample_iterations']} iterations) | - | - | "
        f"{maxent['mean']:.0f} | ± {maxent['two_sd']:.0f} |",
        '',
        '"expert demonstrations" is the average true reward of the 7 demonstrations of a '
        "set; mean and 2 sd are over the sets. The expert's closed-form expected reward is "
        f'{expert_value:.0f}. MaxCausalEnt-IRL status per set: {samples["maxent_status"]}.',
        '',
        '### Goals (Table 5.3, Figure 5.9)',
        '',
        'First task-space goal coordinate, median over the sets (mean ± 2 sd at the via '
        'points below).',
        '',
        '| time step | ' + ' | '.join(str(s) for s in TABLE_STEPS) + ' |',
        '|---|' + '---|' * len(TABLE_STEPS),
        '| actual | ' + ' | '.join(str(v) for v in THESIS['table_5_1']['actual']) + ' |',
        '| MSD-REG (thesis) | ' + _thesis_cells(THESIS['table_5_3']['msd-reg'], via) + ' |',
    ]
    for key, label in (('msd-reg positions', 'MSD-REG, positions only (here)'),
                       ('msd-reg full', 'MSD-REG, full state (here)')):
        lines.append(f'| **{label}** | ' + _goal_cells(samples['goals'][key]['median'], via)
                     + ' |')
    lines += [
        '| MaxCausalEnt-IRL (thesis) | ' +
        _thesis_cells(THESIS['table_5_3']['maxcausalent'], via) + ' |',
        '| **MaxCausalEnt-IRL (here)** | ' +
        _goal_cells(samples['goals']['maxcausalent']['median'], via) + ' |',
        '',
    ]
    for key in ('msd-reg positions', 'msd-reg full', 'maxcausalent'):
        goals = samples['goals'][key]
        cells = ', '.join(f"step {s}: {goals['mean'][s - 1]:.3f} ± {goals['two_sd'][s - 1]:.3f}"
                          for s in via)
        lines.append(f'- {key}: {cells}')
    lines += [
        '',
        '![goals, samples](fig_5_9_goals_samples.png)',
        '',
        '### MSD-ACL from samples (Figures 5.7 and 5.8)',
        '',
        'MSD-ACL matching the full state starts at sigma0^2 = 10, positions only at 1 (as in '
        'the thesis).',
        '',
    ]
    for key, curve in samples['curves'].items():
        lines.append(f'- {key}: mean expected reward after iteration 1 '
                     f"{curve['mean'][1]:.0f}, after {len(curve['mean']) - 1} iterations "
                     f"{curve['mean'][-1]:.0f} ± {curve['two_sd'][-1]:.0f}")
    per = samples['ms_per_iteration']
    lines += [
        f"- time per iteration on set 0: MSD-ACL {per['msd-acl full']:.2f} ms, "
        f"MaxCausalEnt-IRL {per['maxcausalent']:.2f} ms",
        '',
        '![MSD-ACL from samples](fig_5_7_acl_samples.png)',
        '![MSD-ACL vs MaxCausalEnt-IRL from samples](fig_5_8_acl_vs_maxent_samples.png)',
        '',
    ]
    lines += ["## The thesis' claims, checked on this run", '',
              '| claim | measured here | reproduced |', '|---|---|---|']
    for claim, measured, ok in claims(data):
        lines.append(f"| {claim} | {measured} | {'yes' if ok else '**no**'} |")
    lines += [''] + DIFFERENCES
    path = out / 'README.md'
    path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return path


DIFFERENCES = [
    '## Why the numbers differ from the thesis',
    '',
    '- **Unstated task parameters.** The thesis gives the dynamics, horizon, action cost '
    'and via-point steps and first goal coordinates, not the noise, the via-point '
    'weights, the projection, the other coordinates or the initial state. The default task '
    'fixes them (package README, "Task file") so that the expert\'s expected reward has the '
    "thesis' order of magnitude; absolute rewards and the gaps depend on them.",
    '- **Damping.** The literal MSD-REG update is not a contraction (its linearisation at the '
    'fixed point has an eigenvalue near -14 at sigma0^2 = 1e4, so iterating it diverges '
    'here; `test/test_core_irl_msd.py` shows it). This implementation takes an adaptive step '
    '(a line search on the MSD objective with a damped fallback) that reaches the fixed '
    "point of the damped iteration, which does not depend on the damping. MSD-REG's "
    '"final" numbers are that fixed point; the literal first iterate is listed separately. '
    'The thesis does not say how its MSD-REG iterated for 5000 iterations.',
    '- **Clipping.** MSD-ACL clips the Schur complement of the state cost and re-centres it '
    '(`r += 2 (S_clipped - S) mu_p`), so that a clipped step changes the covariance only '
    '(the thesis clips `R_t` and keeps `r_t`). This is what makes sigma0^2 = 100 and 1000 '
    'usable for MSD-ACL; the thesis shows 1 and 10 and reports instabilities for higher '
    'values.',
    "- **MaxCausalEnt-IRL** uses the goal parametrisation `r_t = 2 L L' g_t` starting from "
    '`L = I` and `g` = the target means, learning rate 1e-4 adapted by x1.01 / x0.5 (the '
    'thesis gives only the adaptation factors). With goals as parameters, a goal moves only '
    "as far as its gradient takes it, so the goals stay near the expert's mean trajectory; "
    "the thesis' goals of 1.2e5 and -7.9e5 are what `g = R^+ r / 2` gives when `R` is "
    'near zero, as in an `(R, r)` parametrisation (the likely reason, not a certainty). Its '
    'gap after a fixed number of iterations depends on the initialisation and rate, so it is '
    'not comparable number for number. With 7 samples its dual can be unbounded below (a '
    'sample covariance smaller than the process noise is reachable by no policy): the '
    'status per set above says whether that happened.',
    "- **Weights.** MaxCausalEnt-IRL's learned `R_t` is rank deficient at the via points "
    '(cost on `x + c v`), so its weight with the velocity maximised out is zero there; both '
    'weight mappings are therefore shown.',
    '- **Shrinkage.** Sample covariances get OAS shrinkage of the correlation and a relative '
    'eigenvalue floor (1e-9); the thesis does not say how it handled 7-sample covariances of '
    'a 6-dimensional state.',
    '- **Step 1.** `p_1` is fixed, so MSD sets the state terms of step 1 to zero.',
]


def reproduce(out: str | Path, config: ReportConfig = ReportConfig(), *,
              command: str = 'irl-msd reproduce', log=print) -> dict:
    """Run, write ``results.json``, the figures and ``README.md`` into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = compute(config, log=log)
    (out / 'results.json').write_text(json.dumps(data, indent=1), encoding='utf-8')
    figures = plot(data, out)
    readme = write_readme(data, out, command)
    log(f'wrote {out / "results.json"}, {len(figures)} figures and {readme}')
    return data
