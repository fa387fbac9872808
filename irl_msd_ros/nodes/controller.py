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
Controller node: executes the optimal LQG policy of the learned reward.

Subscribes ``learned_reward`` (``std_msgs/msg/Float64MultiArray``, ``r_t = -z'M_t z``);
computes the deterministic optimal controller and runs it on the simulated plant of its
``task_file`` (dynamics, noise, ``seed``).  Publishes ``joint_states`` every step (at
``rate`` Hz; 0 = as fast as the executor runs, one step per wake-up of a guard
condition, no polling timer), ``executed_trajectory`` (``JointTrajectory``) per episode
and ``expected_reward`` (``std_msgs/msg/Float64``, closed form under the learned reward).
A reward of another horizon or size is rejected and the last good policy kept; an empty
(invalidated) reward, published after the inference node's ``~/reset``, stops the
controller until the next reward.
"""

from irl_msd_ros.conversions import (
    demonstration_to_msg, float64, is_invalidated, joint_state, msg_to_reward_matrices)
from irl_msd_ros.core.containers import QuadraticReward
from irl_msd_ros.core.expert import make_expert, psd_factor
from irl_msd_ros.core.lqg import expected_rewards, hard_backward_pass, state_marginals
from irl_msd_ros.core.options import Parameter
from irl_msd_ros.core.task import resolve_task
from irl_msd_ros.nodes import (
    checked, compile_kernels, ConfigurationError, declare_all, exit_with, released_on_error,
    run)
from irl_msd_ros.qos import latched, stream
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

PARAMETERS = (
    Parameter('task_file', '', "Task file (dynamics and noise of the plant); '' = the "
              'built-in default task'),
    Parameter('seed', 0, 'Seed of the plant noise', low=0, high=2**63 - 1),
    Parameter('rate', 10.0, 'Control steps per second; 0 = as fast as possible', low=0.0,
              high=1e6),
)


class ControllerNode(Node):
    """Runs the optimal controller of the latest learned reward on a simulated arm."""

    @released_on_error
    def __init__(self, **kwargs):
        super().__init__('controller', **kwargs)
        values = checked(PARAMETERS, declare_all(
            self, PARAMETERS, read_only=tuple(p.name for p in PARAMETERS)))
        try:
            self.task = resolve_task(values['task_file'])
        except ValueError as error:
            raise ConfigurationError(f'task_file: {error}') from None
        rate = values['rate']
        self._dynamics = self.task.dynamics()
        self._rng = np.random.default_rng(values['seed'])
        self._noise = psd_factor(self._dynamics.noise)
        self.policy = None
        self.planned_marginals = None
        self.last_reward_matrices = None
        self.expected_learned = None
        self.episodes = 0
        self.rejected = 0
        self._expert_value = make_expert(self.task).expected_reward \
            if self.task.via_points else None
        self._joint_pub = self.create_publisher(JointState, 'joint_states', stream())
        self._trajectory_pub = self.create_publisher(JointTrajectory, 'executed_trajectory',
                                                     latched(10))
        self._reward_pub = self.create_publisher(Float64, 'expected_reward', latched())
        self.create_subscription(Float64MultiArray, 'learned_reward', self._on_reward,
                                 latched())
        compile_kernels(self)
        self._start_episode()
        if rate > 0:
            self.create_timer(1.0 / rate, self._step)
            self._next = None
        else:
            self._next = self.create_guard_condition(self._step_and_continue)
        self.get_logger().info(f'controller ready: T={self.task.horizon}, '
                               f'{self.task.joints} joints, rate {rate or "max"} Hz')

    def _on_reward(self, message: Float64MultiArray) -> None:
        if is_invalidated(message):
            self.policy = None
            self.get_logger().info('learned_reward invalidated (inference reset): stopped')
            return
        T, n, m = self.task.horizon, self.task.n_state, self.task.joints
        try:
            M = msg_to_reward_matrices(message, horizon=T, size=n + m + 1)
            reward = QuadraticReward(M, n)
            policy = hard_backward_pass(self._dynamics, reward).policy
        except ValueError as error:
            self.rejected += 1
            self.get_logger().warning(f'learned_reward rejected, keeping the last policy: '
                                      f'{error}')
            return
        marginals = state_marginals(self._dynamics, policy, self.task.initial_mean,
                                    self.task.initial_cov)
        starting = self.policy is None
        self.policy, self.planned_marginals = policy, marginals
        self.last_reward_matrices = M
        self.expected_learned = float(expected_rewards(reward, marginals, policy).sum())
        self._reward_pub.publish(float64(self.expected_learned))
        line = f'new policy: expected learned reward {self.expected_learned:.6g}'
        if self._expert_value is not None:
            true_value = float(expected_rewards(self.task.true_reward(), marginals,
                                                policy).sum())
            line += f', expected true reward {true_value:.2f} (expert {self._expert_value:.2f})'
        self.get_logger().info(line)
        if starting and self._next is not None:
            self._next.trigger()

    def _start_episode(self) -> None:
        task = self.task
        std = np.sqrt(task.initial_variance)
        self._t = 0
        self._states = [task.initial_mean + std * self._rng.standard_normal(task.n_state)]
        self._actions = []

    def _step_and_continue(self) -> None:
        self._step()
        if self.policy is not None:
            self._next.trigger()

    def _step(self) -> None:
        policy = self.policy
        if policy is None:
            return
        task, t = self.task, self._t
        s = self._states[-1]
        a = policy.K[t] @ s + policy.k[t]
        noise = self._noise @ self._rng.standard_normal(task.n_state)
        s = self._dynamics.A @ s + self._dynamics.B @ a + self._dynamics.b + noise
        self._actions.append(a)
        self._states.append(s)
        self._t += 1
        now = self.get_clock().now().nanoseconds
        self._joint_pub.publish(joint_state(s[:task.joints], s[task.joints:], now))
        if self._t == task.horizon - 1:
            self._trajectory_pub.publish(demonstration_to_msg(
                np.array(self._states), np.array(self._actions), task.dt, now))
            self.episodes += 1
            self._start_episode()


def main(args=None):
    exit_with(run('controller', ControllerNode, args))


if __name__ == '__main__':
    main()
