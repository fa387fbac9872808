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
and how far the replayed reward is from the live one.  Each graph is an
:class:`~irl_msd_ros.graph.InProcessGraph` (a private context in its own DDS domain;
discovery stays on loopback), shut down in the order that waits for in-flight callbacks.
"""

import os
import tempfile

import numpy as np

STEP_TIMEOUT = 120.0
"""Seconds each stage of the demo may take: generous, since a loaded host (the test suite
beside a benchmark) has made the recorder alone take longer than 30 s."""


def run_demo(out: str | None, demos: int, seed: int, period: float) -> int:
    """Run the demo; return 0 on success."""
    # the demo graph is self-contained: its DDS traffic never leaves loopback
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.setdefault('ROS_DOMAIN_ID', '42')
    from irl_msd_ros.core.expert import make_expert
    from irl_msd_ros.core.lqg import expected_rewards
    from irl_msd_ros.core.task import DEFAULT_TASK
    from irl_msd_ros.graph import InProcessGraph
    from irl_msd_ros.nodes.controller import ControllerNode
    from irl_msd_ros.nodes.demonstrator import DemonstratorNode
    from irl_msd_ros.nodes.inference import InferenceNode
    from irl_msd_ros.nodes.player import PlayerNode
    from irl_msd_ros.nodes.recorder import RecorderNode
    bag = out or os.path.join(tempfile.mkdtemp(prefix='irl_msd_demo_'), 'bag')
    domain = int(os.environ['ROS_DOMAIN_ID'])
    with InProcessGraph(domain) as graph:
        recorder = graph.add(RecorderNode, output=bag)
        # the demonstrator keeps its history (transient_local): ask for it, so that a
        # demonstration published before discovery completes is not lost
        inference = graph.add(InferenceNode, demonstrations_durability='transient_local')
        controller = graph.add(ControllerNode, rate=0.0)
        graph.add(DemonstratorNode, num_demos=demos, period=period, seed=seed)
        update = inference.wait_for_update(received=demos, timeout=STEP_TIMEOUT)
        live = update.result.reward.M
        graph.wait(lambda: controller.last_reward_matrices is not None and
                   np.array_equal(controller.last_reward_matrices, live), STEP_TIMEOUT,
                   'the controller to plan on the last reward')
        graph.wait(lambda: controller.episodes >= 1, STEP_TIMEOUT, 'an executed episode')
        graph.wait(lambda: recorder.writer.topic_count('/demonstrations') == demos,
                   STEP_TIMEOUT, f'the recorder to hold {demos} demonstrations')
        marginals, policy = controller.planned_marginals, controller.policy
    with InProcessGraph(domain + 1) as graph:
        fresh = graph.add(InferenceNode, demonstrations_durability='transient_local')
        player = graph.add(PlayerNode, bag=bag, rate=0.0, topics=['/demonstrations'])
        replayed = fresh.wait_for_update(received=demos,
                                         timeout=STEP_TIMEOUT).result.reward.M
        graph.wait(lambda: player.done, STEP_TIMEOUT, 'the player')
    task = DEFAULT_TASK
    goals = update.goals
    expert = make_expert(task)
    true_value = float(expected_rewards(task.true_reward(), marginals, policy).sum())
    print(f'live graph: {demos} demonstrations (seed {seed}) -> inference (update '
          f'{update.number}: {update.result.iterations} iterations, '
          f'{1e3 * update.solve_seconds:.0f} ms) -> controller')
    print(f'{"step":>5} {"learned task-space goal":>36} {"true goal":>36}')
    for via in task.via_points:
        learned = goals.goals_task[via.step - 1]
        print(f'{via.step:>5} ' + ''.join(f'{x:>12.5f}' for x in learned) + ' ' +
              ''.join(f'{x:>12.5f}' for x in via.goal))
    print(f'critical steps (learned): {list(goals.critical_steps) or "none"}  (true: '
          f'{[via.step for via in task.via_points]})')
    gap = (expert.expected_reward - true_value) / abs(expert.expected_reward)
    print(f'controller expected true reward {true_value:.2f}, expert '
          f'{expert.expected_reward:.2f} (gap {100 * gap:.3f}%)')
    print(f'bag: {bag}')
    difference = float(np.abs(replayed - live).max() / np.abs(live).max())
    print(f'replayed through the player into a fresh inference node: max relative difference '
          f'of learned_reward {difference:.2e}')
    return 0
