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
"""Bag module: exact CDR, schema text, and round trips through independent readers."""

from pathlib import Path

from irl_msd_ros.bag_io import BagWriter, schema_text, type_hash
from irl_msd_ros.cdr import cdr_size, serialize
import numpy as np
import pytest
import yaml

rclpy_serialization = pytest.importorskip('rclpy.serialization')
trajectory_msgs = pytest.importorskip('trajectory_msgs.msg')


def trajectory(rng, points=50, joints=3):
    message = trajectory_msgs.JointTrajectory()
    message.header.frame_id = 'world'
    message.header.stamp.sec = 12
    message.joint_names = [f'joint_{j + 1}' for j in range(joints)]
    for t in range(points):
        point = trajectory_msgs.JointTrajectoryPoint()
        point.positions = rng.standard_normal(joints).tolist()
        point.velocities = rng.standard_normal(joints).tolist()
        point.accelerations = rng.standard_normal(joints).tolist()
        point.time_from_start.sec = t // 10
        point.time_from_start.nanosec = (t % 10) * 100_000_000
        message.points.append(point)
    return message


@pytest.mark.parametrize('points,joints', [(0, 0), (1, 1), (50, 3), (7, 12)])
def test_exact_cdr_is_lossless_and_tight(points, joints):
    message = trajectory(np.random.default_rng(points), points, joints)
    full = rclpy_serialization.serialize_message(message)
    exact = serialize(message)
    assert len(exact) == cdr_size(message) <= len(full)
    JointTrajectory = trajectory_msgs.JointTrajectory
    assert rclpy_serialization.deserialize_message(exact, JointTrajectory) == \
        rclpy_serialization.deserialize_message(full, JointTrajectory)


def test_exact_cdr_of_other_types():
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension
    from visualization_msgs.msg import Marker, MarkerArray
    array = Float64MultiArray(data=[1.0, 2.0, 3.5])
    array.layout.dim = [MultiArrayDimension(label='step', size=3, stride=3)]
    markers = MarkerArray(markers=[Marker(ns='goals', id=3, text='x')])
    for message in (array, markers):
        exact = serialize(message)
        assert rclpy_serialization.deserialize_message(exact, type(message)) == message


def test_schema_text_and_hash():
    text = schema_text('trajectory_msgs/msg/JointTrajectory')
    assert text.startswith('# The header is used')
    for nested in ('std_msgs/Header', 'builtin_interfaces/Time',
                   'trajectory_msgs/JointTrajectoryPoint', 'builtin_interfaces/Duration'):
        assert f"{'=' * 80}\nMSG: {nested}\n" in text
    assert type_hash('trajectory_msgs/msg/JointTrajectory').startswith('RIHS01_')


@pytest.fixture()
def bag(tmp_path):
    rng = np.random.default_rng(0)
    messages = [trajectory(rng) for _ in range(5)]
    path = tmp_path / 'demo'
    with BagWriter(path) as writer:
        writer.add_topic('/demonstrations', 'trajectory_msgs/msg/JointTrajectory')
        for index, message in enumerate(messages):
            writer.write('/demonstrations', message, log_time_ns=1_000_000_000 + index * 1000)
    return path, messages


def test_layout_and_metadata(bag):
    path, messages = bag
    assert sorted(p.name for p in path.iterdir()) == ['demo_0.mcap', 'metadata.yaml']
    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['message_count'] == 5 and info['duration']['nanoseconds'] == 4000
    assert info['starting_time']['nanoseconds_since_epoch'] == 1_000_000_000
    topic = info['topics_with_message_count'][0]
    assert topic['message_count'] == 5
    meta = topic['topic_metadata']
    assert meta['type'] == 'trajectory_msgs/msg/JointTrajectory'
    assert meta['serialization_format'] == 'cdr'
    assert meta['offered_qos_profiles'][0]['durability'] == 'transient_local'
    assert meta['type_description_hash'].startswith('RIHS01_')
    for key in ('compression_format', 'compression_mode', 'relative_file_paths', 'files',
                'custom_data', 'ros_distro'):
        assert key in info
    assert info['files'][0]['path'] == 'demo_0.mcap'


def assert_same_trajectory(got, want):
    assert list(got.joint_names) == list(want.joint_names)
    assert got.header.frame_id == want.header.frame_id
    assert len(got.points) == len(want.points)
    for a, b in zip(got.points, want.points):
        np.testing.assert_array_equal(np.asarray(a.positions), np.asarray(b.positions))
        np.testing.assert_array_equal(np.asarray(a.accelerations),
                                      np.asarray(b.accelerations))
        assert a.time_from_start.nanosec == b.time_from_start.nanosec


def test_rosbags_reads_every_message(bag):
    from rosbags.highlevel import AnyReader
    path, messages = bag
    with AnyReader([Path(path)]) as reader:
        got = [reader.deserialize(raw, connection.msgtype)
               for connection, _, raw in reader.messages()]
        assert reader.message_count == 5
    for a, b in zip(got, messages, strict=True):
        assert_same_trajectory(a, b)


def test_mcap_ros2_support_reads_every_message(bag):
    from mcap_ros2.reader import read_ros2_messages
    path, messages = bag
    got = [item.ros_msg for item in read_ros2_messages(str(path / 'demo_0.mcap'))]
    for a, b in zip(got, messages, strict=True):
        assert_same_trajectory(a, b)


def test_writer_errors(tmp_path, bag):
    path, _ = bag
    with pytest.raises(ValueError, match='already exists'):
        BagWriter(path)
    writer = BagWriter(tmp_path / 'other')
    with pytest.raises(ValueError, match='was not added'):
        writer.write('/nope', b'\x00\x01\x00\x00')
    writer.add_topic('/a', 'std_msgs/msg/String')
    with pytest.raises(ValueError, match='already has type'):
        writer.add_topic('/a', 'std_msgs/msg/Float64')
    writer.close()
    with pytest.raises(ValueError, match='closed'):
        writer.write('/a', b'\x00\x01\x00\x00')
