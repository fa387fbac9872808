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
With ``wait_for_subscribers`` playback starts only once every played topic has at least
one matched subscriber (``rosbag play --wait-for-subscribers`` of ROS 1): a launch file
that starts the player beside its subscribers needs it, because a subscriber that is
still starting when the player has finished and exited receives nothing, transient_local
or not.  Any subscriber satisfies that wait, a recorder or ``ros2 topic echo`` too; with
``wait_for_nodes`` (node names, relative to the player's namespace or absolute) playback
waits until each of those nodes subscribes to every played topic, which is what the
launch files use for the inference node.
Messages are published from a thread of the node that sleeps until each one is due (no
polling timer).

QoS, against ``ros2 bag play`` (rosbag2's ``adapt_offer_to_recorded_offers``): each topic
is offered what its recorded publishers offered when they agree on the policies that
affect compatibility, rosbag2's default otherwise.  ``ros2 bag play`` then offers a
history of 10; this player offers, for transient_local topics, a history that holds every
recorded message of the topic (at least 10), so that a subscriber joining late (an
inference node started after the player) receives all the demonstrations, not the last
10.  A missing or unreadable bag, or a negative rate, is a configuration error (exit
status 2).
"""

import re
import threading
import time

from irl_msd_ros.bag_io import BagError, BagReader, message_class
from irl_msd_ros.bag_metadata import DEFAULT_DEPTH, offered_profile
from irl_msd_ros.core.options import Parameter
from irl_msd_ros.nodes import (
    checked, ConfigurationError, declare_all, exit_with, released_on_error, run)
from irl_msd_ros.qos import from_bag
from rcl_interfaces.msg import ParameterDescriptor
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.serialization import deserialize_message

PARAMETERS = (
    Parameter('bag', '', 'Bag directory or .mcap file to play (required)'),
    Parameter('rate', 1.0, 'Speed factor; 0 = as fast as possible', low=0.0, high=1e6),
    Parameter('loop', False, 'Start over at the end'),
    Parameter('linger', 1.0, 'Seconds to stay up after the last message', low=0.0,
              high=86400.0),
    Parameter('wait_for_subscribers', False,
              'Start playing only when every played topic has a matched subscriber'),
)


NODE_NAME = re.compile(r'/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*')
"""A node name as ``wait_for_nodes`` takes it: ``inference``, ``arm1/inference``, ``/arm1/x``."""


def qualified_node_name(name: str, namespace: str) -> str:
    """Return ``name`` as a fully qualified node name (relative names in ``namespace``)."""
    if name.startswith('/'):
        return name
    return f'{namespace.rstrip("/")}/{name}'


def offer_for(info) -> 'rclpy.qos.QoSProfile':
    """Return the QoS a recorded topic is played with (module docstring)."""
    offer = offered_profile(info.profiles)
    depth = DEFAULT_DEPTH
    if offer.durability == 'transient_local':
        depth = max(DEFAULT_DEPTH, info.count)
    return from_bag(offer, depth=depth)


class PlayerNode(Node):
    """Replays a bag."""

    @released_on_error
    def __init__(self, *, start: bool = True, **kwargs):
        """
        Open the bag and create one publisher per playable topic.

        :param start: begin playback at once (tests pass ``False``, then :meth:`start`).
        :param kwargs: passed to :class:`rclpy.node.Node`.
        :raises ConfigurationError: when the bag is missing or unreadable.
        """
        super().__init__('player', **kwargs)
        values = checked(PARAMETERS, declare_all(
            self, PARAMETERS, read_only=tuple(p.name for p in PARAMETERS)))
        topics = self.declare_parameter('topics', [''], ParameterDescriptor(
            description='Topics to play (empty = all)', read_only=True)).value
        nodes = self.declare_parameter('wait_for_nodes', [''], ParameterDescriptor(
            description='Start playing only when each of these nodes (names relative to the '
            "player's namespace, or absolute) subscribes to every played topic; empty = "
            'wait_for_subscribers decides', read_only=True)).value
        bag = values['bag']
        self.rate, self.loop, self.linger = values['rate'], values['loop'], values['linger']
        bad = [name for name in nodes if name and not NODE_NAME.fullmatch(name)]
        if bad:
            raise ConfigurationError(f'wait_for_nodes: {", ".join(map(repr, bad))} is not a '
                                     'node name (e.g. inference or /arm1/inference)')
        self.wait_for_nodes = sorted({qualified_node_name(name, self.get_namespace())
                                      for name in nodes if name})
        self.wait_for_subscribers = values['wait_for_subscribers'] or bool(self.wait_for_nodes)
        if not bag:
            raise ConfigurationError('parameter bag is required (-p bag:=PATH)')
        wanted = {t for t in topics if t} or None
        try:
            reader = BagReader(bag)
            self.messages = sorted(reader.messages(wanted), key=lambda m: m.log_time_ns)
        except BagError as error:
            raise ConfigurationError(str(error)) from None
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
                publisher = self.create_publisher(cls, topic, offer_for(info))
            except Exception as error:  # noqa: B902 - rclpy raises its own name errors
                # one bad topic (unknown type, invalid name) must not stop the others
                self.get_logger().warning(f'skipping topic {topic!r}: {error}')
                continue
            self._topic_publishers[topic] = publisher
            self._topic_classes[topic] = cls
        self.messages = [m for m in self.messages if m.topic in self._topic_publishers]
        self.skipped = 0
        self.published = 0
        self._done = threading.Event()
        self._done_at = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._play, daemon=True, name='player')
        self._bag = bag
        if start:
            self.start()

    def start(self) -> None:
        """Begin playback (once) on the player's thread."""
        if self._thread.is_alive() or self._thread.ident is not None:
            return
        self.get_logger().info(f'playing {len(self.messages)} messages from {self._bag} at '
                               f'rate {self.rate}')
        self._thread.start()

    @property
    def done(self) -> bool:
        """Whether every message has been published (never with ``loop``)."""
        return self._done.is_set()

    def wait_done(self, timeout: float | None = None) -> bool:
        """Block until the bag has played; ``False`` on timeout."""
        return self._done.wait(timeout)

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

    def _waiting_for(self) -> list[str]:
        """Return what playback still waits for, one entry per topic (empty: nothing)."""
        waiting = []
        for _, publisher in sorted(self._topic_publishers.items()):
            # named as the subscribers see it (namespaced, remapped), not as recorded
            topic = publisher.topic_name
            matched = publisher.get_subscription_count()
            if not self.wait_for_nodes:
                if matched == 0:
                    waiting.append(f'a subscriber on {topic}')
                continue
            # the graph names the subscribing nodes; the publisher's count says that many
            # are matched (QoS-compatible), which the graph alone does not
            present = {qualified_node_name(info.node_name, info.node_namespace)
                       for info in self.get_subscriptions_info_by_topic(topic)}
            missing = [name for name in self.wait_for_nodes if name not in present]
            if missing or matched < len(self.wait_for_nodes):
                waiting.append(f'{", ".join(missing or self.wait_for_nodes)} on {topic}')
        return waiting

    def _await_subscribers(self) -> bool:
        """Block until every played topic has its subscribers; ``False`` when stopped first."""
        waiting = self._waiting_for()
        if not waiting:
            return True
        self.get_logger().info(f'waiting for {"; ".join(waiting)}')
        start = time.monotonic()
        while waiting:
            if self._stop.wait(0.05):
                return False
            waiting = self._waiting_for()
        self.get_logger().info(f'subscribers matched after {time.monotonic() - start:.1f} s')
        return True

    def _play(self) -> None:
        if self.wait_for_subscribers and not self._await_subscribers():
            return
        while not self._stop.is_set():
            first = self.messages[0].log_time_ns if self.messages else 0
            start = time.monotonic()
            for message in self.messages:
                if self.rate > 0:
                    due = start + (message.log_time_ns - first) * 1e-9 / self.rate
                    if self._stop.wait(max(due - time.monotonic(), 0.0)):
                        return
                elif self._stop.is_set():
                    return
                if self._well_formed(message):
                    try:
                        self._topic_publishers[message.topic].publish(message.data)
                    except Exception:  # noqa: B902 - the node is being destroyed
                        return
                    self.published += 1
            if not (self.loop and self.messages):
                break
        self._done_at = time.monotonic()
        self._done.set()
        self.get_logger().info(f'done: {self.published} messages published, '
                               f'{self.skipped} malformed skipped')

    def destroy_node(self):
        stop = getattr(self, '_stop', None)
        if stop is not None:
            stop.set()
            if self._thread.ident is not None:
                self._thread.join(timeout=5)
        return super().destroy_node()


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
    exit_with(run('player', PlayerNode, args, spin_node=play_until_done))


if __name__ == '__main__':
    main()
