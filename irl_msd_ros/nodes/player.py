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
Player node: republishes a bag's messages on their topics, types and recorded QoS.

``rate`` scales the recorded timing (1.0 = real time, 0 = as fast as possible); with
``loop`` the bag starts over, otherwise the node reports ``done`` and ``main`` exits
after ``linger`` seconds (so that late subscribers of transient_local topics are served).
"""

import time

from irl_msd_ros.bag_io import BagError, BagReader, message_class
from irl_msd_ros.nodes import declare, run
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
import yaml


def qos_from_yaml(text: str) -> QoSProfile:
    """Parse rosbag2's ``offered_qos_profiles`` (first entry); reliable volatile if absent."""
    profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
    try:
        entries = yaml.safe_load(text) if text else None
    except yaml.YAMLError:
        entries = None
    if isinstance(entries, list) and entries and isinstance(entries[0], dict):
        entry = entries[0]
        if entry.get('reliability') in (2, 'best_effort'):
            profile.reliability = ReliabilityPolicy.BEST_EFFORT
        if entry.get('durability') in (1, 'transient_local'):
            profile.durability = DurabilityPolicy.TRANSIENT_LOCAL
        depth = entry.get('depth')
        if isinstance(depth, int) and 0 < depth <= 100000:
            profile.depth = max(depth, 1000)
    return profile


class PlayerNode(Node):
    """Replays a bag."""

    def __init__(self, **kwargs):
        super().__init__('player', **kwargs)

        bag = declare(self, 'bag', '', 'Bag directory or .mcap file to play')
        self.rate = float(declare(self, 'rate', 1.0, 'Speed factor; 0 = as fast as possible'))
        self.loop = bool(declare(self, 'loop', False, 'Start over at the end'))
        topics = declare(self, 'topics', [''], "Topics to play (empty = all)")
        self.linger = float(declare(self, 'linger', 1.0, 'Seconds to stay up after the last '
                                    'message'))
        if not bag:
            raise ValueError('parameter bag is required')
        if self.rate < 0:
            raise ValueError('rate must be >= 0')
        reader = BagReader(bag)
        wanted = {t for t in topics if t} or None
        self.messages = sorted(reader.messages(wanted), key=lambda m: m.log_time_ns)
        if not reader.complete:
            self.get_logger().warning(reader.problem)
        self._topic_publishers = {}
        self._topic_classes = {}
        for topic, info in reader.topics.items():
            if wanted is not None and topic not in wanted:
                continue
            try:
                if info.schema_encoding != 'ros2msg' or info.message_encoding != 'cdr':
                    raise ValueError(f'encodings {info.schema_encoding!r}/'
                                     f'{info.message_encoding!r}, expected ros2msg/cdr')
                cls = message_class(info.type_name)
                publisher = self.create_publisher(cls, topic,
                                                  qos_from_yaml(info.offered_qos_profiles))
            except Exception as error:  # noqa: B902 - rclpy raises its own name errors
                # one bad topic (unknown type, invalid name) must not stop the others
                self.get_logger().warning(f'skipping topic {topic!r}: {error}')
                continue
            self._topic_publishers[topic] = publisher
            self._topic_classes[topic] = cls
        self.messages = [m for m in self.messages if m.topic in self._topic_publishers]
        self.skipped = 0
        self.done = False
        self.published = 0
        self._restart()
        self.create_timer(0.001, self._tick)
        self.get_logger().info(f'playing {len(self.messages)} messages from {bag} at rate '
                               f'{self.rate}')

    def _restart(self) -> None:
        self._index = 0
        self._wall_start = time.monotonic()

    def _well_formed(self, message) -> bool:
        """
        Whether ``message.data`` is CDR of its topic's type (checked just before publishing).

        Subscribers would otherwise receive bytes they cannot deserialize; a malformed
        record is logged (the first ten) and skipped, and playback goes on.
        """
        try:
            deserialize_message(message.data, self._topic_classes[message.topic])
            return True
        except Exception as error:  # noqa: B902 - the C deserializer raises various types
            self.skipped += 1
            if self.skipped <= 10:
                self.get_logger().warning(
                    f'skipping a malformed message on {message.topic} at '
                    f'{message.log_time_ns} ns ({type(error).__name__}: {error})')
            return False

    def _tick(self) -> None:
        if self.done:
            return
        first = self.messages[0].log_time_ns if self.messages else 0
        elapsed = time.monotonic() - self._wall_start
        while self._index < len(self.messages):
            message = self.messages[self._index]
            if self.rate > 0 and (message.log_time_ns - first) * 1e-9 / self.rate > elapsed:
                break
            self._index += 1
            if self._well_formed(message):
                self._topic_publishers[message.topic].publish(message.data)
                self.published += 1
        if self._index >= len(self.messages):
            if self.loop and self.messages:
                self._restart()
            else:
                self.done = True
                self._done_at = time.monotonic()
                self.get_logger().info(f'done: {self.published} messages published, '
                                       f'{self.skipped} malformed skipped')


def play_until_done(node: PlayerNode) -> None:
    """Spin until the bag has played and ``linger`` has passed (or shutdown)."""
    try:
        while rclpy.ok(context=node.context) and not (
                node.done and time.monotonic() - node._done_at > node.linger):
            rclpy.spin_once(node, timeout_sec=0.05)
    except ExternalShutdownException:
        pass
    except Exception:  # noqa: B902 - a signal mid-step: see irl_msd_ros.nodes.spin
        if node.context.ok():
            raise


def main(args=None):
    run('player', PlayerNode, args, errors=(BagError, ValueError), spin_node=play_until_done)


if __name__ == '__main__':
    main()
