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
ROS messages <-> numpy arrays (the only module that builds or reads ROS messages).

A demonstration is one ``trajectory_msgs/msg/JointTrajectory``: ``joint_names`` are
``joint_1..joint_N``; ``points[t-1]`` holds step ``t`` with ``positions`` and
``velocities`` (rad, rad/s), ``accelerations`` = the action applied at step ``t``
(zeros at the last point) and ``time_from_start = (t - 1) dt``; the header stamp is the
recording time.
"""

import math

import numpy as np

from irl_msd_ros.core.types import FloatArray

DEMONSTRATION_TYPE = 'trajectory_msgs/msg/JointTrajectory'


def joint_names(joints: int) -> list[str]:
    """``['joint_1', ..., 'joint_N']``."""
    return [f'joint_{j + 1}' for j in range(joints)]


def _duration(seconds: float):
    from builtin_interfaces.msg import Duration
    nanoseconds = int(round(seconds * 1e9))
    return Duration(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def demonstration_to_msg(states: FloatArray, actions: FloatArray, dt: float,
                         stamp_ns: int, frame_id: str = ''):
    """
    Build the ``JointTrajectory`` of one demonstration.

    :param states: shape ``(T, 2 N_a)``, positions then velocities.
    :param actions: shape ``(T - 1, N_a)``.
    :param dt: seconds per step.
    :param stamp_ns: header stamp (recording time), nanoseconds since the epoch.
    :return: the message.
    """
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    states = np.asarray(states, dtype=np.float64)
    actions = np.asarray(actions, dtype=np.float64)
    T, n = states.shape
    joints = n // 2
    if n != 2 * joints or actions.shape != (T - 1, joints):
        raise ValueError(f'states {states.shape} and actions {actions.shape} do not fit')
    message = JointTrajectory()
    message.header.stamp.sec = int(stamp_ns // 1_000_000_000)
    message.header.stamp.nanosec = int(stamp_ns % 1_000_000_000)
    message.header.frame_id = frame_id
    message.joint_names = joint_names(joints)
    padded = np.vstack([actions, np.zeros((1, joints))])
    for t in range(T):
        point = JointTrajectoryPoint()
        point.positions = states[t, :joints].tolist()
        point.velocities = states[t, joints:].tolist()
        point.accelerations = padded[t].tolist()
        point.time_from_start = _duration(t * dt)
        message.points.append(point)
    return message


def msg_to_demonstration(message, *, joints: int, horizon: int,
                         dt: float | None = None) -> tuple[FloatArray, FloatArray]:
    """
    Validate a demonstration message and return its arrays.

    :param message: a ``JointTrajectory``.
    :param joints: expected ``N_a``.
    :param horizon: expected number of points ``T``.
    :param dt: when given, ``time_from_start`` must be ``(t - 1) dt`` (within 1 us).
    :return: states ``(T, 2 N_a)`` and actions ``(T - 1, N_a)`` (zeros when the message
        has no accelerations).
    :raises ValueError: naming the problem (wrong joint count, a length other than T,
        NaN or Inf, non-monotonic ``time_from_start``, inconsistent array lengths).
    """
    names = list(message.joint_names)
    if len(names) != joints:
        raise ValueError(f'expected {joints} joints, got {len(names)}')
    if len(set(names)) != len(names):
        raise ValueError('joint_names contains duplicates')
    points = message.points
    if len(points) != horizon:
        raise ValueError(f'expected {horizon} points (the horizon), got {len(points)}')
    states = np.empty((horizon, 2 * joints))
    actions = np.zeros((horizon, joints))
    previous = -math.inf
    for t, point in enumerate(points):
        if len(point.positions) != joints or len(point.velocities) != joints:
            raise ValueError(f'point {t}: positions/velocities have {len(point.positions)}/'
                             f'{len(point.velocities)} entries, expected {joints}')
        if len(point.accelerations) not in (0, joints):
            raise ValueError(f'point {t}: accelerations have {len(point.accelerations)} '
                             f'entries, expected {joints} or none')
        states[t, :joints] = point.positions
        states[t, joints:] = point.velocities
        if len(point.accelerations):
            actions[t] = point.accelerations
        elapsed = point.time_from_start.sec + 1e-9 * point.time_from_start.nanosec
        if elapsed <= previous:
            raise ValueError(f'point {t}: time_from_start is not increasing')
        if dt is not None and abs(elapsed - t * dt) > 1e-6:
            raise ValueError(f'point {t}: time_from_start {elapsed:.9g} s, expected '
                             f'{t * dt:.9g} s (dt = {dt})')
        previous = elapsed
    if not (np.all(np.isfinite(states)) and np.all(np.isfinite(actions))):
        raise ValueError('positions, velocities or accelerations contain NaN or Inf')
    return states, actions[:-1]
