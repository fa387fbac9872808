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
a MultiThreadedExecutor spinning in a thread, and bounded waits.
"""

import itertools
import os
import threading
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from conftest import private_context  # noqa: E402
from irl_msd_ros.conversions import demonstration_to_msg  # noqa: E402
from irl_msd_ros.core.expert import make_expert, sample_demonstrations  # noqa: E402
from irl_msd_ros.core.extraction import extract_goals  # noqa: E402
from irl_msd_ros.core.irl_msd import irl_msd, MsdOptions  # noqa: E402
from irl_msd_ros.core.targets import estimate_targets  # noqa: E402
from irl_msd_ros.core.task import DEFAULT_TASK  # noqa: E402
from rclpy.executors import MultiThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

TRUE_GOALS = {25: np.array([10.0, -5.0, 3.0]), 50: np.array([20.0, 5.0, -4.0])}
# DDS domains 20-99 belong to this file (test_ros2_run.py uses 150-170)
_domains = itertools.count(int(os.environ.get('ROS_DOMAIN_ID', '44')))


class Graph:
    """Nodes in a private context, spun by a background executor."""

    def __init__(self):
        self.context = private_context(20 + next(_domains) % 80)
        self.executor = MultiThreadedExecutor(num_threads=4, context=self.context)
        self.nodes = []
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        try:
            self.executor.spin()
        except Exception:  # noqa: B902 - shutdown races end the spin
            pass

    def add(self, cls, **parameters):
        overrides = [Parameter(k, value=v) for k, v in parameters.items()]
        node = cls(context=self.context, parameter_overrides=overrides)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def probe(self, name):
        node = rclpy.create_node(name, context=self.context)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def close(self):
        # detach and stop spinning first, so that no callback runs on a destroyed entity
        for node in self.nodes:
            self.executor.remove_node(node)
        self.executor.shutdown(timeout_sec=10)
        self._thread.join(timeout=10)
        for node in self.nodes:
            node.destroy_node()
        self.context.try_shutdown()


@pytest.fixture()
def graph():
    g = Graph()
    yield g
    g.close()


def wait_for(condition, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.02)
    return False


def offline_reward(states, **options):
    task = DEFAULT_TASK
    result = irl_msd(task.dynamics(), task.initial_mean, task.initial_cov,
                     estimate_targets(states), MsdOptions(**options))
    return result


def test_demonstrator_inference_controller(graph):
    from irl_msd_ros.nodes.controller import ControllerNode
    from irl_msd_ros.nodes.demonstrator import DemonstratorNode
    from irl_msd_ros.nodes.inference import InferenceNode
    inference = graph.add(InferenceNode, ignore_velocities=True)
    controller = graph.add(ControllerNode, rate=0.0, seed=1)
    demonstrator = graph.add(DemonstratorNode, num_demos=20, period=0.02, seed=3)
    assert wait_for(lambda: inference.last_solved_count == 20 and not inference._dirty and
                    controller.policy is not None)
    # the online result is the offline result on the same demonstrations
    states = sample_demonstrations(make_expert(DEFAULT_TASK), 20, seed=3).states
    offline = offline_reward(states, ignore_velocities=True)
    assert wait_for(lambda: np.allclose(inference.last_result.state_linear,
                                        offline.state_linear, rtol=1e-5,
                                        atol=1e-6 * np.abs(offline.state_linear).max()), 20)
    goals = extract_goals(inference.last_result.state_cost, inference.last_result.state_linear,
                          DEFAULT_TASK.projection)
    for step, true in TRUE_GOALS.items():
        assert np.linalg.norm(goals.goals_task[step - 1] - true) / np.linalg.norm(true) < 0.05
    # the controller's executed mean reaches the goals
    assert wait_for(lambda: np.allclose(controller.policy.k,
                                        _policy_of(inference.last_result.reward).k), 20)
    mean = DEFAULT_TASK.task_positions(controller.planned_marginals.mean)
    for step, true in TRUE_GOALS.items():
        assert np.linalg.norm(mean[step - 1] - true) / np.linalg.norm(true) < 0.05
    assert wait_for(lambda: controller.episodes >= 3)
    assert demonstrator.published == 20


def _policy_of(reward):
    from irl_msd_ros.core.lqg import hard_backward_pass
    return hard_backward_pass(DEFAULT_TASK.dynamics(), reward).policy


def test_bad_messages_do_not_change_the_result(graph):
    from irl_msd_ros.nodes.inference import InferenceNode
    from irl_msd_ros.nodes.inference import latched
    from trajectory_msgs.msg import JointTrajectory
    inference = graph.add(InferenceNode)
    probe = graph.probe('probe')
    publisher = probe.create_publisher(JointTrajectory, 'demonstrations', latched(1000))
    demos = sample_demonstrations(make_expert(DEFAULT_TASK), 6, seed=8)
    assert wait_for(lambda: publisher.get_subscription_count() > 0, 10)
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
    assert wait_for(lambda: inference.last_solved_count == 6 and inference.rejected == bad)
    offline = offline_reward(demos.states)
    assert wait_for(lambda: np.allclose(inference.last_result.state_linear,
                                        offline.state_linear, rtol=1e-5,
                                        atol=1e-6 * np.abs(offline.state_linear).max()), 20)


def test_keeps_up_with_100_hz(graph):
    from irl_msd_ros.nodes.demonstrator import DemonstratorNode
    from irl_msd_ros.nodes.inference import InferenceNode
    inference = graph.add(InferenceNode, ignore_velocities=True)
    graph.add(DemonstratorNode, num_demos=60, period=0.01, seed=4)
    assert wait_for(lambda: inference.received == 60, 60)
    assert wait_for(lambda: inference.last_solved_count == 60, 30)
    states = sample_demonstrations(make_expert(DEFAULT_TASK), 60, seed=4).states
    offline = offline_reward(states, ignore_velocities=True)
    assert wait_for(lambda: np.allclose(inference.last_result.state_linear,
                                        offline.state_linear, rtol=1e-5,
                                        atol=1e-6 * np.abs(offline.state_linear).max()), 20)


def test_record_then_replay_gives_the_same_reward(tmp_path):
    from irl_msd_ros.nodes.demonstrator import DemonstratorNode
    from irl_msd_ros.nodes.inference import InferenceNode
    from irl_msd_ros.nodes.player import PlayerNode
    from irl_msd_ros.nodes.recorder import RecorderNode
    bag = tmp_path / 'live'
    live = Graph()
    try:
        recorder = live.add(RecorderNode, output=str(bag),
                            topics=['demonstrations', 'learned_reward'])
        inference = live.add(InferenceNode, ignore_velocities=True)
        live.add(DemonstratorNode, num_demos=10, period=0.02, seed=5)
        assert wait_for(lambda: inference.last_solved_count == 10 and not inference._dirty)
        assert wait_for(lambda: recorder.writer.message_count >= 11, 20)
        live_reward = inference.last_reward_matrices
    finally:
        live.close()
    replay = Graph()
    try:
        fresh = replay.add(InferenceNode, ignore_velocities=True)
        player = replay.add(PlayerNode, bag=str(bag), rate=0.0, topics=['/demonstrations'])
        assert wait_for(lambda: player.done)
        assert wait_for(lambda: fresh.last_solved_count == 10 and not fresh._dirty)
        assert wait_for(lambda: np.allclose(fresh.last_reward_matrices, live_reward,
                                            rtol=1e-5, atol=1e-6 * np.abs(live_reward).max()),
                        20)
    finally:
        replay.close()


def test_reset_service_and_parameter_validation(graph):
    from irl_msd_ros.nodes.inference import InferenceNode
    from std_srvs.srv import Trigger
    inference = graph.add(InferenceNode)
    result = inference.set_parameters([Parameter('method', value='magic')])[0]
    assert not result.successful and 'method' in result.reason
    result = inference.set_parameters([Parameter('min_demos', value=1)])[0]
    assert not result.successful
    assert inference.set_parameters([Parameter('sigma0_sq', value=1e3)])[0].successful
    assert inference._options.sigma0_sq == 1e3
    probe = graph.probe('probe_reset')
    client = probe.create_client(Trigger, '/inference/reset')
    assert client.wait_for_service(timeout_sec=10)
    future = client.call_async(Trigger.Request())
    assert wait_for(future.done, 10)
    assert future.result().success and inference._estimator.count == 0


def test_controller_rejects_wrong_sizes_and_keeps_its_policy(graph):
    from irl_msd_ros.conversions import array_to_multiarray, reward_to_msg
    from irl_msd_ros.nodes.controller import ControllerNode
    from irl_msd_ros.nodes.inference import latched
    from std_msgs.msg import Float64MultiArray
    controller = graph.add(ControllerNode, rate=0.0)
    probe = graph.probe('probe_controller')
    publisher = probe.create_publisher(Float64MultiArray, 'learned_reward', latched())
    assert wait_for(lambda: publisher.get_subscription_count() > 0, 10)
    good = DEFAULT_TASK.true_reward().M
    publisher.publish(reward_to_msg(good))
    assert wait_for(lambda: controller.policy is not None)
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
        assert wait_for(lambda: controller.rejected == count, 10)
    assert controller.policy is kept


def test_two_namespaces_do_not_interfere(graph):
    from irl_msd_ros.nodes.demonstrator import DemonstratorNode
    from irl_msd_ros.nodes.inference import InferenceNode
    counts = {'robot1': 4, 'robot2': 7}
    inference = {}
    for namespace, count in counts.items():
        node = InferenceNode(context=graph.context, namespace=namespace)
        graph.nodes.append(node)
        graph.executor.add_node(node)
        inference[namespace] = node
        demonstrator = DemonstratorNode(
            context=graph.context, namespace=namespace,
            parameter_overrides=[Parameter('num_demos', value=count),
                                 Parameter('period', value=0.02),
                                 Parameter('seed', value=count)])
        graph.nodes.append(demonstrator)
        graph.executor.add_node(demonstrator)
    for namespace, count in counts.items():
        assert wait_for(lambda: inference[namespace].last_solved_count == count)
    time.sleep(0.5)
    for namespace, count in counts.items():
        assert inference[namespace].received == count


def test_restarted_inference_rebuilds_the_same_result(graph):
    """Demonstrations are transient_local: a restarted node gets them all again."""
    from irl_msd_ros.nodes.demonstrator import DemonstratorNode
    from irl_msd_ros.nodes.inference import InferenceNode
    first = graph.add(InferenceNode, ignore_velocities=True)
    graph.add(DemonstratorNode, num_demos=8, period=0.02, seed=6)
    assert wait_for(lambda: first.last_solved_count == 8 and not first._dirty)
    reward = first.last_reward_matrices
    graph.executor.remove_node(first)
    graph.nodes.remove(first)
    first.destroy_node()
    second = graph.add(InferenceNode, ignore_velocities=True)
    assert wait_for(lambda: second.last_solved_count == 8 and not second._dirty)
    assert wait_for(lambda: np.allclose(second.last_reward_matrices, reward, rtol=1e-5,
                                        atol=1e-6 * np.abs(reward).max()), 20)
