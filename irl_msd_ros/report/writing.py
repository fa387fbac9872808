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
"""The report's README: the thesis' numbers beside ours, the claims checked, the reasons."""

import json
import math
from pathlib import Path

from irl_msd_ros.report.compute import (
    compute, curve_label, gap_of, ReportConfig, sparsity, TABLE_STEPS, THESIS, via_share)
from irl_msd_ros.report.figures import plot
import numpy as np


def _fmt(value: float, precise: bool = False) -> str:
    if value is None or not np.isfinite(value):
        return 'n/a'
    if abs(value) >= 1e4:
        return f'{value:.1e}'
    return f'{value:.4f}' if precise else f'{value:.1f}'


def _goal_text(value: float) -> str:
    """Return a via-point goal as text, or why there is none."""
    if value is None or not math.isfinite(value):
        return 'none (no weight once the velocity is maximised out)'
    return f'{value:.4f}'


def _goal_cells(values, via_steps) -> str:
    return ' | '.join(_fmt(values[s - 1], s in via_steps) for s in TABLE_STEPS)


def _thesis_cells(values, via_steps) -> str:
    return ' | '.join(_fmt(v, s in via_steps) for s, v in zip(TABLE_STEPS, values))


def summary(data: dict) -> dict:
    """Return the headline numbers (also used by the README and the tests)."""
    known, samples = data['known'], data['samples']
    expert_value = data['expert_expected_reward']
    rows = []
    for curve in known['curves']:
        values = np.asarray(curve['expected_true_reward'])
        gaps = np.abs(gap_of(values, expert_value))
        hits = np.flatnonzero(gaps <= 0.01)
        rows.append({'method': curve['method'], 'sigma0_sq': curve['sigma0_sq'],
                     'label': curve_label(curve),
                     'gap_iteration_1': float(gaps[1]) if len(gaps) > 1 else None,
                     'best_gap': float(gaps.min()), 'final_gap': float(gaps[-1]),
                     'iterations': curve['iterations'],
                     'iterations_to_1pct': int(hits[0]) if hits.size else None,
                     'ms_per_iteration': curve['ms_per_iteration']})
    via = data['via_steps']
    sparsities = {
        key: {'velocity_maximised': sparsity(goals['weight'], via),
              'position_block': sparsity(goals['weight_position_block'], via),
              'via_share_velocity_maximised': via_share(goals['weight'], via),
              'via_share_position_block': via_share(goals['weight_position_block'], via)}
        for key, goals in known['goals'].items()}
    return {'convergence': rows, 'sparsity': sparsities,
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
    acl = [row for row in conv if row['method'] == 'msd-acl']
    reg = [row for row in conv if row['method'] == 'msd-reg']
    out.append(("MSD-ACL converges to the expert's expected reward (Fig. 5.2)",
                ', '.join(f"{v['label']}: final gap {100 * v['final_gap']:.2f}%" for v in acl),
                all(v['final_gap'] < 0.01 for v in acl)))
    # a run that never gets within 1% counts as the slowest
    speeds = [np.inf if v['iterations_to_1pct'] is None else v['iterations_to_1pct']
              for v in acl]
    out.append(('MSD-ACL converges faster from a larger sigma0^2 (Fig. 5.2)',
                'iterations to 1%: ' + ', '.join(f"{v['label']}: {v['iterations_to_1pct']}"
                                                 for v in acl),
                all(a >= b for a, b in zip(speeds, speeds[1:])) and speeds[-1] < np.inf))
    literal = {entry['sigma0_sq']: entry for entry in known['literal_iteration_1']}
    pairs = [(v['sigma0_sq'], v['final_gap']) for v in reg if v['sigma0_sq'] in literal]
    out.append(('MSD-REG is best after its first iteration and then converges to a slightly '
                'worse solution (Fig. 5.2)',
                ', '.join(f"sigma0^2 {s:g}: iteration 1 {100 * literal[s]['gap']:.2f}%, "
                          f'fixed point {100 * g:.2f}%' for s, g in pairs),
                all(literal[s]['gap'] < g for s, g in pairs)))
    ttt = known['time_to_target']
    faster = [run['speedup'] for run in ttt['runs'] if run.get('speedup')]
    out.append(('MSD-ACL converges significantly faster than MaxCausalEnt-IRL (Fig. 5.4)',
                f"to MaxCausalEnt-IRL's final gap: best speedup {max(faster, default=0):.0f}x "
                'in wall time', bool(faster) and max(faster) > 10))
    reg_goals = known['goals']['msd-reg']['goal']
    errors = {s: abs(reg_goals[s - 1] - v) / abs(v) for s, v in truth.items()}
    out.append(('MSD-REG recovers the true goals at the critical steps (Table 5.1)',
                ', '.join(f'step {s}: {reg_goals[s - 1]:.4f} (true {truth[s]})' for s in truth),
                all(e < 0.005 for e in errors.values())))
    maxent_goals = known['goals']['maxcausalent']['goal']
    # an undetermined goal (NaN: no weight left once the velocity is maximised out, not
    # even above rounding) is a goal not recovered, as much as one 5% off
    wrong = {s: abs(maxent_goals[s - 1] - v) / abs(v) if math.isfinite(maxent_goals[s - 1])
             else math.inf for s, v in truth.items()}
    out.append(('MaxCausalEnt-IRL learns wrong goals at the critical steps (Table 5.1)',
                ', '.join(f'step {s}: {_goal_text(maxent_goals[s - 1])}' for s in truth),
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
    for row in head['convergence']:
        first = 'n/a' if row['gap_iteration_1'] is None else f"{100 * row['gap_iteration_1']:.3f}%"
        to1 = row['iterations_to_1pct'] if row['iterations_to_1pct'] is not None else 'not reached'
        lines.append(f"| {row['label']} | {first} | {100 * row['best_gap']:.3f}% | "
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
    for entry in ttt['runs']:
        label = curve_label(entry)
        if entry['seconds'] is None:
            lines.append(f'| {label} | not reached | | |')
        else:
            lines.append(f"| {label} | {entry['iteration']} | {entry['seconds']:.4f} | "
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
        f"MaxCausalEnt-IRL after {config['maxent_iterations']} iterations. "
        'Goals in this report are read as the thesis reads them, `R^+ r / 2` at every step '
        '(`goal_threshold` 0), so that they compare with its tables; the package publishes '
        'goals with the default threshold, under which weakly weighted steps stay at the '
        'demonstrated mean (docs/evaluation measures those).',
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
        '(docs/math.md section 9: a rule on the demonstrated spread, so both methods get '
        f"the same): MSD-REG {known['goals']['msd-reg']['critical_steps']}, "
        f"MaxCausalEnt-IRL {known['goals']['maxcausalent']['critical_steps']}.",
        '',
        "The literal MSD-REG update's first iterate (the thesis' update, before any damping):",
        '',
        '| sigma0^2 | gap | goal step ' + ' | goal step '.join(str(v) for v in via) + ' |',
        '|---|---|' + '---|' * len(via),
    ]
    for entry in known['literal_iteration_1']:
        lines.append(f"| {entry['sigma0_sq']:g} | {100 * entry['gap']:.3f}% | " +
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
        'points below); read as `R^+ r / 2` (`goal_threshold` 0), as in Table 5.1.',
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
        cells = ', '.join(
            f"step {s}: {goals['mean'][s - 1]:.3f} ± {goals['two_sd'][s - 1]:.3f}"
            if math.isfinite(goals['mean'][s - 1]) else
            f'step {s}: undetermined in at least one set (no weight once the velocity is '
            'maximised out)' for s in via)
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
    'not comparable number for number. From samples its targets are lifted to the dynamics '
    'noise (a sample covariance below it is reachable by no policy, and the dual would be '
    'unbounded below; docs/math.md section 7); the status per set above says whether a run '
    'stopped on its tolerance or its iteration limit.',
    "- **Weights.** MaxCausalEnt-IRL's learned `R_t` is rank deficient at the via points "
    '(cost on `x + c v`), so its weight with the velocity maximised out is zero there; both '
    'weight mappings are therefore shown.',
    '- **Covariances.** Sample covariances (unbiased) get a relative eigenvalue floor (1e-9) '
    'and are lifted to the dynamics noise where they fall below it (no policy reaches a '
    'smaller spread: `docs/math.md` section 10); the thesis does not say how it handled '
    '7-sample covariances of a 6-dimensional state.',
    "- **Solver settings.** This report runs the thesis' Algorithm 1 (the coupled iteration "
    "on the full state with the eigenvalue floor, every step's covariance matched); the "
    'package defaults differ (the split MSD-REG, the covariance matched at the critical '
    'steps only, the smooth clip, task-space matching: `docs/math.md` sections 4-5, chosen '
    'on the evaluation suite).',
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
