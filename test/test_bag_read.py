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
"""Bag reading, recovery, crash safety, hostile files and the bag CLI."""

import json
import os
from pathlib import Path
import resource
import signal
import subprocess
import sys

from irl_msd_ros.bag_io import (
    bag_info, BagError, BagReader, BagWriter, check_topic, deserialize, recover_bag)
import numpy as np
import pytest

pytest.importorskip('rclpy.serialization')
from irl_msd_ros.conversions import (  # noqa: E402,I100 - needs the ROS messages
    demonstration_to_msg, DEMONSTRATION_TYPE, msg_to_demonstration)

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, '-m', 'irl_msd_ros.cli']


def demo_arrays(seed, count=5, T=50, joints=3):
    rng = np.random.default_rng(seed)
    return rng.standard_normal((count, T, 2 * joints)), rng.standard_normal((count, T - 1,
                                                                             joints))


def write_bag(path, states, actions, sizes=None):
    with BagWriter(path) as writer:
        writer.add_topic('/demonstrations', DEMONSTRATION_TYPE)
        for i, (s, a) in enumerate(zip(states, actions)):
            stamp = 1_700_000_000_000_000_000 + i * 1_000_000
            writer.write('/demonstrations', demonstration_to_msg(s, a, 0.1, stamp),
                         log_time_ns=stamp)
            if sizes is not None:
                sizes.append(writer.bytes_written)
    return path


def read_states(path):
    reader = BagReader(path)
    out = [msg_to_demonstration(deserialize(m), joints=3, horizon=50, dt=0.1)
           for m in reader.messages()]
    return reader, out


def test_round_trip_values_equal(tmp_path):
    states, actions = demo_arrays(0)
    path = write_bag(tmp_path / 'bag', states, actions)
    reader, out = read_states(path)
    assert reader.complete and reader.problem == ''
    assert len(out) == 5
    for (s, a), s0, a0 in zip(out, states, actions):
        np.testing.assert_array_equal(s, s0)
        np.testing.assert_array_equal(a, a0)
    # a bare .mcap reads the same
    _, bare = read_states(path / 'bag_0.mcap')
    np.testing.assert_array_equal(bare[2][0], states[2])
    check_topic(reader, '/demonstrations', DEMONSTRATION_TYPE)
    with pytest.raises(BagError, match='has type'):
        check_topic(reader, '/demonstrations', 'std_msgs/msg/String')
    with pytest.raises(BagError, match='no topic'):
        check_topic(reader, '/other', DEMONSTRATION_TYPE)


def test_truncation_recovers_every_complete_message(tmp_path):
    states, actions = demo_arrays(1, count=8)
    sizes = []
    path = write_bag(tmp_path / 'bag', states, actions, sizes)
    data = (path / 'bag_0.mcap').read_bytes()
    for cut in [9, 50, sizes[0] - 1, sizes[0], sizes[3] + 7, sizes[6] - 2, len(data) - 1]:
        cut_path = tmp_path / f'cut_{cut}.mcap'
        cut_path.write_bytes(data[:cut])
        reader, out = read_states(cut_path)
        acknowledged = sum(size <= cut for size in sizes)
        assert len(out) >= acknowledged
        assert not reader.complete and reader.problem
        for (s, _), s0 in zip(out, states):
            np.testing.assert_array_equal(s, s0)
        recovered = tmp_path / f'recovered_{cut}'
        summary = recover_bag(cut_path, recovered)
        assert summary['messages'] == len(out) and not summary['complete']
        info = bag_info(recovered)
        assert info['complete'] and info['message_count'] == len(out)


WRITER_SCRIPT = """
import sys, numpy as np
from irl_msd_ros.bag_io import BagWriter
from irl_msd_ros.conversions import demonstration_to_msg, DEMONSTRATION_TYPE
rng = np.random.default_rng(5)
writer = BagWriter(sys.argv[1])
writer.add_topic('/demonstrations', DEMONSTRATION_TYPE)
for i in range(100000):
    s = np.full((50, 6), float(i))
    writer.write('/demonstrations', demonstration_to_msg(s, np.zeros((49, 3)), 0.1, i))
    print(i, flush=True)
"""


def test_sigkilled_writer_loses_no_acknowledged_message(tmp_path):
    path = tmp_path / 'killed'
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    process = subprocess.Popen([sys.executable, '-c', WRITER_SCRIPT, str(path)],
                               stdout=subprocess.PIPE, text=True, env=env)
    acknowledged = -1
    for line in process.stdout:
        acknowledged = int(line)
        if acknowledged >= 40:
            break
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=30)
    assert not (path / 'metadata.yaml').exists()
    reader, out = read_states(path)
    assert len(out) >= acknowledged + 1
    for i, (s, _) in enumerate(out):
        assert np.all(s == float(i))
    assert not reader.complete


def run_cli(*argv, memory_gib=None):
    def limit():
        if memory_gib:
            size = int(memory_gib * 2**30)
            resource.setrlimit(resource.RLIMIT_AS, (size, size))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run(CLI + [str(a) for a in argv], capture_output=True, text=True,
                          env=env, timeout=120, preexec_fn=limit)


def hostile_files(tmp_path):
    states, actions = demo_arrays(2, count=3)
    good = write_bag(tmp_path / 'good', states, actions)
    data = (good / 'good_0.mcap').read_bytes()
    magic = b'\x89MCAP0\r\n'
    files = {
        'random bytes': os.urandom(4096),
        'text': b'not a bag at all\n' * 10,
        'empty file': b'',
        'huge record length': magic + b'\x01' + (2**62).to_bytes(8, 'little') + b'x' * 64,
        'huge string length': magic + b'\x01' + (40).to_bytes(8, 'little') +
        (2**31).to_bytes(4, 'little') + b'y' * 36,
        'garbage after header': data[:200] + os.urandom(3000),
    }
    paths = {}
    for name, content in files.items():
        path = tmp_path / (name.replace(' ', '_') + '.mcap')
        path.write_bytes(content)
        paths[name] = path
    return good, paths


def test_hostile_files_fail_cleanly(tmp_path):
    _, paths = hostile_files(tmp_path)
    for name, path in paths.items():
        result = run_cli('bag', 'info', path, memory_gib=3)
        assert 'Traceback' not in result.stderr, name
        assert 'MemoryError' not in result.stderr, name
        if result.returncode == 0:  # readable up to the damage: reported, not hidden
            assert 'Warning: unfinished or damaged' in result.stdout, name
        else:
            assert result.returncode == 2, (name, result.stderr)
            assert len(result.stderr.strip().splitlines()) == 1, name
        infer = run_cli('infer', path, memory_gib=3)
        assert infer.returncode == 2, (name, infer.stderr)
        assert 'Traceback' not in infer.stderr and 'MemoryError' not in infer.stderr, name


def test_wrong_topic_type_schema_and_empty_bags(tmp_path):
    from std_msgs.msg import String
    other = tmp_path / 'other'
    with BagWriter(other) as writer:
        writer.add_topic('/demonstrations', 'std_msgs/msg/String')
        writer.write('/demonstrations', String(data='hello'))
    result = run_cli('infer', other)
    assert result.returncode == 2 and 'has type std_msgs/msg/String' in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    empty = tmp_path / 'empty'
    with BagWriter(empty) as writer:
        writer.add_topic('/demonstrations', DEMONSTRATION_TYPE)
    result = run_cli('infer', empty)
    assert result.returncode == 2 and 'no messages on /demonstrations' in result.stderr
    missing = run_cli('infer', tmp_path / 'nothing_here')
    assert missing.returncode == 2 and 'no such file' in missing.stderr
    # a schema with the right name but no schema record for the channel
    from mcap.writer import Writer
    bare = tmp_path / 'noschema.mcap'
    with open(bare, 'wb') as stream:
        writer = Writer(stream)
        writer.start(profile='ros2')
        channel = writer.register_channel('/demonstrations', 'cdr', 0)
        writer.add_message(channel, 1, b'\x00\x01\x00\x00', 1)
        writer.finish()
    result = run_cli('infer', bare)
    assert result.returncode == 2 and 'has no schema' in result.stderr


def test_reads_bags_of_independent_writers(tmp_path):
    """Read bags of rosbags' rosbag2 writer (MCAP) and of mcap-ros2-support (zstd)."""
    from irl_msd_ros.bag_io import schema_text, type_hash
    from irl_msd_ros.cdr import serialize
    from mcap.records import Schema
    from mcap_ros2.writer import Writer as Ros2Writer
    from rosbags.rosbag2 import StoragePlugin, Writer as RosbagsWriter
    states, actions = demo_arrays(6, count=4)
    messages = [demonstration_to_msg(s, a, 0.1, 7) for s, a in zip(states, actions)]
    rosbag2_dir = tmp_path / 'rosbag2_style'
    with RosbagsWriter(rosbag2_dir, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection(
            '/demonstrations', DEMONSTRATION_TYPE,
            msgdef=schema_text(DEMONSTRATION_TYPE), rihs01=type_hash(DEMONSTRATION_TYPE))
        for i, message in enumerate(messages):
            writer.write(connection, 1000 + i, serialize(message))
    zstd_file = tmp_path / 'zstd.mcap'
    with open(zstd_file, 'wb') as stream:
        writer = Ros2Writer(stream)
        schema = writer.register_msgdef(DEMONSTRATION_TYPE, schema_text(DEMONSTRATION_TYPE))
        assert isinstance(schema, Schema)
        for i, message in enumerate(messages):
            writer.write_message('/demonstrations', schema, message, log_time=1000 + i)
        writer.finish()
    for path in (rosbag2_dir, zstd_file):
        reader, out = read_states(path)
        assert reader.complete, reader.problem
        check_topic(reader, '/demonstrations', DEMONSTRATION_TYPE)
        assert len(out) == 4
        for (s, a), s0, a0 in zip(out, states, actions):
            np.testing.assert_array_equal(s, s0)
            np.testing.assert_array_equal(a, a0)
    result = run_cli('infer', rosbag2_dir, '--quiet')
    assert result.returncode == 0, result.stderr


def test_wrong_encodings_are_rejected(tmp_path):
    from mcap.writer import Writer
    path = tmp_path / 'json.mcap'
    with open(path, 'wb') as stream:
        writer = Writer(stream)
        writer.start(profile='ros2')
        schema = writer.register_schema(DEMONSTRATION_TYPE, 'jsonschema', b'{}')
        channel = writer.register_channel('/demonstrations', 'json', schema)
        writer.add_message(channel, 1, b'{}', 1)
        writer.finish()
    result = run_cli('infer', path)
    assert result.returncode == 2 and "expected 'ros2msg' and 'cdr'" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_duplicate_channel_ids_are_rejected(tmp_path):
    from mcap.data_stream import RecordBuilder
    from mcap.records import Channel, Header, Schema
    builder = RecordBuilder()
    Header(profile='ros2', library='test').write(builder)
    Schema(id=1, name='std_msgs/msg/String', encoding='ros2msg',
           data=b'string data\n').write(builder)
    Channel(id=0, topic='/a', message_encoding='cdr', schema_id=1, metadata={}).write(builder)
    Channel(id=0, topic='/b', message_encoding='cdr', schema_id=1, metadata={}).write(builder)
    path = tmp_path / 'dup.mcap'
    path.write_bytes(b'\x89MCAP0\r\n' + builder.end())
    with pytest.raises(BagError, match='channel id 0 is defined twice'):
        list(BagReader(path).messages())
    result = run_cli('bag', 'info', path)
    assert result.returncode == 2 and 'defined twice' in result.stderr


def test_malformed_messages_in_a_bag_are_skipped(tmp_path):
    states, actions = demo_arrays(3, count=4)
    path = tmp_path / 'mixed'
    with BagWriter(path) as writer:
        writer.add_topic('/demonstrations', DEMONSTRATION_TYPE)
        for i in range(4):
            message = demonstration_to_msg(states[i], actions[i], 0.1, i)
            if i == 1:
                message.points = message.points[:10]
            writer.write('/demonstrations', message)
        writer.write('/demonstrations', b'\x00\x01\x00\x00garbage')
    result = run_cli('infer', path, '--quiet')
    assert result.returncode == 0, result.stderr
    assert 'message 1 on /demonstrations skipped: expected 50 points' in result.stderr
    assert 'message 4 on /demonstrations skipped' in result.stderr


def test_cli_simulate_info_recover_and_infer_equivalence(tmp_path):
    bag = tmp_path / 'sim'
    result = run_cli('simulate', '--demos', 6, '--seed', 4, '--out', bag)
    assert result.returncode == 0, result.stderr
    info = run_cli('bag', 'info', bag, '--json')
    data = json.loads(info.stdout)
    assert data['message_count'] == 6 and data['complete']
    assert data['topics'][0]['type'] == DEMONSTRATION_TYPE
    text = run_cli('bag', 'info', bag).stdout
    assert 'Topic: /demonstrations | Type: trajectory_msgs/msg/JointTrajectory | Count: 6' \
        in text
    again = run_cli('simulate', '--demos', 6, '--seed', 4, '--out', bag)
    assert again.returncode == 2 and 'already exists' in again.stderr
    from_bag = run_cli('infer', bag, '--ignore-velocities', '--quiet', '--json',
                       tmp_path / 'a.json')
    simulated = run_cli('infer', '--simulate', 6, '--seed', 4, '--ignore-velocities',
                        '--quiet', '--json', tmp_path / 'b.json')
    assert from_bag.returncode == 0 and simulated.returncode == 0, from_bag.stderr
    a = json.loads((tmp_path / 'a.json').read_text())
    b = json.loads((tmp_path / 'b.json').read_text())
    for key in a:
        if key not in ('source', 'wall_time_s'):
            assert a[key] == b[key], key
    recovered = run_cli('bag', 'recover', bag, tmp_path / 'copy')
    assert recovered.returncode == 0 and 'recovered 6 messages' in recovered.stdout


@pytest.mark.parametrize('type_name', ['antigravity/msg/Fly', 'os/msg/Path', 'this/msg/Zen',
                                       'std_msgs/msg/Nope', '../x/msg/Y', 'a/b/c/d',
                                       'std_msgs/msg/__class__', ''])
def test_type_names_from_a_bag_never_import_arbitrary_modules(type_name):
    from irl_msd_ros.bag_io import message_class
    before = set(sys.modules)
    with pytest.raises(ValueError):
        message_class(type_name)
    assert not {m for m in set(sys.modules) - before if m.split('.')[0] in
                ('antigravity', 'this', 'os', 'x')}


def test_indexed_message_types_resolve():
    from irl_msd_ros.bag_io import message_class
    from trajectory_msgs.msg import JointTrajectory
    assert message_class('trajectory_msgs/msg/JointTrajectory') is JointTrajectory
    assert message_class('trajectory_msgs/JointTrajectory') is JointTrajectory


LYING_METADATA = {
    'escapes the bag': 'rosbag2_bagfile_information:\n'
                       '  relative_file_paths: [../outside/outside_0.mcap]\n'
                       '  message_count: 5\n',
    'absolute path': 'rosbag2_bagfile_information:\n  relative_file_paths: [{outside}]\n',
    'missing file': 'rosbag2_bagfile_information:\n  relative_file_paths: [nothere_0.mcap]\n',
    'wrong counts and topics': 'rosbag2_bagfile_information:\n  version: 9\n'
                               '  message_count: 1000000000\n  relative_file_paths: []\n'
                               '  topics_with_message_count:\n    - topic_metadata: '
                               '{name: /other, type: x/msg/Y}\n      message_count: 7\n',
    'python tag': '!!python/object/apply:os.system ["touch {marker}"]\n',
    'alias bomb': 'a: &a ["x","x","x","x","x","x","x","x","x"]\n'
                  'b: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]\n'
                  'c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]\nd: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]\n'
                  'rosbag2_bagfile_information: {relative_file_paths: *d}\n',
    'not yaml': '\x00\x01{[: :',
    'a list': '- 1\n- 2\n',
}


@pytest.mark.parametrize('lie', sorted(LYING_METADATA))
def test_a_lying_metadata_yaml_changes_nothing_read(tmp_path, lie):
    """
    Read the bag's own .mcap files whatever its metadata.yaml says.

    Never a path metadata.yaml points at outside the bag, never its counts, and never
    anything it would execute.
    """
    states, actions = demo_arrays(7, count=3)
    bag = write_bag(tmp_path / 'bag', states, actions)
    other_states, other_actions = demo_arrays(8, count=5)
    outside = write_bag(tmp_path / 'outside', other_states, other_actions)
    marker = tmp_path / 'executed'
    text = LYING_METADATA[lie].replace('{outside}', str(outside / 'outside_0.mcap')) \
        .replace('{marker}', str(marker))
    (bag / 'metadata.yaml').write_text(text, encoding='utf-8', errors='surrogateescape')
    reader, got = read_states(bag)
    assert len(got) == 3 and reader.complete
    np.testing.assert_array_equal(np.stack([s for s, _ in got]), states)
    assert not marker.exists()
    assert bag_info(bag)['message_count'] == 3
