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
The node graph in one process, without launch (rclpy test_executor style).

Each test has a private Context in its own DDS domain (discovery on loopback only),
a SingleThreadedExecutor spinning in a thread, and bounded waits.
"""

import itertools
import os
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from irl_msd_ros.conversions import demonstration_to_msg  # noqa: E402,I100
from irl_msd_ros.core.expert import make_expert, sample_demonstrations  # noqa: E402
from irl_msd_ros.core.inference import solve, targets_from_states  # noqa: E402
from irl_msd_ros.core.options import SolverConfig  # noqa: E402
from irl_msd_ros.core.task import DEFAULT_TASK  # noqa: E402
from irl_msd_ros.graph import InProcessGraph  # noqa: E402
from irl_msd_ros.qos import demonstrations_subscription, latched  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from conftest import ROOT  # noqa: E402,I100

TRUE_GOALS = {25: np.array([10.0, -5.0, 3.0]), 50: np.array([20.0, 5.0, -4.0])}
# DDS domains 20-99 belong to this file (test_ros2_run.py uses 150-170)
_domains = itertools.count(int(os.environ.get('ROS_DOMAIN_ID', '44')))
# a transient_local subscription also gets what a transient_local publisher sent before
# it matched (the node's default is volatile): the tests' demonstrators wait for the first
# subscriber only, and a probe or a second node may be that one
LATE_JOINER = {'demonstrations_durability': 'transient_local'}


def new_graph() -> InProcessGraph:
    return InProcessGraph(20 + next(_domains) % 80)


@pytest.fixture()
def graph():
    g = new_graph()
    yield g
    g.close()


def offline(states, **options):
    config = SolverConfig.from_mapping(options)
    return solve(DEFAULT_TASK, targets_from_states(states, config), config)


def assert_same_reward(got, want):
    scale = np.abs(want.state_linear).max()
    np.testing.assert_allclose(got.state_linear, want.state_linear, rtol=1e-5,
                               atol=1e-6 * scale)
    np.testing.assert_allclose(got.reward.M, want.reward.M, rtol=1e-5,
                               atol=1e-6 * np.abs(want.reward.M).max())


def test_the_graph_spins_on_the_executor_of_the_nodes_main(graph):
    # every node's main() ends in rclpy.spin, whose global executor is single-threaded;
    # the 4-thread MultiThreadedExecutor the graph had before held the interpreter lock
    # in its re-submission loop, so the benchmarks measured another configuration
    from rclpy.executors import SingleThreadedExecutor
    assert type(graph.executor) is SingleThreadedExecutor
    with pytest.raises(ValueError, match="executor must be one of single, multi, not 'four'"):
        InProcessGraph(0, executor='four')


def test_demonstrator_inference_controller(graph):
    from irl_msd_ros.nodes.controller import ControllerNode
    from irl_msd_ros.nodes.demonstrator import DemonstratorNode
    from irl_msd_ros.nodes.inference import InferenceNode
    # Both solves stop at a tolerance far below the comparison's 1e-5: the online one
    # starts from the previous update's answer, and which updates ran depends on timing,
    # so at the default 1e-6 the two stopping points differed by up to 4.9e-5 in the
    # weakly determined entries off the covariance support (a CI run of 69863c7).
    inference = graph.add(InferenceNode, matching='positions', tolerance=1e-10,
                          **LATE_JOINER)
    controller = graph.add(ControllerNode, rate=0.0, seed=1)
    demonstrator = graph.add(DemonstratorNode, num_demos=20, period=0.02, seed=3)
    update = inference.wait_for_update(received=20)
    assert update.demonstrations == 20 and update.result.converged
    # the online result is the offline result on the same demonstrations
    states = sample_demonstrations(make_expert(DEFAULT_TASK), 20, seed=3).states
    assert_same_reward(update.result, offline(states, matching='positions', tolerance=1e-10))
    for step, true in TRUE_GOALS.items():
        assert np.linalg.norm(update.goals.goals_task[step - 1] - true) / \
            np.linalg.norm(true) < 0.05
    assert set(TRUE_GOALS) <= set(update.goals.critical_steps)
    # the controller runs the policy of that reward, and its planned mean reaches the goals
    graph.wait(lambda: controller.last_reward_matrices is not None and np.array_equal(
        controller.last_reward_matrices, update.result.reward.M), 20, 'the controller')
    mean = DEFAULT_TASK.task_positions(controller.planned_marginals.mean)
    for step, true in TRUE_GOALS.items():
        assert np.linalg.norm(mean[step - 1] - true) / np.linalg.norm(true) < 0.05
    graph.wait(lambda: controller.episodes >= 3, 30, 'three controller episodes')
    assert demonstrator.published == 20


def test_bad_messages_do_not_change_the_result(graph):
    from irl_msd_ros.nodes.inference import InferenceNode
    from trajectory_msgs.msg import JointTrajectory
    inference = graph.add(InferenceNode)
    probe = graph.probe('probe')
    publisher = probe.create_publisher(JointTrajectory, 'demonstrations', latched(1000))
    demos = sample_demonstrations(make_expert(DEFAULT_TASK), 6, seed=8)
    graph.wait(lambda: publisher.get_subscription_count() > 0, 10, 'matching')
    bad = 0
    for i, (s, a) in enumerate(zip(demos.states, demos.actions)):
        publisher.publish(demonstration_to_msg(s, a, 0.1, i))
        for breakage in range(4):
            message = demonstration_to_msg(s, a, 0.1, i)
            if breakage == 0:
                message.joint_names = ['a']
            elif breakage == 1:
                message.points = message.points[:10]
            elif breakage == 2:
                message.points[5].positions = [float('nan')] * 3
            else:
                message.points[7].time_from_start = message.points[2].time_from_start
            publisher.publish(message)
            bad += 1
    update = inference.wait_for_update(received=6)
    graph.wait(lambda: inference.rejected == bad, 20, 'every bad message rejected')
    assert update.demonstrations == 6 and inference.received == 6
    assert_same_reward(inference.latest.result, offline(demos.states))


def test_keeps_up_with_100_hz(graph):
    from irl_msd_ros.nodes.demonstrator import DemonstratorNode
    from irl_msd_ros.nodes.inference import InferenceNode
    inference = graph.add(InferenceNode, matching='positions', **LATE_JOINER)
    graph.add(DemonstratorNode, num_demos=60, period=0.01, seed=4)
    update = inference.wait_for_update(received=60, timeout=90)
    # updates coalesce: fewer solves than demonstrations, the last one on all 60
    assert update.demonstrations == 60 and update.number <= 60
    states = sample_demonstrations(make_expert(DEFAULT_TASK), 60, seed=4).states
    assert_same_reward(update.result, offline(states, matching='positions'))


def test_record_then_replay_gives_the_same_reward(tmp_path):
    from irl_msd_ros.nodes.demonstrator import DemonstratorNode
    from irl_msd_ros.nodes.inference import InferenceNode
    from irl_msd_ros.nodes.player import PlayerNode
    from irl_msd_ros.nodes.recorder import RecorderNode
    bag = tmp_path / 'live'
    with new_graph() as live:
        recorder = live.add(RecorderNode, output=str(bag),
                            topics=['demonstrations', 'learned_reward'])
        inference = live.add(InferenceNode, matching='positions', **LATE_JOINER)
        live.add(DemonstratorNode, num_demos=10, period=0.02, seed=5)
        live_update = inference.wait_for_update(received=10)
        live.wait(lambda: recorder.writer.topic_count('/demonstrations') == 10 and
                  recorder.writer.topic_count('/learned_reward') >= 1, 20, 'the recording')
    with new_graph() as replay:
        fresh = replay.add(InferenceNode, matching='positions', **LATE_JOINER)
        player = replay.add(PlayerNode, bag=str(bag), rate=0.0, topics=['/demonstrations'])
        assert player.wait_done(30)
        update = fresh.wait_for_update(received=10)
        assert_same_reward(update.result, live_update.result)


def test_player_waits_for_a_subscriber_that_starts_after_it():
    """What the launch files rely on: a volatile subscriber added later still gets all."""
    from irl_msd_ros.nodes.inference import InferenceNode
    from irl_msd_ros.nodes.player import PlayerNode
    bag = ROOT / 'bags' / 'demonstrations_7'
    with new_graph() as replay:
        player = replay.add(PlayerNode, bag=str(bag), rate=0.0, wait_for_subscribers=True)
        # without a subscriber nothing is published, however long it waits
        assert not player.wait_done(1.0) and player.published == 0
        late = replay.add(InferenceNode, demonstrations_durability='volatile')
        assert player.wait_done(30) and player.published == 7
        assert late.wait_for_update(received=7).demonstrations == 7


def test_player_waits_for_the_named_node_not_any_subscriber():
    """A recorder that subscribes first (record:=true) must not start the playback."""
    from irl_msd_ros.nodes.inference import InferenceNode
    from irl_msd_ros.nodes.player import PlayerNode
    from trajectory_msgs.msg import JointTrajectory
    bag = ROOT / 'bags' / 'demonstrations_7'
    with new_graph() as replay:
        player = replay.add(PlayerNode, bag=str(bag), rate=0.0, wait_for_nodes=['inference'])
        assert player.wait_for_nodes == ['/inference'] and player.wait_for_subscribers
        bystander = replay.probe('bystander')
        bystander.create_subscription(JointTrajectory, '/demonstrations', lambda _: None,
                                      demonstrations_subscription('volatile', 10))
        replay.wait(lambda: player._topic_publishers['/demonstrations']
                    .get_subscription_count() >= 1, 10, 'the bystander to match')
        # a matched subscriber that is not the named node: nothing is published
        assert not player.wait_done(1.0) and player.published == 0
        assert player._waiting_for() == ['/inference on /demonstrations']
        late = replay.add(InferenceNode, demonstrations_durability='volatile')
        assert player.wait_done(30) and player.published == 7
        assert late.wait_for_update(received=7).demonstrations == 7


def test_the_demonstrator_holds_its_demonstrations_until_a_subscriber_matches(graph):
    """Started before the inference node, it loses nothing to a volatile subscription."""
    from irl_msd_ros.nodes.demonstrator import DemonstratorNode
    from trajectory_msgs.msg import JointTrajectory
    waiting = graph.add(DemonstratorNode, num_demos=3, period=0.02, seed=7)
    eager = graph.add(DemonstratorNode, namespace='eager', num_demos=3, period=0.02, seed=7,
                      wait_for_subscribers=False)
    graph.wait(lambda: eager.published == 3, 10, 'the eager demonstrator')
    time.sleep(0.5)                 # 25 periods: the waiting one keeps its first
    assert waiting.published == 0
    received = []
    listener = graph.probe('listener')
    listener.create_subscription(JointTrajectory, '/demonstrations', received.append,
                                 demonstrations_subscription('volatile', 10))
    graph.wait(lambda: len(received) == 3, 20, 'three demonstrations')
    states = sample_demonstrations(make_expert(DEFAULT_TASK), 3, seed=7).states
    got = np.array([[point.positions for point in msg.points] for msg in received])
    np.testing.assert_allclose(got, states[:, :, :DEFAULT_TASK.joints])


@pytest.mark.parametrize('name', ['in ference', '2inference', 'arm1//inference', '/'])
def test_player_refuses_a_wait_for_nodes_entry_that_is_no_node_name(graph, name):
    from irl_msd_ros.nodes import ConfigurationError
    from irl_msd_ros.nodes.player import PlayerNode
    with pytest.raises(ConfigurationError, match='wait_for_nodes: .* is not a node name'):
        graph.add(PlayerNode, bag=str(ROOT / 'bags' / 'demonstrations_7'),
                  wait_for_nodes=[name])


@pytest.mark.parametrize('module, cls, parameters', [
    ('controller', 'ControllerNode', {'task_file': '/nonexistent/task.yaml'}),
    ('demonstrator', 'DemonstratorNode', {'task_file': '/nonexistent/task.yaml'}),
    ('inference', 'InferenceNode', {'min_demos': 5, 'max_demos': 3}),
    ('player', 'PlayerNode', {'bag': ''}),
    ('recorder', 'RecorderNode', {'depth': 0}),
])
def test_a_refused_node_leaves_nothing_in_the_graph(graph, module, cls, parameters):
    import importlib
    from irl_msd_ros.nodes import ConfigurationError
    node_class = getattr(importlib.import_module(f'irl_msd_ros.nodes.{module}'), cls)
    probe = graph.probe(f'probe_refused_{module}')
    # whoever keeps the error (here pytest's excinfo; a log handler, a retry loop) keeps
    # its traceback and so the half-built node: only its own constructor can release it
    with pytest.raises(ConfigurationError) as refused:
        graph.add(node_class, **parameters)
    assert str(refused.value)
    assert module not in probe.get_node_names()
    # ~/get_type_description can outlive a destroyed node in Jazzy's rclpy (its C++
    # wrapper keeps a copy of the service: ros2/rclpy#1711), refused or not
    assert not [name for name, _ in probe.get_service_names_and_types()
                if name.startswith(f'/{module}/') and
                name != f'/{module}/get_type_description']


def test_player_qualifies_relative_node_names_in_its_namespace():
    from irl_msd_ros.nodes.player import qualified_node_name
    assert qualified_node_name('inference', '/') == '/inference'
    assert qualified_node_name('inference', '/arm1') == '/arm1/inference'
    assert qualified_node_name('arm2/inference', '/arm1') == '/arm1/arm2/inference'
    assert qualified_node_name('/arm2/inference', '/arm1') == '/arm2/inference'


def test_reset_service_and_parameter_validation(graph):
    from irl_msd_ros.nodes.inference import InferenceNode
    from std_srvs.srv import Trigger
    inference = graph.add(InferenceNode)
    result = inference.set_parameters([Parameter('method', value='magic')])[0]
    assert not result.successful and 'method' in result.reason
    result = inference.set_parameters([Parameter('min_demos', value=1)])[0]
    assert not result.successful
    assert inference.set_parameters([Parameter('sigma0_sq', value=1e3)])[0].successful
    assert inference.config.sigma0_sq == 1e3
    probe = graph.probe('probe_reset')
    client = probe.create_client(Trigger, '/inference/reset')
    assert client.wait_for_service(timeout_sec=10)
    future = client.call_async(Trigger.Request())
    graph.wait(future.done, 10, 'the reset service')
    assert future.result().success and inference._estimator.count == 0


def test_the_ready_log_names_sigma0_sq_in_effect():
    from irl_msd_ros.nodes.inference import reference_text
    assert reference_text(SolverConfig(), DEFAULT_TASK) == \
        ', sigma0^2 100000 (1000 x the dynamics noise)'
    assert reference_text(SolverConfig(sigma0_sq=1e3), DEFAULT_TASK) == ', sigma0^2 1000'
    assert reference_text(SolverConfig(method='maxcausalent'), DEFAULT_TASK) == ''


def test_the_ready_log_says_how_a_faster_task_is_read(graph, tmp_path, capfd):
    from irl_msd_ros.nodes.inference import InferenceNode, rate_warning, sampling_text
    assert sampling_text(DEFAULT_TASK) == '' and rate_warning(DEFAULT_TASK) is None
    path = tmp_path / 'fast.yaml'
    path.write_text('joints: 1\ndt: 0.01\nhorizon: 30\naction_cost: 0.01\n'
                    'position_variance: 0.05\nvelocity_variance: 1.0\n'
                    'initial_variance: 0.01\nprojection: [[1.0]]\n')
    graph.add(InferenceNode, task_file=str(path))
    err = capfd.readouterr().err
    assert 'inference ready: T=30 (dt 0.01 s: critical steps read in intervals of 10 ' \
        'steps), 1 joint, method' in err
    # and a warning that the defaults were chosen at 10 Hz and the bias grows above it
    assert 'WARN' in err and 'dt 0.01 s: above 10 Hz the learned controllers' in err


def test_sigma0_sq_0_needs_dynamics_noise_at_start_and_on_change(graph, tmp_path):
    """A task without velocity noise has nothing to derive sigma0^2 from: set it."""
    from irl_msd_ros.nodes import ConfigurationError
    from irl_msd_ros.nodes.inference import InferenceNode
    path = tmp_path / 'quiet.yaml'
    path.write_text('joints: 1\ndt: 0.1\nhorizon: 10\naction_cost: 0.01\n'
                    'position_variance: 0.05\nvelocity_variance: 0.0\n'
                    'initial_variance: 0.01\nprojection: [[1.0]]\n')
    with pytest.raises(ConfigurationError, match='sigma0_sq: 0 takes the reference'):
        graph.add(InferenceNode, task_file=str(path))
    inference = graph.add(InferenceNode, task_file=str(path), sigma0_sq=1e5)
    result = inference.set_parameters([Parameter('sigma0_sq', value=0.0)])[0]
    assert not result.successful and 'sigma0_sq' in result.reason
    assert inference.config.sigma0_sq == 1e5
    # MaxCausalEnt-IRL has no reference policy: nothing to derive
    assert inference.set_parameters([Parameter('method', value='maxcausalent')])[0].successful
    assert inference.set_parameters([Parameter('sigma0_sq', value=0.0)])[0].successful


def test_parameter_changes_are_atomic(graph):
    """One invalid value in a batch rejects the whole batch: nothing changes."""
    from irl_msd_ros.nodes.inference import InferenceNode
    inference = graph.add(InferenceNode)
    before = inference.config
    results = inference.set_parameters_atomically([Parameter('sigma0_sq', value=5.0),
                                                   Parameter('tolerance', value=-1.0)])
    assert not results.successful and 'tolerance' in results.reason
    assert inference.config == before
    assert inference.get_parameter('sigma0_sq').value == before.sigma0_sq


def test_controller_rejects_wrong_sizes_and_keeps_its_policy(graph):
    from irl_msd_ros.conversions import array_to_multiarray, reward_to_msg
    from irl_msd_ros.nodes.controller import ControllerNode
    from std_msgs.msg import Float64MultiArray
    controller = graph.add(ControllerNode, rate=0.0)
    probe = graph.probe('probe_controller')
    publisher = probe.create_publisher(Float64MultiArray, 'learned_reward', latched())
    graph.wait(lambda: publisher.get_subscription_count() > 0, 10, 'matching')
    good = DEFAULT_TASK.true_reward().M
    publisher.publish(reward_to_msg(good))
    graph.wait(lambda: controller.policy is not None, 20, 'a policy')
    kept = controller.policy
    nan = good.copy()
    nan[3, 0, 0] = np.nan
    bad = [reward_to_msg(good[:40]),                        # another horizon
           reward_to_msg(good[:, :5, :5]),                  # another size
           array_to_multiarray(good[:, 0], ['step', 'row']),  # wrong layout
           reward_to_msg(nan)]
    # learned_reward keeps the latest message only: send one at a time
    for count, message in enumerate(bad, start=1):
        publisher.publish(message)
        graph.wait(lambda: controller.rejected == count, 10, f'rejection {count}')
    assert controller.policy is kept


def test_two_namespaces_do_not_interfere(graph):
    from irl_msd_ros.nodes.demonstrator import DemonstratorNode
    from irl_msd_ros.nodes.inference import InferenceNode
    counts = {'robot1': 4, 'robot2': 7}
    inference = {}
    for namespace, count in counts.items():
        inference[namespace] = graph.add(InferenceNode, namespace=namespace, **LATE_JOINER)
        graph.add(DemonstratorNode, namespace=namespace, num_demos=count, period=0.02,
                  seed=count)
    for namespace, count in counts.items():
        assert inference[namespace].wait_for_update(received=count).demonstrations == count
    time.sleep(0.5)
    for namespace, count in counts.items():
        assert inference[namespace].received == count


def test_restarted_inference_rebuilds_the_same_result(graph):
    """The demonstrator's history is transient_local: a restarted node gets it all again."""
    from irl_msd_ros.nodes.demonstrator import DemonstratorNode
    from irl_msd_ros.nodes.inference import InferenceNode
    first = graph.add(InferenceNode, matching='positions', **LATE_JOINER)
    graph.add(DemonstratorNode, num_demos=8, period=0.02, seed=6)
    reward = first.wait_for_update(received=8).result
    graph.remove(first)
    second = graph.add(InferenceNode, matching='positions', **LATE_JOINER)
    assert_same_reward(second.wait_for_update(received=8).result, reward)


def test_node_and_cli_give_the_same_result_on_the_same_bag(tmp_path):
    """Defaults are shared: ``irl-msd infer BAG`` and the node fed by the player agree."""
    import json
    from pathlib import Path
    from irl_msd_ros.cli import main
    from irl_msd_ros.nodes.inference import InferenceNode
    from irl_msd_ros.nodes.player import PlayerNode
    bag = Path(__file__).resolve().parents[1] / 'bags' / 'demonstrations_7'
    assert main(['infer', str(bag), '--quiet', '--json', str(tmp_path / 'cli.json')]) == 0
    cli = json.loads((tmp_path / 'cli.json').read_text())
    with new_graph() as graph:
        inference = graph.add(InferenceNode, **LATE_JOINER)
        player = graph.add(PlayerNode, bag=str(bag), rate=0.0)
        assert player.wait_done(30)
        update = inference.wait_for_update(received=7)
    goals = update.goals
    # the node's solve is warm-started by its earlier updates, the CLI's is cold: both stop
    # within the (relative, global) tolerance of the same fixed point
    weights = np.array(cli['weights_task'])
    assert np.linalg.norm(goals.weights_task - weights) <= 1e-5 * np.linalg.norm(weights)
    for via in DEFAULT_TASK.via_points:
        np.testing.assert_allclose(goals.goals_task[via.step - 1],
                                   cli['goals_task'][via.step - 1], rtol=1e-5)
    assert list(goals.critical_steps) == cli['critical_steps']
