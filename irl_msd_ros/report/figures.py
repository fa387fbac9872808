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
"""The thesis' figures 5.1-5.9 from :func:`irl_msd_ros.report.compute.compute`'s data."""

from pathlib import Path

from irl_msd_ros.report.compute import (
    ACL_FIGURE_SIGMA, curve_label, find_curve, THESIS, WINDOWS)
import numpy as np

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
        for curve in known['curves']:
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
    chosen = [('msd-acl', sigma) for sigma in
              dict.fromkeys([ACL_FIGURE_SIGMA, max(data['config']['acl_sigmas'])])]
    chosen += [('msd-reg', data['config']['table_sigma']), ('maxcausalent', None)]
    for method, sigma in chosen:
        curve = find_curve(known['curves'], method, sigma)
        values = -np.asarray(curve['expected_true_reward'])
        n = len(curve['seconds'])
        axes[0].plot(np.arange(len(values)), values, label=curve_label(curve))
        axes[1].plot(curve['seconds'], values[:n], label=curve_label(curve))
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
    _band(ax, steps, dists['maxcausalent early'], 'tab:red', f'{early} iterations')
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
