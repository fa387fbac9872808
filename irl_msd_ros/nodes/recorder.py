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
Recorder node: records topics into a rosbag2-compatible MCAP bag (``bag_io``).

Each topic is subscribed once a publisher is seen, with that publisher's reliability and
durability (so transient_local history is recorded too), and its offered QoS goes into the
bag.  Every message is flushed to disk as it arrives (crash-safe); the bag is finished on
shutdown, SIGINT and SIGTERM.
"""

import time

from irl_msd_ros.bag_io import BagError, BagWriter
from irl_msd_ros.nodes import run
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

DEFAULT_TOPICS = ['demonstrations', 'learned_reward', 'learned_goals', 'goal_weights',
                  'goal_markers', 'joint_states', 'executed_trajectory', 'expected_reward']


def qos_yaml(profile) -> str:
    """A publisher's QoS in rosbag2's ``offered_qos_profiles`` form (one-item list)."""
    history = 2 if profile.history == HistoryPolicy.KEEP_ALL else 1
    reliability = 2 if profile.reliability == ReliabilityPolicy.BEST_EFFORT else 1
    durability = 1 if profile.durability == DurabilityPolicy.TRANSIENT_LOCAL else 2
    infinite = '    sec: 9223372036\n    nsec: 854775807\n'
    return (f'- history: {history}\n  depth: {max(int(profile.depth), 1)}\n'
            f'  reliability: {reliability}\n  durability: {durability}\n'
            f'  deadline:\n{infinite}  lifespan:\n{infinite}  liveliness: 1\n'
            f'  liveliness_lease_duration:\n{infinite}'
            '  avoid_ros_namespace_conventions: false\n')


class RecorderNode(Node):
    """Records the graph's topics."""

    def __init__(self, **kwargs):
        super().__init__('recorder', **kwargs)
        output = self.declare_parameter('output', '', ParameterDescriptor(
            description="Bag directory to create ('' = irl_msd_<time> here)",
            read_only=True)).value
        topics = self.declare_parameter('topics', DEFAULT_TOPICS, ParameterDescriptor(
            description='Topics to record (relative names resolve in the namespace)',
            read_only=True)).value
        self.output = output or time.strftime('irl_msd_%Y%m%d_%H%M%S')
        self.writer = BagWriter(self.output)
        self._pending = {self.resolve_topic_name(t) for t in topics}
        self._recorded_subscriptions = []
        self.create_timer(0.1, self._subscribe_pending)
        self._subscribe_pending()
        self.get_logger().info(f'recording {len(self._pending)} topics into {self.output}')

    def _subscribe_pending(self) -> None:
        from irl_msd_ros.bag_io import message_class
        for topic in sorted(self._pending):
            try:
                publishers = self.get_publishers_info_by_topic(topic)
            except Exception:  # noqa: B902 - rclpy raises several types on a dead context
                if not self.context.ok():
                    return  # shutting down (SIGINT/SIGTERM arrived during the query)
                raise
            if not publishers:
                continue
            info = publishers[0]
            type_name = info.topic_type
            try:
                cls = message_class(type_name)
                self.writer.add_topic(topic, type_name, qos_yaml(info.qos_profile))
            except (ValueError, BagError) as error:
                self.get_logger().warning(f'cannot record {topic}: {error}')
                self._pending.discard(topic)
                continue
            durable = any(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          for p in publishers)
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                             reliability=info.qos_profile.reliability,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if durable
                             else DurabilityPolicy.VOLATILE)
            self._recorded_subscriptions.append(self.create_subscription(
                cls, topic, lambda message, topic=topic: self._record(topic, message), qos))
            self._pending.discard(topic)
            self.get_logger().info(f'recording {topic} ({type_name})')

    def _record(self, topic: str, message) -> None:
        try:
            self.writer.write(topic, message, log_time_ns=self.get_clock().now().nanoseconds)
        except (ValueError, OSError) as error:
            self.get_logger().error(f'cannot write a message of {topic}: {error}')

    def destroy_node(self):
        self.writer.close()
        self.get_logger().info(f'bag finished: {self.output} ({self.writer.message_count} '
                               'messages)')
        return super().destroy_node()


def main(args=None):
    run('recorder', RecorderNode, args, errors=BagError)


if __name__ == '__main__':
    main()
