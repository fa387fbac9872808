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
"""benchmarks/summary.py: the merged table and the target checks of ``make bench``."""

import copy
from pathlib import Path
import sys

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import summary  # noqa: E402


def _inputs(ms_50x3: float, ms_1000x7: float, acl_seconds: float, converged=True):
    def row(horizon, joints, ms):
        status = 'converged' if converged or (horizon, joints) != (1000, 7) else \
            'max_iterations'
        methods = {'msd-reg': {'ms_per_iteration': ms, 'status': status, 'iterations': 20,
                               'seconds_to_converged': 20 * ms / 1e3},
                   'msd-acl': {'ms_per_iteration': 2 * ms},
                   'maxcausalent': {'ms_per_iteration': 3 * ms}}
        if horizon == 50:        # a row measured before the set-up had its own column has none
            methods['msd-reg']['setup_ms'] = 4.25
        cost = {'evaluation_ms': ms / 2, 'gflops': 1.5, 'fraction_of_batched_matmul': 0.05,
                'fraction_of_large_matmul': 0.04, 'numpy_evaluation_ms': 20 * ms,
                'numba_speedup': 40.0}
        return {'horizon': horizon, 'joints': joints, 'methods': methods,
                'msd_reg_evaluation': cost}
    core = {'machine': {'python': '3.11', 'numpy': '2', 'numba': '0.6', 'processor': 'x',
                        'cpus': 2},
            'matmul': {'batched_22_gflops': 30.0, 'large_1024_gflops': 40.0},
            'grid': [row(50, 3, ms_50x3), row(1000, 7, ms_1000x7)],
            'arm7_30_demonstrations': {m: {'cold_seconds': 0.1, 'cold_iterations': 20,
                                           'converged': True, 'update_iterations_median': 18,
                                           'update_iterations_cold_median': 20,
                                           'update_ms_median': 90.0, 'update_ms_max': 120.0}
                                       for m in ('positions', 'task')},
            'maxent_ratio': {'maxent_iterations': 10000, 'maxent_gap': 0.05,
                             'maxent_seconds': 10.0, 'methods': {
                                 'msd-reg sigma0^2=1000': {'iterations': None,
                                                           'best_gap': 0.18},
                                 'msd-acl sigma0^2=1000': {
                                     'iterations': 5, 'seconds': acl_seconds,
                                     'ratio': 10.0 / acl_seconds},
                                 # a non-default step is shown, not read by the target
                                 'msd-acl sigma0^2=1000, acl_step=3': {
                                     'iterations': 1, 'seconds': acl_seconds / 5,
                                     'ratio': 50.0 / acl_seconds}}},
            'compile': {'first_process_warm_up_s': 8.0, 'first_process_first_solve_s': 0.02,
                        'second_process_warm_up_s': 0.5,
                        'second_process_first_solve_s': 0.011, 'warmed_solve_s': 0.01,
                        'second_process_first_over_warmed': 1.1}}
    bags = {'write_per_s': 9000.0, 'write_messages_per_s': 3600.0,
            'read_deserialize_per_s': 2000.0, 'read_deserialize_messages_per_s': 2800.0}
    latency = {'online': [
        {'task': 'builtin', 'matching': 'positions', 'median_ms': 15.0, 'p90_ms': 18.0,
         'p99_ms': 20.0, 'max_ms': 22.0, 'median_solve_ms': 9.0},
        {'task': 'builtin', 'matching': 'full', 'median_ms': 25.0, 'p90_ms': 30.0,
         'p99_ms': 35.0, 'max_ms': 40.0, 'median_solve_ms': 18.0, 'median_arrival_ms': 2.5,
         'median_wait_ms': 0.25, 'median_statistics_ms': 1.0, 'median_after_ms': 3.0},
        {'task': 'arm7', 'matching': 'positions', 'median_ms': 120.0, 'p90_ms': 150.0,
         'p99_ms': 200.0, 'max_ms': 210.0, 'median_solve_ms': 100.0}]}
    soak = {'windows': [{'p50_ms': 10.0, 'p99_ms': 25.0}, {'p50_ms': 10.0, 'p99_ms': 40.0}]}
    return core, bags, latency, soak


def test_targets_follow_the_measurements():
    merged, table = summary.build(*_inputs(0.3, 20.0, 0.005))
    goals = merged['goals']
    assert goals['ms_per_iteration_50x3']['met']
    assert not goals['ms_per_iteration_1000x7']['met']
    assert goals['ms_per_iteration_1000x7']['factor_from_goal'] == pytest.approx(20 / 15)
    assert goals['maxent_ratio_1e3']['measured'] == pytest.approx(2000.0)
    assert goals['maxent_ratio_1e3']['met']
    assert '| msd-acl sigma0^2=1000, acl_step=3 | 1 | 1.0 ms | 10000x |' in table
    # the slower of the two built-in variants decides
    assert goals['latency_builtin_median_ms']['measured'] == 25.0
    assert not goals['latency_builtin_median_ms']['met']
    assert goals['latency_arm7_median_ms']['met']
    assert goals['soak_p99_over_median']['measured'] == pytest.approx(4.0)
    assert not goals['soak_p99_over_median']['met']
    assert goals['bag_write_per_s']['met'] and not goals['bag_read_per_s']['met']
    assert goals['msd_reg_converged_everywhere']['measured'] == 1.0
    assert '| 1000 | 7 | 20.000 | - |' in table and '1.33x off' in table
    assert '| 50 | 3 | 0.300 | 4.2 |' in table
    # where the latency went, and '-' for a row measured before the parts were
    assert '| builtin | full | 25.0 | 30.0 | 35.0 | 40.0 | 18.0 | 2.5 | 0.2 | 1.0 | 3.0 |' \
        in table
    assert '| builtin | positions | 15.0 | 18.0 | 20.0 | 22.0 | 9.0 | - | - | - | - |' in table


def test_the_iteration_cost_is_the_slope_and_the_set_up_the_rest(monkeypatch):
    import bench_core

    class _Result:
        def __init__(self, iterations):
            self.iterations = iterations

    def fake_run(task, targets, method, *, max_iterations, tolerance=None):
        # 7 ms of set-up, 0.5 ms per iteration up to convergence at 13 (tolerance None:
        # the method's own), 0.1 ms per iteration past it
        count = max_iterations if tolerance is not None else min(max_iterations, converges)
        past = max(count - 13, 0)
        return _Result(count), 0.007 + 0.0005 * (count - past) + 0.0001 * past

    monkeypatch.setattr(bench_core, 'run_method', fake_run)
    converges = 13
    cost = bench_core.iteration_cost(None, None, 'msd-reg', 100)
    assert cost['ms_per_iteration'] == pytest.approx(0.5)      # iterations 3..13 only
    assert cost['setup_ms'] == pytest.approx(7.0)
    assert cost['timed_iterations'] == 13
    assert cost['ms_per_iteration_with_setup'] == pytest.approx((7.0 + 6.5) / 13)
    converges = 3        # stops at once: timed over 100 iterations without a stop
    cost = bench_core.iteration_cost(None, None, 'msd-reg', 100)
    assert cost['timed_iterations'] == 100
    assert cost['ms_per_iteration'] == pytest.approx((0.5 * 11 + 0.1 * 87) / 98)


def test_a_per_iteration_slope_below_its_evaluation_reads_the_evaluation():
    core, bags, latency, soak = _inputs(0.3, 20.0, 0.005)
    core['grid'][0]['msd_reg_evaluation']['evaluation_ms'] = 0.5     # above the 0.3 slope
    goals = summary.build(core, bags, latency, soak)[0]['goals']
    assert goals['ms_per_iteration_50x3']['measured'] == pytest.approx(0.5)
    assert not goals['ms_per_iteration_50x3']['met']
    assert goals['ms_per_iteration_1000x7']['measured'] == pytest.approx(20.0)


def test_a_missed_ratio_and_a_cell_that_did_not_converge_are_reported():
    merged, table = summary.build(*_inputs(2.0, 10.0, 0.02, converged=False))
    goals = merged['goals']
    assert not goals['maxent_ratio_1e3']['met']
    assert goals['maxent_ratio_1e3']['factor_from_goal'] == pytest.approx(2.0)
    assert goals['msd_reg_converged_everywhere']['measured'] == 0.5
    assert '(max_iterations)' in table and 'never (best gap 18.000%)' in table


def test_the_ratio_target_reads_the_smaller_of_the_default_and_full_state_comparisons():
    core, bags, latency, soak = _inputs(0.3, 10.0, 0.005)
    default = summary.build(core, bags, latency, soak)[0]['goals']['maxent_ratio_1e3']
    assert default['measured'] == pytest.approx(2000.0)      # files with one comparison
    full = copy.deepcopy(core['maxent_ratio'])
    full['matching'] = 'full'
    full['methods']['msd-acl sigma0^2=1000']['ratio'] = 800.0
    core['maxent_ratio_full_state'] = full
    merged, table = summary.build(core, bags, latency, soak)
    assert merged['goals']['maxent_ratio_1e3']['measured'] == pytest.approx(800.0)
    assert not merged['goals']['maxent_ratio_1e3']['met']
    assert "## Time to MaxCausalEnt-IRL's gap, default task, full matching (same run)" in table
    assert '| msd-acl sigma0^2=1000 | 5 | 5.0 ms | 800x |' in table


def test_without_a_soak_run_its_target_is_unmeasured():
    core, bags, latency, _ = _inputs(0.3, 10.0, 0.005)
    merged, table = summary.build(core, bags, latency, None)
    assert merged['goals']['soak_p99_over_median']['measured'] is None
    assert not merged['goals']['soak_p99_over_median']['met']


@pytest.mark.parametrize('name', ['latency', 'soak'])
@pytest.mark.parametrize('executor', ['multi', None])
def test_a_run_on_another_executor_than_the_nodes_is_refused(tmp_path, name, executor):
    import json
    inputs = dict(zip(('core', 'bags', 'latency', 'soak'), _inputs(0.3, 10.0, 0.005)))
    for key in ('latency', 'soak'):
        inputs[key]['executor'] = 'single'
    if executor is None:      # written before the key: the multi-threaded graph's
        del inputs[name]['executor']
    else:
        inputs[name]['executor'] = executor
    for key, value in inputs.items():
        (tmp_path / f'results_{key}.json').write_text(json.dumps(value))
    with pytest.raises(SystemExit, match=f"results_{name}.json was measured on the 'multi'"):
        summary.main(['--dir', str(tmp_path)])
    assert not (tmp_path / 'RESULTS.md').exists()
    inputs[name]['executor'] = 'single'
    (tmp_path / f'results_{name}.json').write_text(json.dumps(inputs[name]))
    assert summary.main(['--dir', str(tmp_path)]) == 0
    assert '| soak: worst window p99 / median latency | <= 3 | 4 |' in \
        (tmp_path / 'RESULTS.md').read_text()
