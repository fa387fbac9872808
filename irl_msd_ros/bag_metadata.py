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
rosbag2 metadata: QoS profiles and ``metadata.yaml``, as rosbag2 jazzy writes them.

Matched against rosbag2's source (jazzy): ``rosbag2_storage/src/rosbag2_storage/qos.cpp``
(``convert<Rosbag2QoS>::encode``: the keys in this order, and from metadata version 9 on
the history, reliability, durability and liveliness policies as the strings of
``rmw_qos_*_policy_to_str``), ``rosbag2_storage/include/rosbag2_storage/yaml.hpp``
(``convert<BagMetadata>``: ``version``, ``storage_identifier``, ``duration``,
``starting_time``, ``message_count``, ``topics_with_message_count`` (per topic
``topic_metadata`` with ``name``, ``type``, ``serialization_format``,
``offered_qos_profiles`` (a YAML sequence in version 9), ``type_description_hash``, and
``message_count``), ``compression_format``, ``compression_mode``, ``relative_file_paths``,
``files``, ``custom_data``, ``ros_distro``), and ``rosbag2_storage_mcap/src/
mcap_storage.cpp`` (channel metadata ``offered_qos_profiles``, the serialised YAML
sequence as a string, and ``topic_type_hash``; a Metadata record named ``rosbag2``
with ``ROS_DISTRO``).  The recorder's request and the player's offer follow rosbag2's
``Rosbag2QoS::adapt_request_to_offers`` and ``adapt_offer_to_recorded_offers``.

Pure Python (``yaml.safe_load``/``safe_dump``): no rclpy here; :mod:`irl_msd_ros.qos`
converts to and from rclpy profiles.
"""

from dataclasses import asdict, dataclass, field, replace

import yaml

METADATA_VERSION = 9
ROS_DISTRO = 'jazzy'
INFINITE = {'sec': 9223372036, 'nsec': 854775807}
"""``RMW_DURATION_INFINITE`` as rosbag2 writes it."""
HISTORY = ('system_default', 'keep_last', 'keep_all', 'unknown')
RELIABILITY = ('system_default', 'reliable', 'best_effort', 'unknown', 'best_available')
DURABILITY = ('system_default', 'transient_local', 'volatile', 'unknown', 'best_available')
LIVELINESS = ('system_default', 'automatic', 'manual_by_node', 'manual_by_topic', 'unknown',
              'best_available')
"""Policy names indexed by their rmw enum value (what metadata version 8 stored)."""
DEFAULT_DEPTH = 10
"""``rmw_qos_profile_default.depth``: the history rosbag2's player offers."""


@dataclass(frozen=True)
class QosProfile:
    """One QoS profile in rosbag2's form (durations as ``{'sec', 'nsec'}``)."""

    history: str = 'keep_last'
    depth: int = DEFAULT_DEPTH
    reliability: str = 'reliable'
    durability: str = 'volatile'
    deadline: dict = field(default_factory=lambda: dict(INFINITE))
    lifespan: dict = field(default_factory=lambda: dict(INFINITE))
    liveliness: str = 'automatic'
    liveliness_lease_duration: dict = field(default_factory=lambda: dict(INFINITE))
    avoid_ros_namespace_conventions: bool = False

    def as_dict(self) -> dict:
        """Return the mapping rosbag2 encodes, keys in its order."""
        return asdict(self)

    @classmethod
    def from_dict(cls, entry) -> 'QosProfile':
        """
        Parse one entry of ``offered_qos_profiles`` (version 9 strings or version 8 ints).

        :raises ValueError: naming the field that cannot be read.
        """
        if not isinstance(entry, dict):
            raise ValueError('a QoS profile must be a mapping')
        values = {}
        for key, names in (('history', HISTORY), ('reliability', RELIABILITY),
                           ('durability', DURABILITY), ('liveliness', LIVELINESS)):
            values[key] = _policy(entry.get(key, getattr(cls(), key)), names, key)
        depth = entry.get('depth', DEFAULT_DEPTH)
        if isinstance(depth, bool) or not isinstance(depth, int) or depth < 0:
            raise ValueError(f'QoS depth: expected a non-negative integer, got {depth!r}')
        values['depth'] = depth
        for key in ('deadline', 'lifespan', 'liveliness_lease_duration'):
            values[key] = _duration(entry.get(key, INFINITE), key)
        avoid = entry.get('avoid_ros_namespace_conventions', False)
        if not isinstance(avoid, bool):
            raise ValueError('QoS avoid_ros_namespace_conventions: expected true or false')
        values['avoid_ros_namespace_conventions'] = avoid
        return cls(**values)


def _policy(value, names: tuple, key: str) -> str:
    if isinstance(value, bool):
        raise ValueError(f'QoS {key}: {value!r} is not a policy')
    if isinstance(value, int):
        if 0 <= value < len(names):
            return names[value]
        raise ValueError(f'QoS {key}: no policy number {value}')
    if isinstance(value, str) and value in names:
        return value
    raise ValueError(f'QoS {key}: {value!r} is not one of {", ".join(names)}')


def _duration(value, key: str) -> dict:
    if not isinstance(value, dict) or set(value) != {'sec', 'nsec'} or not all(
            isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in value.values()):
        raise ValueError(f'QoS {key}: expected {{sec, nsec}} non-negative integers')
    return {'sec': value['sec'], 'nsec': value['nsec']}


def dump_profiles(profiles: list[QosProfile]) -> str:
    """``offered_qos_profiles`` as the string rosbag2 stores in MCAP channel metadata."""
    return yaml.safe_dump([p.as_dict() for p in profiles], sort_keys=False,
                          default_flow_style=False)


def load_profiles(text) -> list[QosProfile]:
    """
    Parse ``offered_qos_profiles`` (a YAML string, or an already parsed sequence).

    Untrusted input: anything that is not a sequence of valid profiles raises
    ``ValueError``; nothing in it is executed (``yaml.safe_load``).
    """
    if isinstance(text, str):
        if not text.strip():
            return []
        try:
            text = yaml.safe_load(text)
        except yaml.YAMLError as error:
            raise ValueError(f'offered_qos_profiles: not YAML ({type(error).__name__})') \
                from None
    if not isinstance(text, list):
        raise ValueError('offered_qos_profiles: expected a sequence of profiles')
    return [QosProfile.from_dict(entry) for entry in text]


def requested_profile(offers: list[QosProfile], depth: int) -> QosProfile:
    """
    Return what a recorder should request to match every offer (``adapt_request_to_offers``).

    Reliable only if every publisher is reliable, transient_local only if every publisher
    is; history keep_last ``depth``.
    """
    reliable = bool(offers) and all(p.reliability == 'reliable' for p in offers)
    durable = bool(offers) and all(p.durability == 'transient_local' for p in offers)
    return QosProfile(depth=depth, reliability='reliable' if reliable else 'best_effort',
                      durability='transient_local' if durable else 'volatile')


def offered_profile(profiles: list[QosProfile]) -> QosProfile:
    """
    Return what ``ros2 bag play`` offers for the recorded profiles.

    rosbag2's ``Rosbag2QoS::adapt_offer_to_recorded_offers``: if every recorded profile
    agrees on the policies that affect compatibility (reliability, durability, deadline,
    liveliness and its lease), that profile with the default history (keep_last 10);
    otherwise rosbag2's default (reliable, volatile).
    """
    if not profiles:
        return QosProfile()
    first = profiles[0]
    keys = ('reliability', 'durability', 'deadline', 'liveliness', 'liveliness_lease_duration')
    if all(all(getattr(p, k) == getattr(first, k) for k in keys) for p in profiles):
        return replace(first, history='keep_last', depth=DEFAULT_DEPTH)
    return QosProfile()


def bag_metadata(topics: list[dict], files: list[dict], *, message_count: int,
                 starting_ns: int, duration_ns: int) -> dict:
    """
    Return the ``metadata.yaml`` mapping of a bag.

    :param topics: per topic ``name``, ``type``, ``profiles`` (list of
        :class:`QosProfile`), ``type_hash`` and ``count``.
    :param files: per file ``path``, ``starting_ns``, ``duration_ns`` and ``count``.
    """
    return {'rosbag2_bagfile_information': {
        'version': METADATA_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': int(duration_ns)},
        'starting_time': {'nanoseconds_since_epoch': int(starting_ns)},
        'message_count': int(message_count),
        'topics_with_message_count': [
            {'topic_metadata': {
                'name': topic['name'], 'type': topic['type'],
                'serialization_format': 'cdr',
                'offered_qos_profiles': [p.as_dict() for p in topic['profiles']],
                'type_description_hash': topic['type_hash']},
             'message_count': int(topic['count'])} for topic in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f['path'] for f in files],
        'files': [{'path': f['path'],
                   'starting_time': {'nanoseconds_since_epoch': int(f['starting_ns'])},
                   'duration': {'nanoseconds': int(f['duration_ns'])},
                   'message_count': int(f['count'])} for f in files],
        'custom_data': None,
        'ros_distro': ROS_DISTRO,
    }}


def dump_metadata(metadata: dict) -> str:
    """``metadata.yaml`` text (``yaml.safe_dump``, keys in rosbag2's order)."""
    return yaml.safe_dump(metadata, sort_keys=False, default_flow_style=False)


MCAP_METADATA_NAME = 'rosbag2'
"""Name of the MCAP Metadata record rosbag2's mcap storage writes."""


def mcap_metadata_record() -> dict:
    """Return the key-value pairs of that record."""
    return {'ROS_DISTRO': ROS_DISTRO}
