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
The QoS profiles of the package's topics (the one place they are defined).

- :func:`latched`: reliable + transient_local, depth 1, for "latest state" outputs
  (``learned_reward``, ``learned_goals``, ``goal_weights``, ``goal_markers``,
  ``expected_reward``): a node that starts later still gets the current value.
- :func:`demonstrations_publisher`: what the demonstrator offers, reliable +
  transient_local with a history of every demonstration it will publish, so that an
  inference node started later (or restarted) receives them all.
- :func:`demonstrations_subscription`: what the inference node requests.  Reliable, and
  by default volatile: a volatile subscription matches volatile *and* transient_local
  publishers (``ros2 topic pub``, a robot's own recorder, a teleoperation tool), but gets
  no history from before it started.  With ``transient_local`` it also receives the
  history transient_local publishers keep, and refuses volatile publishers (DDS: a
  subscription cannot request more durability than a publisher offers).
- :func:`stream`: ``joint_states``-like streams, reliable + volatile, depth 10.

:func:`to_bag` and :func:`from_bag` convert between rclpy profiles and the form rosbag2
stores (:class:`irl_msd_ros.bag_metadata.QosProfile`).
"""

from irl_msd_ros.bag_metadata import (
    DURABILITY, HISTORY, LIVELINESS, QosProfile as BagQos, RELIABILITY)
from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy)

DURABILITIES = {'volatile': DurabilityPolicy.VOLATILE,
                'transient_local': DurabilityPolicy.TRANSIENT_LOCAL}


def latched(depth: int = 1) -> QoSProfile:
    """Reliable, transient_local, keep last ``depth``."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def demonstrations_publisher(count: int) -> QoSProfile:
    """Transient_local with room for ``count`` demonstrations (at least 1000)."""
    return latched(max(int(count), 1000))


def demonstrations_subscription(durability: str, depth: int) -> QoSProfile:
    """Reliable, ``durability`` (``'volatile'`` or ``'transient_local'``), keep last ``depth``."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(int(depth), 1),
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DURABILITIES[durability])


def stream(depth: int = 10) -> QoSProfile:
    """Reliable, volatile, keep last ``depth``."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def _time(duration: Duration) -> dict:
    nanoseconds = int(duration.nanoseconds)
    return {'sec': nanoseconds // 1_000_000_000, 'nsec': nanoseconds % 1_000_000_000}


def _name(names: tuple, value) -> str:
    index = int(value)
    return names[index] if 0 <= index < len(names) else 'unknown'


def to_bag(profile: QoSProfile) -> BagQos:
    """Return an rclpy profile (as discovery reports a publisher's) in rosbag2's form."""
    return BagQos(history=_name(HISTORY, profile.history), depth=int(profile.depth),
                  reliability=_name(RELIABILITY, profile.reliability),
                  durability=_name(DURABILITY, profile.durability),
                  deadline=_time(profile.deadline), lifespan=_time(profile.lifespan),
                  liveliness=_name(LIVELINESS, profile.liveliness),
                  liveliness_lease_duration=_time(profile.liveliness_lease_duration),
                  avoid_ros_namespace_conventions=bool(
                      profile.avoid_ros_namespace_conventions))


def from_bag(profile: BagQos, *, depth: int | None = None) -> QoSProfile:
    """
    Return an rclpy profile from rosbag2's form (unknown policies fall back to system default).

    :param depth: overrides the recorded depth.
    """
    def enum(cls, names, value):
        return cls(names.index(value)) if value in names and value != 'unknown' else cls(0)

    def duration(value):
        return Duration(seconds=value['sec'], nanoseconds=value['nsec'])

    history = enum(HistoryPolicy, HISTORY, profile.history)
    if history == HistoryPolicy.SYSTEM_DEFAULT:
        history = HistoryPolicy.KEEP_LAST
    return QoSProfile(history=history, depth=max(int(depth or profile.depth), 1),
                      reliability=enum(ReliabilityPolicy, RELIABILITY, profile.reliability),
                      durability=enum(DurabilityPolicy, DURABILITY, profile.durability),
                      deadline=duration(profile.deadline),
                      lifespan=duration(profile.lifespan),
                      liveliness=enum(LivelinessPolicy, LIVELINESS, profile.liveliness),
                      liveliness_lease_duration=duration(profile.liveliness_lease_duration),
                      avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions)
