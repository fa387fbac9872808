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
rosbag2 metadata and QoS profiles as rosbag2 jazzy writes them (``bag_metadata``, ``qos``).

The expected key orders and policy strings are those of rosbag2's jazzy sources named in
:mod:`irl_msd_ros.bag_metadata`; the version-8 integers are the rmw enum values.
"""

from irl_msd_ros.bag_metadata import (
    bag_metadata, dump_metadata, dump_profiles, load_profiles, offered_profile, QosProfile,
    requested_profile)
import pytest
import yaml

ROSBAG2_QOS_KEYS = ['history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
                    'liveliness', 'liveliness_lease_duration',
                    'avoid_ros_namespace_conventions']
ROSBAG2_METADATA_KEYS = ['version', 'storage_identifier', 'duration', 'starting_time',
                         'message_count', 'topics_with_message_count', 'compression_format',
                         'compression_mode', 'relative_file_paths', 'files', 'custom_data',
                         'ros_distro']


def test_profiles_dump_as_a_yaml_sequence_in_rosbag2s_key_order():
    text = dump_profiles([QosProfile(durability='transient_local', depth=1000)])
    parsed = yaml.safe_load(text)
    assert isinstance(parsed, list) and list(parsed[0]) == ROSBAG2_QOS_KEYS
    assert parsed[0]['durability'] == 'transient_local' and parsed[0]['depth'] == 1000
    assert parsed[0]['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    assert load_profiles(text) == [QosProfile(durability='transient_local', depth=1000)]


def test_version_8_integers_are_read():
    text = ('- history: 1\n  depth: 5\n  reliability: 2\n  durability: 1\n'
            '  liveliness: 3\n')
    profile, = load_profiles(text)
    assert (profile.history, profile.reliability, profile.durability, profile.liveliness) == \
        ('keep_last', 'best_effort', 'transient_local', 'manual_by_topic')
    assert profile.depth == 5


@pytest.mark.parametrize('text', [
    '[', '{a: 1}', '- 3', '- reliability: 9', '- durability: sometimes', '- depth: -1',
    '- depth: true', '- deadline: {sec: -1, nsec: 0}', '- deadline: 5',
    '- avoid_ros_namespace_conventions: 1', '!!python/object/apply:os.system ["true"]'])
def test_malformed_profiles_raise_value_error(text):
    with pytest.raises(ValueError):
        load_profiles(text)


def test_empty_text_is_no_profile():
    assert load_profiles('') == [] and load_profiles('  \n') == []


def test_recorder_request_adapts_to_the_offers():
    reliable_latched = QosProfile(durability='transient_local')
    best_effort = QosProfile(reliability='best_effort')
    assert requested_profile([reliable_latched], 100) == QosProfile(
        depth=100, durability='transient_local')
    mixed = requested_profile([reliable_latched, best_effort], 100)
    assert (mixed.reliability, mixed.durability) == ('best_effort', 'volatile')
    assert requested_profile([], 7) == QosProfile(depth=7, reliability='best_effort')


def test_player_offer_follows_agreeing_recorded_offers():
    latched = QosProfile(durability='transient_local', depth=1)
    offer = offered_profile([latched, latched])
    assert offer.durability == 'transient_local' and offer.depth == 10
    assert offered_profile([latched, QosProfile()]) == QosProfile()
    assert offered_profile([]) == QosProfile()


def test_metadata_has_rosbag2s_keys_in_order():
    topics = [{'name': '/demonstrations', 'type': 'trajectory_msgs/msg/JointTrajectory',
               'profiles': [QosProfile(durability='transient_local')],
               'type_hash': 'RIHS01_' + '0' * 64, 'count': 3}]
    files = [{'path': 'bag_0.mcap', 'starting_ns': 5, 'duration_ns': 10, 'count': 3}]
    text = dump_metadata(bag_metadata(topics, files, message_count=3, starting_ns=5,
                                      duration_ns=10))
    info = yaml.safe_load(text)['rosbag2_bagfile_information']
    assert list(info) == ROSBAG2_METADATA_KEYS and info['version'] == 9
    meta = info['topics_with_message_count'][0]['topic_metadata']
    assert list(meta) == ['name', 'type', 'serialization_format', 'offered_qos_profiles',
                          'type_description_hash']
    assert meta['offered_qos_profiles'][0]['durability'] == 'transient_local'
    assert info['files'][0] == {'path': 'bag_0.mcap',
                                'starting_time': {'nanoseconds_since_epoch': 5},
                                'duration': {'nanoseconds': 10}, 'message_count': 3}


def test_rclpy_profiles_convert_both_ways():
    pytest.importorskip('rclpy')
    from irl_msd_ros.qos import from_bag, latched, stream, to_bag
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    for profile in (latched(), latched(1000), stream()):
        again = from_bag(to_bag(profile))
        assert (again.durability, again.reliability, again.depth, again.history) == \
            (profile.durability, profile.reliability, profile.depth, profile.history)
    assert to_bag(latched()).durability == 'transient_local'
    best = from_bag(QosProfile(reliability='best_effort', durability='unknown'), depth=3)
    assert best.reliability == ReliabilityPolicy.BEST_EFFORT and best.depth == 3
    assert best.durability == DurabilityPolicy.SYSTEM_DEFAULT
