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
``irl-msd demo``: the five-node graph on the default task, in one process.

demonstrator -> inference -> controller run live while the recorder writes a bag; then
the player replays the bag's demonstrations into a fresh inference node.  Prints the
learned against the true goals, the controller's expected reward beside the expert's,
and how far the replayed reward is from the live one.  Each graph has a private
context in its own DDS domain; discovery stays on loopback.
"""

import os
import tempfile
import threading
import time

import numpy as np


def _graph(domain_id: int):
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import MultiThreadedExecutor
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    executor = MultiThreadedExecutor(num_threads=4, context=context)
    thread = threading.Thread(target=executor.spin, daemon=True)
    return context, executor, thread


def _add(executor, context, nodes, cls, **parameters):
    from rclpy.parameter import Parameter
    node = cls(context=context, parameter_overrides=[Parameter(k, value=v)
                                                     for k, v in parameters.items()])
    nodes.append(node)
    executor.add_node(node)
    return node


def _close(context, executor, thread, nodes):
    for node in nodes:
        executor.remove_node(node)
    executor.shutdown(timeout_sec=10)
    thread.join(timeout=10)
    for node in nodes:
        node.destroy_node()
    context.try_shutdown()


def _wait(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise RuntimeError(f'timed out waiting for {what}')
        time.sleep(0.02)


def run_demo(out: str | None, demos: int, seed: int, period: float) -> int:
    """Run the demo; return 0 on success."""
    # the demo graph is self-contained: its DDS traffic never leaves loopback
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    from irl_msd_ros.core.expert import make_expert
    from irl_msd_ros.core.extraction import extract_goals
    from irl_msd_ros.core.task import DEFAULT_TASK
    from irl_msd_ros.nodes.controller import ControllerNode
    from irl_msd_ros.nodes.demonstrator import DemonstratorNode
    from irl_msd_ros.nodes.inference import InferenceNode
    from irl_msd_ros.nodes.player import PlayerNode
    from irl_msd_ros.nodes.recorder import RecorderNode
    bag = out or os.path.join(tempfile.mkdtemp(prefix='irl_msd_demo_'), 'bag')
    domain = int(os.environ.get('ROS_DOMAIN_ID', '42'))
    context, executor, thread = _graph(domain)
    nodes = []
    try:
        recorder = _add(executor, context, nodes, RecorderNode, output=bag)
        inference = _add(executor, context, nodes, InferenceNode, ignore_velocities=True)
        controller = _add(executor, context, nodes, ControllerNode, rate=0.0)
        _add(executor, context, nodes, DemonstratorNode, num_demos=demos, period=period,
             seed=seed)
        thread.start()
        _wait(lambda: inference.last_solved_count == demos and not inference._dirty, 120,
              'the live inference')
        live = inference.last_reward_matrices
        _wait(lambda: controller.last_reward_matrices is not None and
              np.array_equal(controller.last_reward_matrices, live), 30, 'the controller')
        _wait(lambda: controller.episodes >= 1, 30, 'an executed episode')
        _wait(lambda: recorder.writer.topic_count('/demonstrations') == demos, 30,
              'the recorder')
        result = inference.last_result
        marginals = controller.planned_marginals
        policy = controller.policy
    finally:
        _close(context, executor, thread, nodes)
    replay_context, replay_executor, replay_thread = _graph(domain + 1)
    replay_nodes = []
    try:
        fresh = _add(replay_executor, replay_context, replay_nodes, InferenceNode,
                     ignore_velocities=True)
        player = _add(replay_executor, replay_context, replay_nodes, PlayerNode, bag=bag,
                      rate=0.0, topics=['/demonstrations'])
        replay_thread.start()
        _wait(lambda: player.done and fresh.last_solved_count == demos and
              not fresh._dirty, 120, 'the replay')
        replayed = fresh.last_reward_matrices
    finally:
        _close(replay_context, replay_executor, replay_thread, replay_nodes)
    from irl_msd_ros.core.lqg import expected_rewards
    task = DEFAULT_TASK
    goals = extract_goals(result.state_cost, result.state_linear, task.projection)
    expert = make_expert(task)
    true_value = float(expected_rewards(task.true_reward(), marginals, policy).sum())
    print(f'live graph: {demos} demonstrations (seed {seed}) -> inference '
          f'({result.iterations} iterations in the last update) -> controller')
    print(f'{"step":>5} {"learned task-space goal":>36} {"true goal":>36}')
    for via in task.via_points:
        learned = goals.goals_task[via.step - 1]
        print(f'{via.step:>5} ' + ''.join(f'{x:>12.5f}' for x in learned) + ' ' +
              ''.join(f'{x:>12.5f}' for x in via.goal))
    print(f'critical steps (learned): {list(goals.critical_steps) or "none"}')
    gap = (expert.expected_reward - true_value) / abs(expert.expected_reward)
    print(f'controller expected true reward {true_value:.2f}, expert '
          f'{expert.expected_reward:.2f} (gap {100 * gap:.3f}%)')
    print(f'bag: {bag}')
    difference = float(np.abs(replayed - live).max() / np.abs(live).max())
    print(f'replayed through the player into a fresh inference node: max relative difference '
          f'of learned_reward {difference:.2e}')
    return 0
