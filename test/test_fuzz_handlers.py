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
Fuzzed messages into the inference and controller handlers (hypothesis, 1000 each).

The callbacks are called directly (no DDS), with messages of wrong sizes, NaN/Inf, huge
values, empty arrays, inconsistent names and lengths and unexpected layouts.  No exception
may escape, nothing non-finite may be published, and a valid run afterwards still gives
the offline answer.
"""

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from conftest import module_context  # noqa: E402,I100
from irl_msd_ros.bag_metadata import dump_profiles, QosProfile  # noqa: E402
from irl_msd_ros.cdr import serialize  # noqa: E402
from irl_msd_ros.conversions import demonstration_to_msg, reward_to_msg  # noqa: E402
from irl_msd_ros.core.expert import make_expert, sample_demonstrations  # noqa: E402
from irl_msd_ros.core.inference import solve, targets_from_states  # noqa: E402
from irl_msd_ros.core.task import DEFAULT_TASK  # noqa: E402
from std_msgs.msg import Float64MultiArray, MultiArrayDimension  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

FUZZ = settings(max_examples=1000, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow, HealthCheck.data_too_large])
values = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                   st.sampled_from([0.0, 1e308, -1e308, 1e-308]))


# a DDS domain outside the ranges of the graph and colcon tests
context = module_context(100)


@st.composite
def trajectories(draw):
    message = JointTrajectory()
    joints = draw(st.integers(0, 5))
    message.joint_names = draw(st.lists(st.sampled_from(['joint_1', 'joint_2', 'joint_3', 'x',
                                                         '']), min_size=joints,
                                        max_size=joints))
    count = draw(st.sampled_from([0, 1, 2, 49, 50, 51]))
    base = draw(st.sampled_from(['good', 'random']))
    for t in range(count):
        point = JointTrajectoryPoint()
        if base == 'good':
            point.positions = [0.1 * t] * 3
            point.velocities = [0.0] * 3
        else:
            point.positions = draw(st.lists(values, max_size=4))
            point.velocities = draw(st.lists(values, max_size=4))
        point.accelerations = draw(st.lists(values, max_size=4)) if t % 7 == 0 else []
        nanoseconds = draw(st.sampled_from([t * 100_000_000, 0, 5 * 100_000_000]))
        point.time_from_start.sec = nanoseconds // 1_000_000_000
        point.time_from_start.nanosec = nanoseconds % 1_000_000_000
        message.points.append(point)
    if base == 'good' and count == 50 and draw(st.booleans()):
        message.points[draw(st.integers(0, 49))].positions = [draw(values)] * 3
    return message


@st.composite
def multiarrays(draw):
    message = Float64MultiArray()
    dims = draw(st.integers(0, 4))
    for i in range(dims):
        message.layout.dim.append(MultiArrayDimension(
            label=draw(st.sampled_from(['step', 'row', 'col', 'x', ''])),
            size=draw(st.sampled_from([0, 1, 10, 50, 49])),
            stride=draw(st.sampled_from([0, 1, 10, 100, 500]))))
    message.layout.data_offset = draw(st.sampled_from([0, 0, 1]))
    message.data = draw(st.lists(values, max_size=60))
    return message


def test_inference_handler_survives_fuzz(context):
    from irl_msd_ros.nodes.inference import InferenceNode
    node = InferenceNode(context=context)

    @FUZZ
    @given(message=trajectories(), cut=st.integers(0, 6000))
    def feed(message, cut):
        # the subscription delivers CDR bytes (raw): they must be judged as the message
        # object is, and a damaged copy must be dropped (or taken whole), never raise
        before = node.received              # counts what was taken, the ring buffer not
        node._on_demonstration(message)   # must not raise
        taken = node.received - before
        data = serialize(message)
        node._on_demonstration(data)
        assert node.received - before == 2 * taken
        if taken:
            np.testing.assert_array_equal(node._buffer[-1], node._buffer[-2])
        node._on_demonstration(data[:cut])

    try:
        feed()
        assert node._estimator.count == node.received
        # whatever was accepted is finite; now a clean valid run gives the right answer
        node._on_reset(Trigger.Request(), Trigger.Response())
        demos = sample_demonstrations(make_expert(DEFAULT_TASK), 5, seed=2)
        for s, a in zip(demos.states, demos.actions):
            node._on_demonstration(demonstration_to_msg(s, a, 0.1, 0))
        latest = node.wait_for_update(received=5, timeout=60)   # the node's solver thread
        assert latest is not None and latest.demonstrations == 5
        assert np.all(np.isfinite(latest.result.reward.M))
        offline = solve(DEFAULT_TASK, targets_from_states(demos.states, node.config),
                        node.config)
        np.testing.assert_allclose(latest.result.state_linear, offline.state_linear,
                                   rtol=1e-5, atol=1e-6 * np.abs(offline.state_linear).max())
    finally:
        node.destroy_node()


def test_controller_handler_survives_fuzz(context):
    from irl_msd_ros.nodes.controller import ControllerNode
    node = ControllerNode(context=context)

    @FUZZ
    @given(message=multiarrays())
    def feed(message):
        node._on_reward(message)   # must not raise
        assert node.policy is None  # nothing fuzzed is a valid 50 x 10 x 10 reward

    try:
        feed()
        node._on_reward(reward_to_msg(DEFAULT_TASK.true_reward().M))
        assert node.policy is not None and np.isfinite(node.expected_learned)
        assert np.all(np.isfinite(node.policy.K))
    finally:
        node.destroy_node()


# --- player input: the bag it is given ------------------------------------------------

_TOPICS = ['/demonstrations', 'demonstrations', '/learned_reward', '/bad name', '', '/a//b',
           '/9lives', '~/private']
_TYPES = ['trajectory_msgs/msg/JointTrajectory', 'std_msgs/msg/Float64MultiArray',
          'trajectory_msgs/JointTrajectory', 'antigravity/msg/Fly', 'std_msgs/msg/Nope',
          'os/msg/System', '', 'a/b/c/d', 'std_msgs/msg/__class__']
_QOS = [dump_profiles([QosProfile(durability='transient_local')]), '', '[',
        '- reliability: 2\n  depth: -5\n',
        '- depth: 99999999999999999999\n', '!!python/object/apply:os.system ["true"]',
        '- {reliability: best_effort, durability: transient_local, depth: 1}\n', 'null']


def _valid_payload(type_name):
    from irl_msd_ros.cdr import serialize
    if 'JointTrajectory' in type_name:
        demos = sample_demonstrations(make_expert(DEFAULT_TASK), 1, seed=0)
        return serialize(demonstration_to_msg(demos.states[0], demos.actions[0], 0.1, 0))
    return serialize(reward_to_msg(DEFAULT_TASK.true_reward().M))


@st.composite
def bags(draw):
    """Return a description of an MCAP file: channels, schemas, QoS text and payloads."""
    channels = []
    for _ in range(draw(st.integers(0, 3))):
        channels.append({'topic': draw(st.sampled_from(_TOPICS)),
                         'type': draw(st.sampled_from(_TYPES)),
                         'schema_encoding': draw(st.sampled_from(['ros2msg', 'ros2msg',
                                                                  'ros2idl', ''])),
                         'message_encoding': draw(st.sampled_from(['cdr', 'cdr', 'json'])),
                         'qos': draw(st.sampled_from(_QOS))})
    messages = []
    if channels:
        for _ in range(draw(st.integers(0, 6))):
            channel = draw(st.integers(0, len(channels) - 1))
            kind = draw(st.sampled_from(['valid', 'truncated', 'random', 'flipped',
                                         'empty', 'padded']))
            messages.append({'channel': channel, 'kind': kind,
                             'cut': draw(st.integers(0, 4000)),
                             'noise': draw(st.binary(max_size=64)),
                             'time': draw(st.sampled_from([0, 1, 10**9, 2**63 - 1]))})
    truncate = draw(st.one_of(st.none(), st.integers(0, 2000)))
    return {'channels': channels, 'messages': messages, 'truncate': truncate}


def _write_bag(path, spec, payloads):
    from mcap.writer import Writer
    with open(path, 'wb') as stream:
        writer = Writer(stream, chunk_size=1)
        writer.start(profile='ros2', library='fuzz')
        ids = []
        for channel in spec['channels']:
            schema = writer.register_schema(channel['type'], channel['schema_encoding'],
                                            b'float64 x\n')
            ids.append(writer.register_channel(
                channel['topic'], channel['message_encoding'], schema,
                {'offered_qos_profiles': channel['qos']}))
        for k, message in enumerate(spec['messages']):
            valid = payloads[spec['channels'][message['channel']]['type']]
            data = {'valid': valid, 'truncated': valid[:message['cut'] % max(len(valid), 1)],
                    'random': message['noise'], 'empty': b'',
                    'flipped': valid[:8] + message['noise'] + valid[8 + len(message['noise']):],
                    'padded': valid + message['noise']}[message['kind']]
            writer.add_message(ids[message['channel']], message['time'], data,
                               message['time'], sequence=k)
        writer.finish()
    if spec['truncate'] is not None:
        size = path.stat().st_size
        with open(path, 'r+b') as stream:
            stream.truncate(min(spec['truncate'], size))


def test_player_survives_hostile_bags(context, tmp_path):
    from irl_msd_ros.bag_io import BagError, message_class
    from irl_msd_ros.nodes.player import PlayerNode
    from rclpy.parameter import Parameter
    from rclpy.serialization import deserialize_message
    payloads = {t: _valid_payload(t) for t in _TYPES}
    counter = iter(range(10**6))
    outcomes = {'refused': 0, 'played': 0, 'published': 0, 'skipped': 0}

    @FUZZ
    @given(spec=bags())
    def play(spec):
        path = tmp_path / f'fuzz_{next(counter)}.mcap'
        _write_bag(path, spec, payloads)
        try:
            # without ~/get_type_description, which can outlive destroy_node in Jazzy's
            # rclpy (ros2/rclpy#1711; three PlayerNodes made and destroyed in a script
            # leave three): the examples need not churn through its DDS entities
            node = PlayerNode(start=False, context=context, parameter_overrides=[
                Parameter('bag', value=str(path)), Parameter('rate', value=0.0),
                Parameter('start_type_description_service', value=False)])
        except (BagError, ValueError) as error:
            assert str(error)   # a refusal says why
            outcomes['refused'] += 1
            return
        sent = []
        try:
            for topic, publisher in node._topic_publishers.items():
                publisher.publish = lambda data, topic=topic: sent.append((topic, data))
            node.start()
            assert node.wait_done(timeout=30)
            assert node.published + node.skipped == len(node.messages) == len(sent) + \
                node.skipped
            declared = {c['topic']: c['type'] for c in spec['channels']}
            for topic, data in sent:   # only well-formed CDR of the topic's type goes out
                deserialize_message(data, message_class(declared[topic]))
            outcomes['played'] += 1
            outcomes['published'] += node.published
            outcomes['skipped'] += node.skipped
        finally:
            node.destroy_node()
            path.unlink()

    play()
    # the generator really exercised both sides: refusals, playback and skipped records
    assert min(outcomes.values()) > 0, outcomes
    # and none of the examples' nodes is left in the participant
    probe = rclpy.create_node('fuzz_probe', context=context)
    try:
        assert 'player' not in probe.get_node_names()
        assert probe.count_services('/player/get_parameters') == 0
        assert probe.count_services('/player/get_type_description') == 0
    finally:
        probe.destroy_node()

    # and a valid bag afterwards plays every message, byte for byte
    from irl_msd_ros.bag_io import BagWriter
    demos = sample_demonstrations(make_expert(DEFAULT_TASK), 3, seed=4)
    expected = []
    with BagWriter(tmp_path / 'valid') as writer:
        writer.add_topic('/demonstrations', 'trajectory_msgs/msg/JointTrajectory')
        for k, (s, a) in enumerate(zip(demos.states, demos.actions)):
            data = _serialize(demonstration_to_msg(s, a, 0.1, k))
            expected.append(data)
            writer.write('/demonstrations', data, log_time_ns=k)
    node = PlayerNode(start=False, context=context, parameter_overrides=[
        Parameter('bag', value=str(tmp_path / 'valid')), Parameter('rate', value=0.0)])
    sent = []
    node._topic_publishers['/demonstrations'].publish = sent.append
    try:
        node.start()
        assert node.wait_done(timeout=30) and node.skipped == 0 and sent == expected
    finally:
        node.destroy_node()


def _serialize(message):
    from irl_msd_ros.cdr import serialize
    return serialize(message)
