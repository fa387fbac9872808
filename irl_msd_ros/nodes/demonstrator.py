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
demonstration, reliable + transient_local with a history of at least ``num_demos``) every
``period`` seconds; with ``stream_joint_states`` it also plays each demonstration on
``demonstrated_joint_states`` (``sensor_msgs/msg/JointState``) at 1/dt (the controller
owns ``joint_states``).  With ``wait_for_subscribers`` (the default) the first
demonstration waits until a subscriber on ``demonstrations`` has matched: DDS delivers
nothing to a volatile subscriber that was published before discovery matched it, which
takes 0.5-3 s across processes.  Demonstration ``i`` is the same as demonstration ``i`` of
``irl-msd simulate --seed`` with the same seed.
"""

from collections import deque
import time

from irl_msd_ros.conversions import demonstration_to_msg, joint_state
from irl_msd_ros.core.expert import make_expert, simulate
from irl_msd_ros.core.options import Parameter
from irl_msd_ros.core.task import resolve_task
from irl_msd_ros.nodes import (
    checked, ConfigurationError, declare_all, exit_with, released_on_error, run)
from irl_msd_ros.qos import demonstrations_publisher, stream
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

PARAMETERS = (
    Parameter('task_file', '', "Task file with via points; '' = the built-in default task"),
    Parameter('num_demos', 7, 'Demonstrations to publish (per loop)', low=1, high=1_000_000),
    Parameter('period', 0.2, 'Seconds between demonstrations', low=0.0, low_open=True,
              high=3600.0),
    Parameter('seed', 0, 'Random seed of the demonstrations', low=0, high=2**63 - 1),
    Parameter('loop', False, 'Keep publishing new demonstrations'),
    Parameter('stream_joint_states', False,
              'Also play each demonstration on demonstrated_joint_states at 1/dt'),
    Parameter('wait_for_subscribers', True,
              'Hold the first demonstration until a subscriber on demonstrations has '
              'matched (a volatile one receives nothing published before it matched)'),
)

WAIT_POLL = 0.05
"""Seconds between checks for a matched subscriber while the first demonstration waits."""


class DemonstratorNode(Node):
    """Publishes seeded expert demonstrations of a task."""

    @released_on_error
    def __init__(self, **kwargs):
        super().__init__('demonstrator', **kwargs)
        values = checked(PARAMETERS, declare_all(
            self, PARAMETERS, read_only=tuple(p.name for p in PARAMETERS)))
        self.num_demos = values['num_demos']
        self.loop = values['loop']
        self.stream = values['stream_joint_states']
        try:
            self.task = resolve_task(values['task_file'])
            self.expert = make_expert(self.task)
        except ValueError as error:
            raise ConfigurationError(f'task_file: {error}') from None
        self._rng = np.random.default_rng(values['seed'])
        self.published = 0
        self._pub = self.create_publisher(JointTrajectory, 'demonstrations',
                                          demonstrations_publisher(self.num_demos))
        self._period = values['period']
        self._timer = None
        self._waiting_since = None
        if values['wait_for_subscribers']:
            # polled at its own rate: the period may be an hour
            self._wait_timer = self.create_timer(WAIT_POLL, self._await_subscriber)
        else:
            self._start_publishing()
        self._stream_queue = deque()
        if self.stream:
            self._joint_pub = self.create_publisher(JointState, 'demonstrated_joint_states',
                                                    stream())
            self.create_timer(self.task.dt, self._stream_step)
        self.get_logger().info(f'demonstrator: {self.num_demos} demonstrations every '
                               f'{values["period"]} s (seed {values["seed"]}, loop '
                               f'{self.loop})')

    def _start_publishing(self) -> None:
        self._timer = self.create_timer(self._period, self._publish_next)

    def _await_subscriber(self) -> None:
        if self._pub.get_subscription_count() == 0:
            if self._waiting_since is None:
                self._waiting_since = time.monotonic()
                self.get_logger().info(f'waiting for a subscriber on {self._pub.topic_name}')
            return
        self.destroy_timer(self._wait_timer)
        if self._waiting_since is not None:
            self.get_logger().info(f'a subscriber on {self._pub.topic_name} matched after '
                                   f'{time.monotonic() - self._waiting_since:.1f} s')
        self._start_publishing()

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
    exit_with(run('demonstrator', DemonstratorNode, args))


if __name__ == '__main__':
    main()
