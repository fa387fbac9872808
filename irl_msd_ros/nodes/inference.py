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

Subscribes ``demonstrations`` (``trajectory_msgs/msg/JointTrajectory``; reliable, volatile
by default so that any publisher matches: ``demonstrations_durability``).  Publishes, all
reliable + transient_local and each tied to its update by a leading ``'update <n>'``
dimension or text: ``learned_reward``, ``learned_goals``, ``goal_weights``
(``std_msgs/msg/Float64MultiArray``), ``goal_markers`` (``visualization_msgs/msg/
MarkerArray``) and its state on ``/diagnostics`` (``diagnostic_msgs/msg/DiagnosticArray``).

Each demonstration updates the per-step Gaussians incrementally (a ring buffer of
``max_demos``) and wakes the node's solver thread, which runs warm-started to
convergence; demonstrations keep arriving while it works, and those that arrive during a
solve are merged into the next update.  The solver runs on a thread of its own, not as an
executor callback: rclpy 7.1's ``MultiThreadedExecutor`` re-submits a callback that waits
in its thread pool over and over (ros2/rclpy#1452), a loop that holds the interpreter
lock the solver needs.  Every callback left on the executor is short, so the node spins
on the default single-threaded one.

Service ``~/reset`` (``std_srvs/srv/Trigger``) clears the buffer and publishes empty
results ("no current reward").  The solver options are the ones of
:mod:`irl_msd_ros.core.options`, declared with their descriptions and ranges; a change is
validated as a whole (a rejected set changes nothing) and triggers a new solve.
"""

from collections import deque
from dataclasses import dataclass
import math
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from irl_msd_ros.cdr import demonstration_from_cdr
from irl_msd_ros.conversions import (
    array_to_multiarray, GOAL_LABELS, goal_markers, inference_diagnostics, invalidated_reward,
    msg_to_demonstration, reward_to_msg, WEIGHT_LABELS)
from irl_msd_ros.core.extraction import Goals, reading_stride
from irl_msd_ros.core.inference import solve, summarize
from irl_msd_ros.core.options import (
    MSD_METHODS, Parameter, PARAMETERS, SIGMA0_NOISE_RATIO, SolverConfig)
from irl_msd_ros.core.results import SolverResult
from irl_msd_ros.core.targets import TargetEstimator
from irl_msd_ros.core.task import resolve_task
from irl_msd_ros.nodes import (
    checked, compile_kernels, ConfigurationError, declare_all, exit_with, rejection,
    released_on_error, run)
from irl_msd_ros.qos import demonstrations_subscription, DURABILITIES, latched
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

NODE_PARAMETERS = (
    Parameter('task_file', '', 'Task file (dynamics, noise, initial state, projection; its '
              "via points are ignored); '' = the built-in default task"),
    Parameter('min_demos', 2, 'Demonstrations needed before the first solve', low=2,
              high=1_000_000),
    Parameter('max_demos', 1000, 'Ring buffer size: older demonstrations are dropped',
              low=2, high=1_000_000),
    Parameter('demonstrations_durability', 'volatile', 'Durability requested on '
              'demonstrations: volatile matches every publisher; transient_local also '
              'receives the history of transient_local publishers that started earlier, '
              'but refuses volatile ones', choices=tuple(DURABILITIES)),
    Parameter('frame_id', 'world', 'Frame of goal_markers'),
    Parameter('diagnostics_period', 1.0, 'Seconds between diagnostics when nothing '
              'changes', low=0.0, low_open=True, high=3600.0),
)
"""The node's own parameters (the solver options come from ``PARAMETERS``)."""
READ_ONLY = ('task_file', 'demonstrations_durability', 'diagnostics_period')
UPDATE_LOG = 10000
"""Updates kept in :attr:`InferenceNode.updates`."""
SOLVER_STOP_TIMEOUT = 10.0
"""Seconds ``destroy_node`` waits for an update in progress before it goes on without it."""
LEVELS = {'ok': DiagnosticStatus.OK, 'warn': DiagnosticStatus.WARN,
          'error': DiagnosticStatus.ERROR}


@dataclass(frozen=True)
class Update:
    """One published update of the node (what its outputs of this number are)."""

    number: int
    """The update number in the outputs' layout and in the diagnostics."""
    demonstrations: int
    """Demonstrations in the buffer behind it."""
    received: int
    """Demonstrations received in all (valid ones) when its statistics were taken."""
    result: SolverResult
    goals: Goals
    solve_seconds: float
    """Wall-clock time of the solve."""
    solve_cpu_seconds: float
    """CPU time of the solver thread during the solve: far below ``solve_seconds`` when the
    thread waited (for the CPU, or for the interpreter lock held by another thread)."""
    published_at: float
    """``time.perf_counter()`` right after the outputs were published."""
    received_at: float
    """``time.perf_counter()`` when the newest demonstration behind it had been buffered."""
    started_at: float
    """``time.perf_counter()`` when the solver thread took it up (before the statistics)."""
    solved_at: float
    """``time.perf_counter()`` when its solve ended."""


@dataclass(frozen=True)
class UpdateRecord:
    """What :attr:`InferenceNode.updates` keeps of an update (a few numbers, no arrays)."""

    number: int
    demonstrations: int
    received: int
    iterations: int
    converged: bool
    solve_seconds: float
    solve_cpu_seconds: float
    published_at: float
    """``time.perf_counter()`` right after the outputs were published."""
    received_at: float
    """``time.perf_counter()`` when the newest demonstration behind it had been buffered:
    ``published_at - received_at`` is the node's own share of the latency."""
    started_at: float
    """``time.perf_counter()`` when the solver thread took it up (before the statistics):
    ``started_at - received_at`` is the wait for the solver thread."""
    solved_at: float
    """``time.perf_counter()`` when its solve ended: ``published_at - solved_at`` is the
    goals' extraction and the publishing."""


def reference_text(config: SolverConfig, task) -> str:
    """
    ``', sigma0^2 100000 (1000 x the dynamics noise)'`` for the ready log, or ``''``.

    :raises ValueError: where ``sigma0_sq`` 0 has no dynamics noise to derive it from.
    """
    if config.method not in MSD_METHODS:
        return ''
    value = config.reference_variance(task.dynamics())
    derived = f' ({SIGMA0_NOISE_RATIO:g} x the dynamics noise)' if not config.sigma0_sq else ''
    return f', sigma0^2 {value:g}{derived}'


def sampling_text(task) -> str:
    """
    ``' (dt 0.01 s: critical steps read in intervals of 10 steps)'`` for the ready log.

    ``''`` at 10 Hz and slower, where the critical-step rule reads single steps
    (:func:`~irl_msd_ros.core.extraction.reading_stride`).
    """
    stride = reading_stride(task.dt)
    if stride == 1:
        return ''
    return f' (dt {task.dt:g} s: critical steps read in intervals of {stride} steps)'


def rate_warning(task) -> str | None:
    """
    Return the start-up warning for a task sampled faster than 10 Hz, or ``None``.

    Every default was chosen at 10 Hz, and above it IRL-MSD's own bias grows (README,
    "Units and sampling rate"; docs/math.md section 3): a user on a fast arm should know.
    """
    if reading_stride(task.dt) == 1:
        return None
    return (f'dt {task.dt:g} s: above 10 Hz the learned controllers of msd-reg and msd-acl '
            "were measured further from the demonstrator's than at 10 Hz, most on long "
            'stretches before a single via point; the goals and critical steps much less '
            "(README, 'Units and sampling rate')")


class InferenceNode(Node):
    """Online IRL-MSD on the demonstrations it receives."""

    @released_on_error
    def __init__(self, **kwargs):
        super().__init__('inference', **kwargs)
        own = checked(NODE_PARAMETERS, declare_all(self, NODE_PARAMETERS,
                                                   read_only=READ_ONLY))
        solver = declare_all(self, PARAMETERS)
        try:
            self.config = SolverConfig.from_mapping(solver)
            self.task = resolve_task(own['task_file'])
            sigma0_sq = reference_text(self.config, self.task)
        except ValueError as error:
            raise ConfigurationError(str(error)) from None
        self._check_buffer_limits(own['min_demos'], own['max_demos'])
        self._settings = own
        self._lock = threading.Lock()
        self._updated = threading.Condition(self._lock)
        self._work = threading.Condition(self._lock)
        self._stopping = False
        self._estimator = TargetEstimator(self.task.horizon, self.task.n_state)
        self._buffer = deque()
        self._pending = False
        self._warm_start = None
        self._received = 0
        self._received_at = math.nan
        self._rejected = 0
        self._number = 0
        self._resets = 0
        self._latest: Update | None = None
        self._log: deque[UpdateRecord] = deque(maxlen=UPDATE_LOG)
        self._status = ('warn', 'waiting for demonstrations')
        # raw: the CDR bytes decode straight to arrays (cdr.demonstration_from_cdr, 0.17 ms
        # for the built-in task) instead of 50 point objects and their conversion (1.2 ms)
        self.create_subscription(
            JointTrajectory, 'demonstrations', self._on_demonstration,
            demonstrations_subscription(own['demonstrations_durability'], own['max_demos']),
            raw=True)
        self._reward_pub = self.create_publisher(Float64MultiArray, 'learned_reward', latched())
        self._goals_pub = self.create_publisher(Float64MultiArray, 'learned_goals', latched())
        self._weights_pub = self.create_publisher(Float64MultiArray, 'goal_weights', latched())
        self._markers_pub = self.create_publisher(MarkerArray, 'goal_markers', latched())
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_timer(own['diagnostics_period'], self._publish_diagnostics)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        compile_kernels(self)
        self._solver = threading.Thread(target=self._solver_loop, daemon=True,
                                        name=f'{self.get_name()}-solver')
        self._solver.start()
        step = self.config.step_rule
        if self.config.method == 'msd-acl':
            step += f' of {self.config.acl_step_in_effect:g}'
        self.get_logger().info(
            f'inference ready: T={self.task.horizon}{sampling_text(self.task)}, '
            f'{self.task.joints} joint{"" if self.task.joints == 1 else "s"}, method '
            f'{self.config.method} ({self.config.matching} matching, step {step}'
            f'{sigma0_sq}), min_demos={own["min_demos"]}, demonstrations '
            f'{own["demonstrations_durability"]}')
        warning = rate_warning(self.task)
        if warning is not None:
            self.get_logger().warning(warning)

    # --- public state (tests, benchmarks, the demo) -------------------------------------

    @property
    def received(self) -> int:
        """Return the valid demonstrations received since the start (or the last reset)."""
        return self._received

    @property
    def rejected(self) -> int:
        """Demonstrations dropped as malformed."""
        return self._rejected

    @property
    def updates(self) -> tuple[UpdateRecord, ...]:
        """Return the last :data:`UPDATE_LOG` updates' records, oldest first (latency tools)."""
        with self._lock:
            return tuple(self._log)

    @property
    def latest(self) -> Update | None:
        """Return the last published update (``None`` before the first or after a reset)."""
        return self._latest

    def wait_for_update(self, *, received: int | None = None, after: int = 0,
                        timeout: float = 60.0) -> Update:
        """
        Block until an update numbered above ``after`` is published.

        With ``received``, the update must include the first ``received`` demonstrations.

        :raises TimeoutError: when it does not come within ``timeout`` seconds.
        """
        def ready():
            latest = self._latest
            return latest is not None and latest.number > after and (
                received is None or latest.received >= received) and not self._pending
        with self._updated:
            if not self._updated.wait_for(ready, timeout):
                raise TimeoutError(f'no update with {received} demonstrations within '
                                   f'{timeout} s (latest: {self._latest and self._latest.number})')
            return self._latest

    # --- parameters ----------------------------------------------------------------------

    @staticmethod
    def _check_buffer_limits(min_demos: int, max_demos: int) -> None:
        if min_demos > max_demos:
            raise ConfigurationError(f'min_demos ({min_demos}) must not exceed max_demos '
                                     f'({max_demos})')

    def _proposed(self, parameters) -> tuple[SolverConfig, dict]:
        """Return the configuration a parameter change would give (raises, changes nothing)."""
        changes = {p.name: p.value for p in parameters}
        solver = {k: v for k, v in changes.items() if k in self.config.to_mapping()}
        own = dict(self._settings, **checked(
            NODE_PARAMETERS, {k: v for k, v in changes.items() if k in self._settings}))
        self._check_buffer_limits(own['min_demos'], own['max_demos'])
        config = SolverConfig.from_mapping(solver, base=self.config)
        reference_text(config, self.task)
        return config, own

    def _validate_parameters(self, parameters) -> SetParametersResult:
        try:
            self._proposed(parameters)
        except ValueError as error:
            return rejection(error)
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters) -> None:
        config, own = self._proposed(parameters)
        with self._lock:
            if config.matching != self.config.matching or \
                    config.uses_exact_mean != self.config.uses_exact_mean:
                self._warm_start = None
            self.config, self._settings = config, own
            self._trim(own['max_demos'])
            self._pending = True
            self._work.notify()
        self.get_logger().info(f'parameters changed: {", ".join(p.name for p in parameters)}')

    # --- demonstrations and reset --------------------------------------------------------

    def _trim(self, limit: int) -> None:
        while len(self._buffer) > limit:
            self._estimator.remove(self._buffer.popleft())

    def _on_demonstration(self, message: 'bytes | JointTrajectory') -> None:
        """
        Buffer one demonstration: its CDR bytes (the subscription's) or a message object.

        Both are validated alike (``msg_to_demonstration``); a bad one is logged, counted
        and dropped, and the buffer is left as it was.
        """
        try:
            decode = demonstration_from_cdr if isinstance(message, bytes) else \
                msg_to_demonstration
            states, _ = decode(message, joints=self.task.joints, horizon=self.task.horizon,
                               dt=self.task.dt)
        except ValueError as error:
            self._rejected += 1
            self.get_logger().warning(f'demonstration dropped: {error}')
            return
        with self._lock:
            self._estimator.add(states)
            self._buffer.append(states)
            self._trim(self._settings['max_demos'])
            self._received += 1
            self._received_at = time.perf_counter()
            self._pending = True
            self._work.notify()

    def _on_reset(self, request, response):
        with self._updated:
            self._estimator.reset()
            self._buffer.clear()
            self._warm_start = None
            self._pending = False
            self._received = 0
            self._resets += 1
            self._number += 1
            number = self._number
            self._latest = None
            self._status = ('warn', 'reset: waiting for demonstrations')
        # the latched outputs must not pass for current results
        size = self.task.n_state + self.task.joints + 1
        self._reward_pub.publish(invalidated_reward(number, size))
        self._goals_pub.publish(array_to_multiarray(
            np.zeros((0, self.task.task_dims)), GOAL_LABELS, number))
        self._weights_pub.publish(array_to_multiarray(
            np.zeros((0, self.task.task_dims, self.task.task_dims)), WEIGHT_LABELS, number))
        self._markers_pub.publish(goal_markers(np.zeros((0, 3)), np.zeros((0, 3, 3)), (),
                                               self._settings['frame_id'], self._now()))
        self._publish_diagnostics()
        response.success = True
        response.message = f'demonstration buffer cleared; outputs invalidated (update {number})'
        self.get_logger().info('reset: buffer cleared, outputs invalidated')
        return response

    # --- solving -------------------------------------------------------------------------

    def _now(self) -> int:
        return self.get_clock().now().nanoseconds

    def _solvable(self) -> bool:
        """Tell whether there is new work and enough demonstrations for it (hold the lock)."""
        return self._pending and self._estimator.count >= self._settings['min_demos']

    def _solver_loop(self) -> None:
        """Run the solver thread: one update per wake-up while there is work, until stopped."""
        while True:
            with self._work:
                self._work.wait_for(lambda: self._stopping or self._solvable())
                if self._stopping:
                    return
            try:
                self._solve()
            except Exception as error:  # noqa: B902 - the thread must outlive one bad solve
                self._status = ('error', f'update failed: {error!r}')
                self.get_logger().error(f'update failed, keeping the previous outputs: '
                                        f'{error!r}')

    def destroy_node(self):
        """Stop the solver thread (after the update it is computing, if any), then destroy."""
        solver = getattr(self, '_solver', None)
        if solver is None:   # refused during construction: no thread yet
            return super().destroy_node()
        with self._work:
            self._stopping = True
            self._work.notify()
        if solver is not threading.current_thread():
            solver.join(SOLVER_STOP_TIMEOUT)
            if solver.is_alive():
                # a long solve must not hold up shutdown; its outputs are dropped
                self.get_logger().warning(
                    f'solver still running after {SOLVER_STOP_TIMEOUT:.0f} s; shutting down '
                    'without its update')
        return super().destroy_node()

    def _solve(self) -> None:
        """Compute and publish one update from the buffer's current statistics, if due."""
        with self._lock:
            if not self._solvable():
                return
            self._pending = False
            count, received = self._estimator.count, self._received
            received_at = self._received_at
            config, warm, resets = self.config, self._warm_start, self._resets
            queued = time.perf_counter()
            targets = self._estimator.targets(covariance=config.covariance)
        started, started_cpu = time.perf_counter(), time.thread_time()
        try:
            result = solve(self.task, targets, config, warm_start=warm)
        except ValueError as error:
            self._status = ('error', f'solve failed: {error}')
            self.get_logger().error(f'solve failed ({count} demonstrations): {error}')
            return
        elapsed = time.perf_counter() - started
        elapsed_cpu = time.thread_time() - started_cpu
        if result.reward is None:
            self._status = ('error', f'solve diverged after {result.iterations} iterations; '
                            'keeping the previous reward')
            self.get_logger().error(f'solve diverged ({count} demonstrations); keeping the '
                                    'previous reward')
            return
        with self._lock:
            if self._stopping:
                return   # the node is being destroyed; its publishers may be gone
            if resets != self._resets:
                # the buffer was cleared during the solve: its outputs would be stale
                self.get_logger().info('update discarded: the buffer was reset during it')
                return
            if config is self.config:
                self._warm_start = result.warm_start
            self._number += 1
            number = self._number
        self._reward_pub.publish(reward_to_msg(result.reward.M, number))
        goals = summarize(self.task, targets, result, config)
        published = time.perf_counter()
        self._goals_pub.publish(array_to_multiarray(goals.goals_task, GOAL_LABELS, number))
        self._weights_pub.publish(array_to_multiarray(goals.weights_task, WEIGHT_LABELS,
                                                      number))
        self._markers_pub.publish(goal_markers(
            goals.goals_task, goals.weights_task, goals.critical_steps,
            self._settings['frame_id'], self._now(), number))
        level = 'ok' if result.converged else 'warn'
        text = result.convergence
        with self._updated:
            self._latest = Update(number, count, received, result, goals, elapsed,
                                  elapsed_cpu, published, received_at, queued,
                                  started + elapsed)
            self._log.append(UpdateRecord(number, count, received, result.iterations,
                                          result.converged, elapsed, elapsed_cpu, published,
                                          received_at, queued, started + elapsed))
            self._status = (level, text)
            self._updated.notify_all()
        self._publish_diagnostics()
        support = result.extras.get('support')
        matched = '' if support is None else f', covariance matched at steps {list(support)}'
        self.get_logger().info(
            f'update {number}: {count} demonstrations, {result.iterations} iterations, '
            f'{text}, {1e3 * elapsed:.1f} ms, critical steps {list(goals.critical_steps)}'
            f'{matched}')

    def _publish_diagnostics(self) -> None:
        latest = self._latest
        level, text = self._status
        values = {'demonstrations held': self._estimator.count,
                  'demonstrations received': self._received,
                  'demonstrations rejected': self._rejected,
                  'update': latest.number if latest else self._number,
                  'method': self.config.method, 'matching': self.config.matching}
        if latest is not None:
            values.update({'iterations': latest.result.iterations,
                           'converged': latest.result.converged,
                           'solve time ms': f'{1e3 * latest.solve_seconds:.1f}',
                           'solve CPU time ms': f'{1e3 * latest.solve_cpu_seconds:.1f}',
                           'critical steps': list(latest.goals.critical_steps)})
            support = latest.result.extras.get('support')
            if support is not None:
                values['covariance matched at steps'] = list(support)
        self._diagnostics_pub.publish(inference_diagnostics(
            self.get_fully_qualified_name(), self._now(), LEVELS[level], text, values))


def main(args=None):
    exit_with(run('inference', InferenceNode, args))


if __name__ == '__main__':
    main()
