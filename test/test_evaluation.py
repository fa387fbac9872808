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
The evaluation suite's quick subset (``irl-msd evaluate --quick``) under the defaults.

Four tasks (the built-in one, the 7-joint arm, a 4-joint task with adjacent via points in a
2-d task space, a 5-joint one) with 2 seeds each.  What is asserted is what the full suite
shows everywhere (README, "Evaluation suite"): MSD-REG converges; from 20 demonstrations
on its gap is the oracle's (the sampling error of the demonstrated means) plus its bias
with known statistics plus at most 2 points; its goals are as close to the truth as the
demonstrated means; the critical steps are exact with known statistics; and it beats
MaxCausalEnt-IRL on every solve.
"""

from dataclasses import replace
import json
import re

from irl_msd_ros.core.expert import make_expert
from irl_msd_ros.core.inference import solve, summarize, targets_from_states
from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.core.results import hard_controller_scores, relative_gap
from irl_msd_ros.evaluation import report
from irl_msd_ros.evaluation.metrics import matched_steps, step_tolerance, weight_sparsity
from irl_msd_ros.evaluation.report import combine, plot, QUICK_SPEC, targets_table, write_report
from irl_msd_ros.evaluation.suite import aggregate, check_targets, run, summarize_records
from irl_msd_ros.evaluation.tasks import (
    at_rate, builtin_at_100hz, builtin_in_millimetres, builtin_task, generated_task, resampled,
    rescaled, suite_tasks)
import numpy as np
import pytest


@pytest.fixture(scope='module')
def records():
    return run(QUICK_SPEC, jobs=2)


def select(records, **conditions):
    return [r for r in records if all(r[k] == v for k, v in conditions.items())]


def test_every_msd_reg_solve_converges_to_a_finite_reward(records):
    reg = select(records, method='msd-reg')
    assert reg and all(r['status'] == 'converged' and r['finite'] for r in reg)


def test_gap_is_the_sampling_floor_plus_the_bias(records):
    known = {(r['task'], r['matching']): r['gap']
             for r in select(records, method='msd-reg', count=0)}
    many = [r for r in select(records, method='msd-reg') if r['count'] >= 20]
    assert len(many) == 20
    for r in many:
        bias = known[(r['task'], r['matching'])]
        assert r['gap'] <= r['oracle_gap'] + bias + 0.02, r


def test_goals_are_as_close_as_the_demonstrated_means(records):
    for r in select(records, method='msd-reg'):
        if r['count'] >= 20 and np.isfinite(r['goal_error']):
            assert r['goal_error'] <= r['mean_error'] + 0.005, r


def test_known_statistics_bias_and_critical_steps(records):
    for r in select(records, method='msd-reg', count=0):
        assert r['gap'] < 0.10, r
        assert r['true_positives'] == r['detections'] == r['via_points'], r


def test_critical_steps_from_20_demonstrations(records):
    summary = [row for row in aggregate(records)['by_count']
               if row['count'] == 20 and row['method'] == 'msd-reg']
    assert summary
    for row in summary:
        # issue 10's targets over the suite (check_targets); this subset meets them with
        # recall 1.0 and precision 0.9 in each matching (measured 2026-12-24)
        assert row['recall'] >= 0.95 and row['precision'] >= 0.90, row


def test_msd_reg_beats_maxcausalent_on_every_solve(records):
    maxent = {(r['task'], r['count'], r['seed'], r['matching']): r['gap']
              for r in select(records, method='maxcausalent')}
    for r in select(records, method='msd-reg'):
        assert r['gap'] < maxent[(r['task'], r['count'], r['seed'], r['matching'])], r


def test_targets_table_is_computed_from_the_records(records):
    rows = {row['target']: row for row in check_targets(records, QUICK_SPEC.tasks)}
    largest = rows['largest goal / largest true goal, every cell']
    assert largest['met'] and largest['measured'] == max(r.get('goal_ratio', 0)
                                                         for r in records)


def test_targets_table_prints_each_measurement_in_its_wants_unit():
    rows = [{'target': 'gap, >= 20 demonstrations (worst seed)', 'want': '<= 10%',
             'measured': 1.431, 'met': False, 'note': 'oracle floor worst 26.4%'},
            {'target': 'largest goal / largest true goal', 'want': '<= 100',
             'measured': 5.7e9, 'met': False, 'note': ''},
            {'target': 'finite', 'want': 'finite', 'measured': True, 'met': True,
             'note': ''}]
    lines = targets_table(rows).splitlines()[2:]
    # "demonstrations" holds the letters "ratio": the unit comes from the want, not a name
    assert '| <= 10% | 143.1% | **no** |' in lines[0]
    assert '| <= 100 | 5.7e+09 | **no** |' in lines[1]
    assert '| finite | True | yes |' in lines[2]


def test_report_files_are_written_from_the_records(records, tmp_path):
    table = write_report(tmp_path, QUICK_SPEC, records, 90.0, 'irl-msd evaluate --quick')
    data = json.loads((tmp_path / 'results.json').read_text())
    assert len(data['records']) == len(records) and data['wall_time_s'] == 90.0
    text = (tmp_path / 'README.md').read_text()
    assert '`irl-msd evaluate --quick` in 1.5 min' in text and table in text
    gap = next(row for row in data['targets'] if row['target'].startswith('gap, '))
    assert f"{100 * gap['measured']:.1f}%" in table


def write_parts(records, root, methods_of_parts):
    """Write the records as parts, one per tuple of methods; return their directories."""
    paths = []
    for index, methods in enumerate(methods_of_parts):
        path = root / f'part{index}'
        write_report(path, replace(QUICK_SPEC, methods=methods),
                     [r for r in records if r['method'] in methods], 60.0 * (index + 1),
                     f'irl-msd evaluate --quick --methods {" ".join(methods)}')
        paths.append(path)
    return paths


def report_body(path):
    """README.md without its first paragraph (what wrote it) and the parts' table."""
    text = (path / 'README.md').read_text()
    text = text.split('\n\n', 2)[2]
    return re.sub(r'## Parts\n.*?\n\n', '', text, flags=re.S)


def test_parts_combine_into_the_report_of_one_run(records, tmp_path):
    paths = write_parts(records, tmp_path, [('maxcausalent',), ('msd-reg',)])
    table = combine(tmp_path / 'combined', paths)
    write_report(tmp_path / 'whole', QUICK_SPEC, records, 180.0, 'irl-msd evaluate --quick')
    assert report_body(tmp_path / 'combined') == report_body(tmp_path / 'whole')
    whole = json.loads((tmp_path / 'whole' / 'results.json').read_text())
    data = json.loads((tmp_path / 'combined' / 'results.json').read_text())
    assert table in (tmp_path / 'whole' / 'README.md').read_text()
    # the method order is the suite's, not the order the parts were given in
    assert data['spec'] == whole['spec'] and data['wall_time_s'] == 180.0
    assert len(data['records']) == len(records)
    assert [(p['methods'], p['solves']) for p in data['parts']] == [
        (['maxcausalent'], len(select(records, method='maxcausalent'))),
        (['msd-reg'], len(select(records, method='msd-reg')))]
    text = (tmp_path / 'combined' / 'README.md').read_text()
    assert 'from 2 parts' in text and '## Parts' in text
    assert '`irl-msd evaluate --quick --methods msd-reg`' in text


def test_combine_refuses_parts_that_are_not_one_suite(records, tmp_path):
    reg, maxent = write_parts(records, tmp_path, [('msd-reg',), ('maxcausalent',)])
    with pytest.raises(ValueError, match='at least two'):
        combine(tmp_path / 'out', [reg])
    with pytest.raises(ValueError, match='msd-reg with task matching is in both'):
        combine(tmp_path / 'out', [reg, reg])
    with pytest.raises(ValueError, match='cannot be read'):
        combine(tmp_path / 'out', [reg, tmp_path / 'missing'])
    (tmp_path / 'broken.json').write_text('{"spec": ')
    with pytest.raises(ValueError, match='not JSON'):
        combine(tmp_path / 'out', [reg, tmp_path / 'broken.json'])
    (tmp_path / 'other.json').write_text('{"records": []}')
    with pytest.raises(ValueError, match='not the results.json of irl-msd evaluate'):
        combine(tmp_path / 'out', [reg, tmp_path / 'other.json'])

    def edited(name, change):
        data = json.loads((maxent / 'results.json').read_text())
        change(data)
        (tmp_path / name).write_text(json.dumps(data))
        return tmp_path / name

    seeds = edited('seeds.json', lambda d: d['spec'].update(seeds=3))
    with pytest.raises(ValueError, match='differ in seeds'):
        combine(tmp_path / 'out', [reg, seeds])
    short = edited('short.json', lambda d: d['records'].pop())
    with pytest.raises(ValueError, match='solves missing: maxcausalent with positions'):
        combine(tmp_path / 'out', [reg, short])
    twice = edited('twice.json', lambda d: d['records'].__setitem__(1, d['records'][0]))
    with pytest.raises(ValueError, match='recorded twice'):
        combine(tmp_path / 'out', [reg, twice])
    task_only = edited('task.json', lambda d: (
        d['spec'].update(matchings=['task']),
        d.update(records=[r for r in d['records'] if r['matching'] == 'task'])))
    with pytest.raises(ValueError, match='leave out maxcausalent with positions matching'):
        combine(tmp_path / 'out', [reg, task_only])
    foreign = edited('foreign.json', lambda d: d['spec'].update(acl_iterations=7))
    with pytest.raises(ValueError, match='not of a suite this version runs'):
        combine(tmp_path / 'out', [edited('reg.json', lambda d: d.update(
            json.loads((reg / 'results.json').read_text()),
            spec=dict(json.loads((reg / 'results.json').read_text())['spec'],
                      acl_iterations=7))), foreign])
    assert not (tmp_path / 'out').exists()


def test_results_name_the_commit_they_were_computed_on(monkeypatch):
    commit = report.source_commit()
    if (report.Path(report.__file__).resolve().parents[2] / '.git').exists():
        assert re.fullmatch(r'[0-9a-f]{40}(\+dirty)?', commit), commit
    else:
        assert commit is None

    def no_git(*args, **kwargs):
        raise FileNotFoundError('git')

    monkeypatch.setattr(report.subprocess, 'run', no_git)
    assert report.source_commit() is None


def test_figure_is_written_when_an_error_is_infinite(records, tmp_path):
    # a goal missing at a via point scores an infinite error: the figure must still be
    # written (a log axis cannot show it), not fail the whole suite at its end
    by_count = aggregate(records)['by_count']
    for row in by_count:
        row['goal_error_mean'] = row['goal_error_worst'] = float('inf')
    pytest.importorskip('matplotlib')
    assert plot(by_count, tmp_path / 'suite.png')
    assert (tmp_path / 'suite.png').stat().st_size > 1000


def test_bias_on_a_long_stretch_without_via_points_is_the_soft_policys_noise():
    """docs/math.md section 3, "Noise of the soft policy" (gen-01, exact statistics)."""
    task = generated_task(1).task
    (via,) = task.via_points
    expert = make_expert(task)
    # the thesis' objective: every step's covariance matched (support 'critical' removes
    # this bias: test_core_support.py)
    # at the thesis task's sigma0^2 (the ratio to gen-01's noise the default once had)
    default = SolverConfig(support='all', sigma0_sq=1e5)
    action_cost = default.alpha / (2 * default.sigma0_sq)
    gaps, weight_before_via = [], []
    for alpha in (default.alpha, 0.1 * default.alpha):
        # the same action cost H = alpha / (2 sigma0^2), a 10x smaller noise bound sigma0^2
        config = SolverConfig(alpha=alpha, sigma0_sq=alpha / (2 * action_cost), support='all')
        result = solve(task, expert.marginals, config)
        assert result.status == 'converged'
        value = hard_controller_scores(task.dynamics(), result.policy, [task.true_reward()],
                                       task.initial_mean, task.initial_cov)[0]
        gaps.append(relative_gap(value, expert.expected_reward))
        weights = summarize(task, expert.marginals, result, config).weight_trace
        weight_before_via.append(weights[:via.step - 1].sum() / weights[via.step - 1])
    # the default is biased here: the true reward has no weight before the via point, the
    # learned one more than the via point's own
    assert gaps[0] > 0.5 and weight_before_via[0] > 1.5
    # less policy noise at the same action cost: less weight there and a smaller gap
    assert gaps[1] < 0.5 * gaps[0]
    assert weight_before_via[1] < 0.6 * weight_before_via[0]


def test_sparsity_is_the_via_point_share_and_nan_where_the_weights_are_rounding():
    state_cost = np.tile(np.diag([2.0, 1.0, 0.5, 0.5]), (4, 1, 1))
    trace = np.array([0.0, 3.0, -1.0, 1.0])
    assert weight_sparsity(trace, [2], state_cost) == pytest.approx(0.6)
    assert weight_sparsity(trace, [2, 4], state_cost) == pytest.approx(0.8)
    # every weight cancelled in the velocity maximisation: a ratio of rounding errors
    rounding = np.array([0.0, 3e-12, 1e-12, 1e-12])
    assert np.isnan(weight_sparsity(rounding, [2], state_cost))
    assert weight_sparsity(rounding, [2], 1e-6 * state_cost) == pytest.approx(0.6)
    assert np.isnan(weight_sparsity(np.zeros(4), [2], state_cost))


def test_a_cell_whose_sparsities_are_all_rounding_has_none(records):
    cell = [dict(r, sparsity=np.nan) for r in records[:3]]
    assert summarize_records(cell)['sparsity_mean'] is None
    mixed = [dict(r, sparsity=s) for r, s in zip(records[:3], (np.nan, 0.25, 0.75))]
    assert summarize_records(mixed)['sparsity_mean'] == pytest.approx(0.5)
    row = dict(summarize_records(cell), count=20, method='msd-acl', matching='full')
    assert '| - |' in report.summary_table([row])


def test_an_iteration_limit_set_for_every_solve_replaces_the_suites_budgets(tmp_path):
    spec = replace(QUICK_SPEC, overrides=(('max_iterations', 7),))
    for method in ('msd-reg', 'msd-acl', 'maxcausalent'):
        assert spec.config(method, 'task').max_iterations == 7
    plain = QUICK_SPEC
    assert plain.config('msd-acl', 'task').max_iterations == plain.acl_iterations
    assert plain.config('maxcausalent', 'full').max_iterations == plain.maxent_iterations
    # the report says which limit the solves had
    builtin = replace(spec, tasks=spec.tasks[:1], counts=(), extra_cells=(),
                      methods=('msd-acl',), matchings=('task',), few=False)
    records = run(builtin, jobs=1)
    assert records and all(r['iterations'] == 7 for r in records)
    write_report(tmp_path, builtin, records, 1.0, 'irl-msd evaluate --set max_iterations=7')
    text = (tmp_path / 'README.md').read_text()
    assert 'the method and the matching, max_iterations = 7.' in text
    assert 'MSD-ACL 300' not in text


def test_a_rescaled_task_is_the_same_task_in_other_units():
    base = builtin_task().task
    other = builtin_in_millimetres().task
    expert, expert_o = make_expert(base), make_expert(other)
    # the same controller: the same expected reward, every state x1000
    assert expert_o.expected_reward == pytest.approx(expert.expected_reward, rel=1e-10)
    mean, cov = 1e3 * expert.marginals.mean, 1e6 * expert.marginals.cov
    np.testing.assert_allclose(expert_o.marginals.mean, mean, rtol=1e-8,
                               atol=1e-10 * np.abs(mean).max())
    np.testing.assert_allclose(expert_o.marginals.cov, cov, rtol=1e-8,
                               atol=1e-10 * np.abs(cov).max())
    back = rescaled(other, 1e-3)
    for via, via_b in zip(base.via_points, back.via_points):
        np.testing.assert_allclose(via_b.goal, via.goal, rtol=1e-12)
        np.testing.assert_allclose(via_b.weight, via.weight, rtol=1e-12)


def test_a_resampled_task_keeps_the_times_of_its_steps():
    task = builtin_at_100hz().task
    base = builtin_task().task
    assert (task.dt, task.horizon) == (0.01, 491)
    assert [via.step for via in task.via_points] == [241, 491]   # 2.4 s and 4.9 s
    # noise and action cost per second are kept, the via points' weights are paid once
    np.testing.assert_allclose(task.velocity_variance, 0.1 * base.velocity_variance)
    np.testing.assert_allclose(task.action_cost, 0.1 * base.action_cost)
    np.testing.assert_allclose(task.via_points[0].weight, base.via_points[0].weight)
    assert resampled(base, 0.1).horizon == base.horizon
    with pytest.raises(ValueError, match='not a whole multiple'):
        resampled(base, 0.03)


def test_a_task_at_another_rate_is_named_by_it_and_seeded_by_that_name():
    fast = at_rate(generated_task(4), 0.01)
    assert fast.name == fast.seed_name == 'gen-04@0.01s'
    expected = resampled(generated_task(4).task, 0.01)
    assert (fast.task.dt, fast.task.horizon) == (expected.dt, expected.horizon) == (0.01, 371)
    assert [via.step for via in fast.task.via_points] == [71, 101, 271]
    np.testing.assert_array_equal(fast.task.velocity_variance, expected.velocity_variance)
    assert fast.description == generated_task(4).description + \
        '; at 0.01 s: T=371, via points at [71, 101, 271]'
    # a task sampled at that rate or faster is as it is
    hundred = builtin_at_100hz()
    assert at_rate(hundred, 0.01) is hundred and at_rate(hundred, 0.05) is hundred
    with pytest.raises(ValueError, match='not a whole multiple'):
        at_rate(builtin_task(), 0.03)


def test_the_suite_holds_the_units_and_rate_tasks():
    names = [suite_task.name for suite_task in suite_tasks()]
    assert names[:4] == ['builtin', 'arm7', 'builtin-mm', 'builtin-100hz']
    assert len(set(names)) == len(names)


def test_a_task_is_named_by_the_suite_or_by_its_generator_seed():
    from irl_msd_ros.evaluation.tasks import named_task
    assert named_task('builtin-100hz').task.horizon == 491
    assert named_task('gen-205').name == 'gen-205'          # outside the suite's seeds
    with pytest.raises(KeyError, match='arm9: a task is builtin, arm7, builtin-mm'):
        named_task('arm9')
    with pytest.raises(KeyError):
        named_task('gen-x')


def test_a_critical_step_finds_a_via_point_within_half_a_reading_interval():
    assert step_tolerance(builtin_task().task) == 0
    assert step_tolerance(builtin_at_100hz().task) == 5
    # at tolerance 0 it is the intersection of the steps
    assert matched_steps({24, 25, 50}, [25, 50]) == 2
    assert matched_steps({24}, [25]) == 0
    # each found step finds one via point at most, and each via point counts once
    assert matched_steps({239}, [241, 243], 5) == 1
    assert matched_steps({238, 240}, [241], 5) == 1
    assert matched_steps({236, 246}, [241, 247], 5) == 2   # 236 -> 241, 246 -> 247
    assert matched_steps({235}, [241], 5) == 0


def test_the_millimetre_task_draws_the_builtin_tasks_demonstrations_in_millimetres():
    from irl_msd_ros.core.expert import sample_demonstrations
    from irl_msd_ros.evaluation.suite import demonstration_seed
    metres, millimetres = builtin_task(), builtin_in_millimetres()
    assert millimetres.seed_name == 'builtin' == metres.seed_name
    assert generated_task(3).seed_name == 'gen-03'
    draws = [sample_demonstrations(make_expert(t.task), 20,
                                   demonstration_seed(t.seed_name, 4)).states
             for t in (metres, millimetres)]
    # the same draws, up to the rounding of the two experts' gains (measured: 4e-9)
    np.testing.assert_allclose(draws[1], 1e3 * draws[0], rtol=1e-7, atol=1e-7)
    # so the suite's rows of the two tasks differ only where a method depends on units
    config = SolverConfig(matching='positions')
    gaps = []
    for suite_task, states in zip((metres, millimetres), draws):
        expert = make_expert(suite_task.task)
        result = solve(suite_task.task, targets_from_states(states, config), config)
        value = hard_controller_scores(suite_task.task.dynamics(), result.policy,
                                       [suite_task.task.true_reward()],
                                       suite_task.task.initial_mean,
                                       suite_task.task.initial_cov)[0]
        gaps.append(relative_gap(value, expert.expected_reward))
    assert gaps[1] == pytest.approx(gaps[0], rel=1e-5, abs=1e-7)
