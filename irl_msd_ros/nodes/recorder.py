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

A topic is subscribed once a publisher is seen, with rosbag2's request for the offers
discovery reports (``Rosbag2QoS::adapt_request_to_offers``: reliable only if every
publisher is, transient_local only if every publisher is, so transient_local history is
recorded too), and every publisher's offered profile, as discovery reports it, goes into
the bag.  Every message is flushed to disk as it arrives (crash-safe); the bag is
finished on shutdown, SIGINT and SIGTERM.  An existing output directory is a
configuration error (exit status 2).
"""

import time

from irl_msd_ros.bag_io import BagError, BagWriter, message_class
from irl_msd_ros.bag_metadata import requested_profile
from irl_msd_ros.core.options import Parameter
from irl_msd_ros.nodes import (
    checked, ConfigurationError, declare_all, exit_with, released_on_error, run)
from irl_msd_ros.qos import from_bag, to_bag
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

DEFAULT_TOPICS = ['demonstrations', 'learned_reward', 'learned_goals', 'goal_weights',
                  'goal_markers', 'joint_states', 'executed_trajectory', 'expected_reward']
PARAMETERS = (
    Parameter('output', '', "Bag directory to create ('' = irl_msd_<time> here)"),
    Parameter('depth', 1000, 'History depth of the recording subscriptions', low=1,
              high=1_000_000),
)


class RecorderNode(Node):
    """Records the graph's topics."""

    @released_on_error
    def __init__(self, **kwargs):
        super().__init__('recorder', **kwargs)
        values = checked(PARAMETERS, declare_all(
            self, PARAMETERS, read_only=tuple(p.name for p in PARAMETERS)))
        topics = self.declare_parameter('topics', DEFAULT_TOPICS, ParameterDescriptor(
            description='Topics to record (relative names resolve in the namespace)',
            read_only=True)).value
        self.output = values['output'] or time.strftime('irl_msd_%Y%m%d_%H%M%S')
        self._depth = values['depth']
        try:
            self.writer = BagWriter(self.output)
        except BagError as error:
            raise ConfigurationError(str(error)) from None
        self._pending = {self.resolve_topic_name(t) for t in topics}
        self._recorded_subscriptions = []
        self.create_timer(0.1, self._subscribe_pending)
        self._subscribe_pending()
        self.get_logger().info(f'recording {len(self._pending)} topics into {self.output}')

    def _subscribe_pending(self) -> None:
        for topic in sorted(self._pending):
            try:
                publishers = self.get_publishers_info_by_topic(topic)
            except Exception:  # noqa: B902 - rclpy raises several types on a dead context
                if not self.context.ok():
                    return  # shutting down (SIGINT/SIGTERM arrived during the query)
                raise
            if not publishers:
                continue
            type_name = publishers[0].topic_type
            offers = [to_bag(info.qos_profile) for info in publishers
                      if info.topic_type == type_name]
            try:
                cls = message_class(type_name)
                self.writer.add_topic(topic, type_name, offers)
            except (ValueError, BagError) as error:
                self.get_logger().warning(f'cannot record {topic}: {error}')
                self._pending.discard(topic)
                continue
            request = from_bag(requested_profile(offers, self._depth))
            self._recorded_subscriptions.append(self.create_subscription(
                cls, topic, lambda message, topic=topic: self._record(topic, message),
                request))
            self._pending.discard(topic)
            self.get_logger().info(f'recording {topic} ({type_name}, {len(offers)} '
                                   f'publisher(s), {request.durability.name.lower()})')

    def _record(self, topic: str, message) -> None:
        try:
            self.writer.write(topic, message, log_time_ns=self.get_clock().now().nanoseconds)
        except (ValueError, OSError) as error:
            self.get_logger().error(f'cannot write a message of {topic}: {error}')

    def destroy_node(self):
        writer = getattr(self, 'writer', None)
        if writer is not None:
            writer.close()
            self.get_logger().info(f'bag finished: {self.output} ({writer.message_count} '
                                   'messages)')
        return super().destroy_node()


def main(args=None):
    exit_with(run('recorder', RecorderNode, args))


if __name__ == '__main__':
    main()
