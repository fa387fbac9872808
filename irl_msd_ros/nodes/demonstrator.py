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
Demonstrator node: an expert acting optimally on a hidden via-point reward.

Publishes ``demonstrations`` (``trajectory_msgs/msg/JointTrajectory``, one message per
demonstration, reliable + transient_local with a depth of at least ``num_demos``) every
``period`` seconds; with ``stream_joint_states`` it also plays each demonstration on
``joint_states`` (``sensor_msgs/msg/JointState``) at 1/dt.  Demonstration ``i`` is the
same as demonstration ``i`` of ``irl-msd simulate --seed`` with the same seed.
"""

from collections import deque

from irl_msd_ros.conversions import demonstration_to_msg, joint_state
from irl_msd_ros.core.expert import make_expert, simulate
from irl_msd_ros.core.task import resolve_task
from irl_msd_ros.nodes import declare, run
from irl_msd_ros.nodes.inference import latched
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory


class DemonstratorNode(Node):
    """Publishes seeded expert demonstrations of a task."""

    def __init__(self, **kwargs):
        super().__init__('demonstrator', **kwargs)

        task_file = declare(self, 'task_file', '', "Task file; '' = the built-in default task")
        self.num_demos = int(declare(self, 'num_demos', 7, 'Demonstrations to publish (per loop)'))
        period = float(declare(self, 'period', 0.2, 'Seconds between demonstrations'))
        seed = int(declare(self, 'seed', 0, 'Random seed of the demonstrations'))
        self.loop = bool(declare(self, 'loop', False, 'Keep publishing new demonstrations'))
        self.stream = bool(declare(self, 'stream_joint_states', False,
                                   'Also play each demonstration on joint_states at 1/dt'))
        if self.num_demos < 1 or period <= 0:
            raise ValueError('num_demos must be >= 1 and period > 0')
        self.task = resolve_task(task_file)
        self.expert = make_expert(self.task)
        self._rng = np.random.default_rng(seed)
        self.published = 0
        self._pub = self.create_publisher(JointTrajectory, 'demonstrations',
                                          latched(max(self.num_demos, 1000)))
        self._timer = self.create_timer(period, self._publish_next)
        self._stream_queue = deque()
        if self.stream:
            self._joint_pub = self.create_publisher(JointState, 'joint_states', 10)
            self.create_timer(self.task.dt, self._stream_step)
        self.get_logger().info(f'demonstrator: {self.num_demos} demonstrations every '
                               f'{period} s (seed {seed}, loop {self.loop})')

    def _publish_next(self) -> None:
        if self.published >= self.num_demos and not self.loop:
            self._timer.cancel()
            return
        task = self.task
        demo = simulate(task.dynamics(), self.expert.policy, task.initial_mean,
                        task.initial_cov, 1, self._rng)
        stamp = self.get_clock().now().nanoseconds
        self._pub.publish(demonstration_to_msg(demo.states[0], demo.actions[0], task.dt,
                                               stamp))
        self.published += 1
        if self.stream:
            self._stream_queue.extend(demo.states[0])

    def _stream_step(self) -> None:
        if self._stream_queue:
            state = self._stream_queue.popleft()
            joints = self.task.joints
            self._joint_pub.publish(joint_state(state[:joints], state[joints:],
                                                self.get_clock().now().nanoseconds))


def main(args=None):
    run('demonstrator', DemonstratorNode, args)


if __name__ == '__main__':
    main()
