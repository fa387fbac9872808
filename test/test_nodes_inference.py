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
The inference node's solver thread, with the solve itself replaced (no DDS).

The solver runs on a thread of its own, outside the executor.  These tests hold a solve
inside :func:`irl_msd_ros.core.inference.solve` to place a reset or an error exactly
where a race or a lost thread would show.
"""

import threading

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from conftest import module_context  # noqa: E402,I100
from irl_msd_ros.conversions import demonstration_to_msg  # noqa: E402
from irl_msd_ros.core.expert import make_expert, sample_demonstrations  # noqa: E402
from irl_msd_ros.core.task import DEFAULT_TASK  # noqa: E402
import irl_msd_ros.nodes.inference as inference  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402


# a DDS domain outside the ranges of the graph and colcon tests
context = module_context(101)


@pytest.fixture
def node(context):
    made = inference.InferenceNode(context=context)
    yield made
    made.destroy_node()


def feed(node, count: int, seed: int) -> None:
    demos = sample_demonstrations(make_expert(DEFAULT_TASK), count, seed=seed)
    for s, a in zip(demos.states, demos.actions):
        node._on_demonstration(demonstration_to_msg(s, a, DEFAULT_TASK.dt, 0))


class HeldSolve:
    """Replaces ``solve`` in the node's module: each call waits until released."""

    def __init__(self, monkeypatch, fail_first: bool = False):
        self.entered = threading.Event()
        self.release = threading.Event()
        self.fail_first = fail_first
        self.calls = 0
        self._solve = inference.solve
        monkeypatch.setattr(inference, 'solve', self)

    def __call__(self, *args, **kwargs):
        self.calls += 1
        self.entered.set()
        assert self.release.wait(30), 'the test never released the solve'
        if self.fail_first and self.calls == 1:
            raise RuntimeError('injected solver failure')
        return self._solve(*args, **kwargs)


def test_a_reset_during_a_solve_discards_its_outputs(node, monkeypatch):
    held = HeldSolve(monkeypatch)
    feed(node, 3, seed=1)
    assert held.entered.wait(30), 'the solver thread did not start a solve'
    node._on_reset(Trigger.Request(), Trigger.Response())
    held.release.set()
    # the held solve finishes within milliseconds; its outputs must not appear
    with pytest.raises(TimeoutError):
        node.wait_for_update(timeout=3)
    assert node.latest is None and not node.updates
    feed(node, 4, seed=2)
    latest = node.wait_for_update(received=4, timeout=60)
    # only updates of the demonstrations after the reset: the held one was discarded
    assert latest.demonstrations == 4
    assert all(record.received <= 4 for record in node.updates)


def test_the_solver_thread_survives_an_unexpected_error(node, monkeypatch):
    held = HeldSolve(monkeypatch, fail_first=True)
    feed(node, 3, seed=3)
    assert held.entered.wait(30)
    held.release.set()
    feed(node, 2, seed=4)
    latest = node.wait_for_update(received=5, timeout=60)
    assert held.calls >= 2
    assert latest.demonstrations == 5 and np.all(np.isfinite(latest.result.reward.M))


def test_destroying_the_node_stops_its_solver_thread(context):
    made = inference.InferenceNode(context=context)
    thread = made._solver
    assert thread.is_alive()
    made.destroy_node()
    assert not thread.is_alive()


def test_destroying_the_node_does_not_wait_for_a_long_solve(context, monkeypatch):
    monkeypatch.setattr(inference, 'SOLVER_STOP_TIMEOUT', 0.2)
    held = HeldSolve(monkeypatch)
    made = inference.InferenceNode(context=context)
    feed(made, 3, seed=5)
    assert held.entered.wait(30)
    made.destroy_node()   # returns after the timeout, the solve still held
    assert made._solver.is_alive()
    held.release.set()
    made._solver.join(30)
    assert not made._solver.is_alive() and made.latest is None


def test_an_update_reports_the_covariance_support(node, monkeypatch):
    reported = []
    original = inference.inference_diagnostics

    def recorded(name, stamp, level, message, values):
        reported.append(dict(values))
        return original(name, stamp, level, message, values)

    monkeypatch.setattr(inference, 'inference_diagnostics', recorded)
    feed(node, 20, seed=6)
    latest = node.wait_for_update(received=20, timeout=60)
    support = latest.result.extras['support']
    assert {25, 50} <= set(support)
    assert reported[-1]['covariance matched at steps'] == list(support)
    # goals (learned_goals) only on the support and its shoulder: NaN everywhere else
    from irl_msd_ros.core.extraction import GOAL_READ_WEIGHT
    off = np.flatnonzero(latest.result.extras['support_weights'] < GOAL_READ_WEIGHT)
    assert off.size > DEFAULT_TASK.horizon // 2
    assert np.all(np.isnan(latest.goals.goals_task[off]))
    assert np.all(np.isfinite(latest.goals.goals_task[[24, 49]]))


def test_an_update_records_where_its_latency_went(node):
    """Record received -> taken up -> solved -> published, in order (bench_latency reads them)."""
    feed(node, 3, seed=2)
    latest = node.wait_for_update(received=3, timeout=60)
    for update in [latest, *node.updates]:
        assert update.received_at <= update.started_at <= update.solved_at
        assert update.solved_at <= update.published_at
        # the statistics are computed between taking the update up and solving
        assert update.solved_at - update.solve_seconds >= update.started_at
    assert latest.solved_at == node.updates[-1].solved_at


def test_msd_acl_online_updates_continue_its_sum_and_publish_goals(context):
    """
    MSD-ACL in the node: each update continues the last one's summed state terms.

    After its first update (cold) every later one starts from the warm start of the one
    before, so the sum goes on growing across updates; its goals are read from that sum
    and are determined at both via points.
    """
    from rclpy.parameter import Parameter
    made = inference.InferenceNode(context=context, parameter_overrides=[
        Parameter('method', value='msd-acl'), Parameter('max_iterations', value=20)])
    try:
        feed(made, 10, seed=3)
        first = made.wait_for_update(received=10, timeout=60)
        feed(made, 10, seed=4)
        latest = made.wait_for_update(received=20, timeout=60)
        assert latest.result.method == 'msd-acl' and latest.result.iterations == 20
        for step, goal in ((25, [10.0, -5.0, 3.0]), (50, [20.0, 5.0, -4.0])):
            error = np.linalg.norm(latest.goals.goals_task[step - 1] - goal)
            assert error < 0.2 * np.linalg.norm(goal)
        # each iteration adds a clipped (positive semi-definite) cost, so the summed weight
        # at a via point grows over the updates' iterations, at least 40 here; a cold
        # start of 20 begins again from zero (how many updates the node made before each
        # wait returned depends on the thread's timing, so no factor is asserted)
        from irl_msd_ros.core.inference import targets_from_states
        states = np.concatenate([sample_demonstrations(make_expert(DEFAULT_TASK), 10,
                                                       seed=seed).states for seed in (3, 4)])
        cold = inference.solve(DEFAULT_TASK, targets_from_states(states, made.config),
                               made.config)
        weight = [r.state_cost[24].trace() for r in (first.result, latest.result, cold)]
        assert weight[1] > weight[0] and weight[1] > weight[2]
    finally:
        made.destroy_node()


@pytest.mark.parametrize('matching,step', [('full', '1'), ('task', '0.25')])
def test_the_ready_log_names_msd_acls_step_in_effect(context, capfd, matching, step):
    from rclpy.parameter import Parameter
    made = inference.InferenceNode(context=context, parameter_overrides=[
        Parameter('method', value='msd-acl'), Parameter('matching', value=matching)])
    made.destroy_node()
    assert f'method msd-acl ({matching} matching, step literal of {step}, sigma0^2 100000 ' \
        '(1000 x the dynamics noise))' in capfd.readouterr().err
