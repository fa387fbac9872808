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
Inference node: buffers demonstrations and runs IRL-MSD online.

Subscribes ``demonstrations`` (``trajectory_msgs/msg/JointTrajectory``); publishes
``learned_reward``, ``learned_goals``, ``goal_weights`` (``std_msgs/msg/Float64MultiArray``)
and ``goal_markers`` (``visualization_msgs/msg/MarkerArray``), all reliable and
transient_local.  Each demonstration updates the per-step Gaussians incrementally (a ring
buffer of ``max_demos``); once ``min_demos`` are in, the solver runs warm-started to
convergence in its own callback group, so demonstrations keep arriving while it works.
Service ``~/reset`` (``std_srvs/srv/Trigger``) clears the buffer.
"""

from collections import deque
import threading
import time

from irl_msd_ros.conversions import (
    array_to_multiarray, GOAL_LABELS, goal_markers, msg_to_demonstration, reward_to_msg)
from irl_msd_ros.core.extraction import extract_goals
from irl_msd_ros.core.irl_msd import irl_msd, METHODS, MsdOptions, STEP_RULES
from irl_msd_ros.core.targets import TargetEstimator
from irl_msd_ros.core.task import resolve_task
from irl_msd_ros.nodes import declare as declare_parameter, run
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rcl_interfaces.msg import SetParametersResult
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

SOLVER_PARAMETERS = ('method', 'sigma0_sq', 'alpha', 'ignore_velocities', 'step', 'damping',
                     'min_step', 'clip_floor', 'max_iterations', 'tolerance', 'shrinkage')


def latched(depth: int = 1) -> QoSProfile:
    """Reliable, transient_local: a node started later still gets the latest state."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


class InferenceNode(Node):
    """Online IRL-MSD on the demonstrations it receives."""

    def __init__(self, **kwargs):
        super().__init__('inference', **kwargs)

        def declare(name, default, description, read_only=False):
            return declare_parameter(self, name, default, description, read_only=read_only)

        task_file = declare('task_file', '', 'Task file (dynamics, noise, initial state, '
                            "projection; its via points are ignored); '' = the default task",
                            read_only=True)
        declare('method', 'msd-reg', 'msd-reg or msd-acl')
        declare('sigma0_sq', 1e4, 'Variance of the reference policy q0 = N(0, sigma0^2 I)')
        declare('alpha', 1.0, 'Weight of the policy KL')
        declare('ignore_velocities', False, 'Match position marginals only (eq. 4.8)')
        declare('step', '', "Step rule: anderson, adaptive, fixed or literal ('' = anderson "
                'for msd-reg, literal for msd-acl)')
        declare('damping', 0.05, 'Step of the fixed rule, in (0, 1]')
        declare('min_step', 0.01, 'Adaptive rule: below this step take a damped fallback step')
        declare('clip_floor', 1e-9, 'Eigenvalue floor of the state cost, relative to the '
                'largest target precision')
        declare('max_iterations', 1000, 'Iteration limit of one solve')
        declare('tolerance', 1e-8, 'Convergence tolerance of the solver')
        declare('shrinkage', 'oas', "Covariance shrinkage: 'oas', 'none' or a number in [0, 1]")
        declare('min_demos', 2, 'Demonstrations needed before the first solve (>= 2)')
        declare('max_demos', 1000, 'Ring buffer size: older demonstrations are dropped')
        declare('frame_id', 'world', 'Frame of goal_markers')
        try:
            self.task = resolve_task(task_file)
        except ValueError as error:
            raise ValueError(f'task_file: {error}') from None
        self._options = self._solver_options({})
        self._lock = threading.Lock()
        self._estimator = TargetEstimator(self.task.horizon, self.task.n_state)
        self._buffer = deque()
        self._dirty = False
        self._warm_start = None
        self.received = 0
        self.rejected = 0
        self.solves = 0
        self.last_result = None
        self.last_reward_matrices = None
        self.last_solved_count = 0
        """Demonstrations (in the buffer) behind the last published reward."""
        self.last_solved_received = 0
        """Value of ``received`` when the last published reward's statistics were taken."""
        self.last_solve_seconds = 0.0
        self.publish_log = deque(maxlen=1000)
        """``(time.perf_counter(), received, solve seconds)`` after each published update."""
        self.last_iterations = 0
        receive_group = MutuallyExclusiveCallbackGroup()
        solver_group = MutuallyExclusiveCallbackGroup()
        depth = max(int(self.get_parameter('max_demos').value), 1000)
        self.create_subscription(JointTrajectory, 'demonstrations', self._on_demonstration,
                                 latched(depth), callback_group=receive_group)
        self._reward_pub = self.create_publisher(Float64MultiArray, 'learned_reward', latched())
        self._goals_pub = self.create_publisher(Float64MultiArray, 'learned_goals', latched())
        self._weights_pub = self.create_publisher(Float64MultiArray, 'goal_weights', latched())
        self._markers_pub = self.create_publisher(MarkerArray, 'goal_markers', latched())
        self.create_service(Trigger, '~/reset', self._on_reset, callback_group=receive_group)
        self.create_timer(0.002, self._solve_if_needed, callback_group=solver_group)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.get_logger().info(
            f'inference ready: T={self.task.horizon}, {self.task.joints} joints, method '
            f'{self._options.method}, sigma0^2={self._options.sigma0_sq}, min_demos='
            f'{self.get_parameter("min_demos").value}')

    def _solver_options(self, overrides: dict) -> MsdOptions:
        value = {name: overrides.get(name, self.get_parameter(name).value)
                 for name in SOLVER_PARAMETERS}
        if value['method'] not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}")
        if value['step'] not in ('',) + STEP_RULES:
            raise ValueError(f"step must be '' or one of {', '.join(STEP_RULES)}")
        shrinkage = value['shrinkage']
        if shrinkage not in ('oas', 'none'):
            try:
                number = float(shrinkage)
            except ValueError:
                raise ValueError("shrinkage must be 'oas', 'none' or a number") from None
            if not 0.0 <= number <= 1.0:
                raise ValueError('shrinkage must be in [0, 1]')
        self._shrinkage = shrinkage if shrinkage in ('oas', 'none') else float(shrinkage)
        return MsdOptions(method=value['method'], sigma0_sq=float(value['sigma0_sq']),
                          alpha=float(value['alpha']),
                          ignore_velocities=bool(value['ignore_velocities']),
                          step=value['step'] or ('anderson' if value['method'] == 'msd-reg'
                                                 else None),
                          damping=float(value['damping']),
                          min_step=float(value['min_step']),
                          clip_floor=float(value['clip_floor']),
                          max_iterations=int(value['max_iterations']),
                          tolerance=float(value['tolerance']))

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        overrides = {p.name: p.value for p in parameters}
        try:
            if any(name in SOLVER_PARAMETERS for name in overrides):
                options = self._solver_options(overrides)
            else:
                options = None
            if 'min_demos' in overrides and int(overrides['min_demos']) < 2:
                raise ValueError('min_demos must be at least 2')
            if 'max_demos' in overrides and int(overrides['max_demos']) < 1:
                raise ValueError('max_demos must be at least 1')
        except (ValueError, TypeError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        with self._lock:
            if options is not None:
                if options.ignore_velocities != self._options.ignore_velocities:
                    self._warm_start = None
                self._options = options
            if 'max_demos' in overrides:
                self._trim(int(overrides['max_demos']))
            self._dirty = True
        return SetParametersResult(successful=True)

    def _trim(self, limit: int) -> None:
        while len(self._buffer) > limit:
            self._estimator.remove(self._buffer.popleft())

    def _on_demonstration(self, message: JointTrajectory) -> None:
        try:
            states, _ = msg_to_demonstration(message, joints=self.task.joints,
                                             horizon=self.task.horizon, dt=self.task.dt)
        except ValueError as error:
            self.rejected += 1
            self.get_logger().warning(f'demonstration dropped: {error}')
            return
        with self._lock:
            self._estimator.add(states)
            self._buffer.append(states)
            self._trim(int(self.get_parameter('max_demos').value))
            self.received += 1
            self._dirty = True

    def _on_reset(self, request, response):
        with self._lock:
            self._estimator.reset()
            self._buffer.clear()
            self._warm_start = None
            self._dirty = False
        response.success = True
        response.message = 'demonstration buffer cleared'
        self.get_logger().info('reset: buffer cleared')
        return response

    def _solve_if_needed(self) -> None:
        with self._lock:
            if not self._dirty or self._estimator.count < int(
                    self.get_parameter('min_demos').value):
                return
            self._dirty = False
            count, received = self._estimator.count, self.received
            targets = self._estimator.targets(shrinkage=self._shrinkage)
            options, warm = self._options, self._warm_start
        started = time.perf_counter()
        try:
            result = irl_msd(self.task.dynamics(), self.task.initial_mean,
                             self.task.initial_cov, targets, options, warm_start=warm)
        except ValueError as error:
            self.get_logger().error(f'solve failed ({count} demonstrations): {error}')
            return
        elapsed = time.perf_counter() - started
        if result.status == 'diverged':
            self.get_logger().error(f'solve diverged ({count} demonstrations); keeping the '
                                    'previous reward')
            return
        with self._lock:
            if options is self._options:
                self._warm_start = result.state
        self._publish(result)
        self.publish_log.append((time.perf_counter(), received, elapsed))
        self.last_solved_count = count
        self.last_solved_received = received
        self.last_solve_seconds = elapsed
        self.last_iterations = result.iterations
        self.solves += 1
        self.get_logger().info(
            f'update: {count} demonstrations, {result.iterations} iterations, converged '
            f'{result.converged}, {1e3 * elapsed:.1f} ms')

    def _publish(self, result) -> None:
        goals = extract_goals(result.state_cost, result.state_linear, self.task.projection)
        M = result.reward.M
        self.last_result, self.last_reward_matrices = result, M
        self._reward_pub.publish(reward_to_msg(M))
        self._goals_pub.publish(array_to_multiarray(goals.goals_task, GOAL_LABELS))
        self._weights_pub.publish(array_to_multiarray(goals.weights_task,
                                                      ['step', 'row', 'col']))
        self._markers_pub.publish(goal_markers(
            goals.goals_task, goals.weights_task, goals.critical_steps,
            self.get_parameter('frame_id').value, self.get_clock().now().nanoseconds))


def main(args=None):
    run('inference', InferenceNode, args, executor=MultiThreadedExecutor, errors=ValueError)


if __name__ == '__main__':
    main()
