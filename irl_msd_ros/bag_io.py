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
rosbag2-compatible MCAP bags (the only module that touches ``mcap``).

A bag is a directory ``NAME/`` holding ``NAME_0.mcap`` and ``metadata.yaml`` (rosbag2
metadata version 9).  The MCAP file uses profile ``ros2``; each schema is named
``pkg/msg/Type`` with encoding ``ros2msg`` and the full dependency text (the top-level
``.msg``, then per nested type a line of 80 ``=``, ``MSG: pkg/Type`` and its text); messages
are ``cdr``; channels carry ``offered_qos_profiles`` and ``topic_type_hash`` metadata.

Crash safety: every message is written as its own chunk and the file is flushed after
it, so a writer killed at any point loses no message that :meth:`BagWriter.write`
returned for (the chunk overhead is about 100 bytes per message).  ``metadata.yaml`` is
written at :meth:`BagWriter.close` through a temporary file and a rename.

Exact CDR: with Fast DDS ``rclpy.serialization.serialize_message`` returns an upper-bound
buffer with trailing bytes after the payload, which ``rosbags`` rejects; the writer stores
the exact CDR length, computed by walking the message type (:func:`cdr_size`).

Status: groundwork for the bag issue (writer and reader of our own bags); the reader of
unfinished bags, ``bag recover`` and the bag CLI are not written yet.
"""

import importlib
import json
import os
from pathlib import Path
import time

from mcap.writer import CompressionType, Writer

ROS_DISTRO = 'jazzy'
SEPARATOR = '=' * 80
_PRIMITIVE_SIZES = {
    'bool': 1, 'boolean': 1, 'byte': 1, 'char': 1, 'octet': 1, 'int8': 1, 'uint8': 1,
    'int16': 2, 'uint16': 2, 'int32': 4, 'uint32': 4, 'float': 4,
    'int64': 8, 'uint64': 8, 'double': 8,
}
RELIABLE_TRANSIENT_LOCAL_QOS = (
    '- history: 1\n  depth: 1000\n  reliability: 1\n  durability: 1\n'
    '  deadline:\n    sec: 9223372036\n    nsec: 854775807\n'
    '  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n'
    '  liveliness: 1\n  liveliness_lease_duration:\n    sec: 9223372036\n'
    '    nsec: 854775807\n  avoid_ros_namespace_conventions: false\n')


def message_class(type_name: str):
    """The Python class of ``pkg/msg/Type`` (or ``pkg/Type``)."""
    parts = type_name.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or parts[1] != 'msg':
        raise ValueError(f'not a message type name: {type_name!r}')
    try:
        module = importlib.import_module(f'{parts[0]}.msg')
        return getattr(module, parts[2])
    except (ImportError, AttributeError):
        raise ValueError(f'unknown message type {type_name!r}') from None


def _share_directory(package: str) -> Path:
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory(package))


def schema_text(type_name: str) -> str:
    """The ``ros2msg`` schema of a type: its ``.msg`` and every nested type's, in order."""
    package, _, name = type_name.partition('/msg/')
    seen, order = set(), []

    def visit(pkg: str, typ: str):
        key = f'{pkg}/{typ}'
        if key in seen:
            return
        seen.add(key)
        order.append(key)
        cls = message_class(f'{pkg}/msg/{typ}')
        for field_type in cls.get_fields_and_field_types().values():
            base = field_type
            if base.startswith('sequence<'):
                base = base[len('sequence<'):-1].split(',')[0]
            base = base.split('[')[0]
            if '/' in base:
                sub_pkg, sub_typ = base.split('/')[0], base.split('/')[-1]
                visit(sub_pkg, sub_typ)

    visit(package, name)
    texts = []
    for index, key in enumerate(order):
        pkg, typ = key.split('/')
        text = (_share_directory(pkg) / 'msg' / f'{typ}.msg').read_text(encoding='utf-8')
        if index == 0:
            texts.append(text.rstrip('\n'))
        else:
            texts.append(f'{SEPARATOR}\nMSG: {pkg}/{typ}\n{text.rstrip(chr(10))}')
    return '\n'.join(texts) + '\n'


def type_hash(type_name: str) -> str:
    """The ``RIHS01_...`` type description hash from ``share/<pkg>/msg/<Type>.json``."""
    package, _, name = type_name.partition('/msg/')
    path = _share_directory(package) / 'msg' / f'{name}.json'
    data = json.loads(path.read_text(encoding='utf-8'))
    for entry in data['type_hashes']:
        if entry['type_name'] == type_name:
            return entry['hash_string']
    raise ValueError(f'no type hash for {type_name} in {path}')


def _align(offset: int, size: int) -> int:
    return offset + (-offset % size)


def _field_size(value, field_type: str, offset: int) -> int:
    if field_type.startswith('sequence<'):
        inner = field_type[len('sequence<'):-1].split(',')[0]
        offset = _align(offset, 4) + 4
        return _elements_size(value, inner, offset)
    if field_type.endswith(']'):
        inner = field_type[:field_type.index('[')]
        return _elements_size(value, inner, offset)
    return _element_size(value, field_type, offset)


def _elements_size(values, inner: str, offset: int) -> int:
    size = _PRIMITIVE_SIZES.get(inner)
    if size is not None:
        count = len(values)
        return _align(offset, size) + size * count if count else offset
    for value in values:
        offset = _element_size(value, inner, offset)
    return offset


def _element_size(value, field_type: str, offset: int) -> int:
    size = _PRIMITIVE_SIZES.get(field_type)
    if size is not None:
        return _align(offset, size) + size
    if field_type == 'string' or field_type.startswith('string<'):
        return _align(offset, 4) + 4 + len(value.encode('utf-8')) + 1
    if field_type.startswith('wstring'):
        raise ValueError('wstring fields are not supported')
    return _message_size(value, offset)


def _message_size(message, offset: int) -> int:
    if not hasattr(message, 'get_fields_and_field_types'):
        raise ValueError(f'cannot size a CDR field holding {type(message).__name__}')
    for name, field_type in message.get_fields_and_field_types().items():
        offset = _field_size(getattr(message, name), field_type, offset)
    return offset


def cdr_size(message) -> int:
    """Exact length of the CDR serialisation of ``message`` (4-byte header included)."""
    return 4 + _message_size(message, 0)


def serialize(message) -> bytes:
    """Exact CDR bytes of a ROS message (no trailing bytes)."""
    from rclpy.serialization import serialize_message
    data = serialize_message(message)
    size = cdr_size(message)
    if size > len(data):
        raise ValueError(f'CDR size {size} exceeds the serialised buffer ({len(data)})')
    return data[:size]


class BagWriter:
    """
    Write a rosbag2-compatible MCAP bag.

    :param path: the bag directory to create (must not exist).
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if self.path.exists():
            raise ValueError(f'bag {self.path} already exists')
        self.path.mkdir(parents=True)
        self.file_name = f'{self.path.name}_0.mcap'
        self._stream = open(self.path / self.file_name, 'wb')
        # chunk_size=1: every message closes its own chunk, so it reaches the file at once
        self._writer = Writer(self._stream, chunk_size=1,
                              compression=CompressionType.NONE)
        self._writer.start(profile='ros2', library='irl_msd_ros')
        self._stream.flush()
        self._topics: dict[str, dict] = {}
        self._first_ns = None
        self._last_ns = None
        self.message_count = 0
        self._closed = False

    def add_topic(self, topic: str, type_name: str,
                  offered_qos_profiles: str = RELIABLE_TRANSIENT_LOCAL_QOS) -> None:
        """Register a topic of ``pkg/msg/Type`` (idempotent for the same type)."""
        if topic in self._topics:
            if self._topics[topic]['type'] != type_name:
                raise ValueError(f'topic {topic} already has type {self._topics[topic]["type"]}')
            return
        schema_id = self._writer.register_schema(
            name=type_name, encoding='ros2msg', data=schema_text(type_name).encode())
        hash_string = type_hash(type_name)
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding='cdr', schema_id=schema_id,
            metadata={'offered_qos_profiles': offered_qos_profiles,
                      'topic_type_hash': hash_string})
        self._topics[topic] = {'type': type_name, 'channel': channel_id, 'count': 0,
                               'qos': offered_qos_profiles, 'hash': hash_string}

    def write(self, topic: str, message, log_time_ns: int | None = None,
              publish_time_ns: int | None = None) -> None:
        """
        Append one message (a ROS message object or exact CDR ``bytes``).

        When this returns the message is in the file (flushed).
        """
        if self._closed:
            raise ValueError('the bag is closed')
        if topic not in self._topics:
            raise ValueError(f'topic {topic} was not added')
        data = message if isinstance(message, (bytes, bytearray)) else serialize(message)
        now = time.time_ns() if log_time_ns is None else int(log_time_ns)
        publish = now if publish_time_ns is None else int(publish_time_ns)
        entry = self._topics[topic]
        self._writer.add_message(channel_id=entry['channel'], log_time=now,
                                 publish_time=publish, data=bytes(data),
                                 sequence=self.message_count)
        self._stream.flush()
        entry['count'] += 1
        self.message_count += 1
        self._first_ns = now if self._first_ns is None else min(self._first_ns, now)
        self._last_ns = now if self._last_ns is None else max(self._last_ns, now)

    def close(self) -> None:
        """Finish the MCAP file (summary, footer) and write ``metadata.yaml``."""
        if self._closed:
            return
        self._closed = True
        self._writer.finish()
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self._stream.close()
        self._write_metadata()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _write_metadata(self) -> None:
        start = self._first_ns or 0
        duration = (self._last_ns - self._first_ns) if self._first_ns is not None else 0
        lines = ['rosbag2_bagfile_information:', '  version: 9',
                 '  storage_identifier: mcap', '  duration:',
                 f'    nanoseconds: {duration}', '  starting_time:',
                 f'    nanoseconds_since_epoch: {start}',
                 f'  message_count: {self.message_count}', '  topics_with_message_count:']
        for topic, entry in self._topics.items():
            qos = entry['qos'].replace('\n', '\n          ').rstrip()
            lines += ['    - topic_metadata:', f'        name: {topic}',
                      f'        type: {entry["type"]}', '        serialization_format: cdr',
                      '        offered_qos_profiles:', f'          {qos}',
                      f'        type_description_hash: {entry["hash"]}',
                      f'      message_count: {entry["count"]}']
        if not self._topics:
            lines[-1] += ' []'
        lines += ['  compression_format: ""', '  compression_mode: ""',
                  '  relative_file_paths:', f'    - {self.file_name}', '  files:',
                  f'    - path: {self.file_name}', '      starting_time:',
                  f'        nanoseconds_since_epoch: {start}', '      duration:',
                  f'        nanoseconds: {duration}',
                  f'      message_count: {self.message_count}', '  custom_data: ~',
                  f'  ros_distro: {ROS_DISTRO}']
        temporary = self.path / 'metadata.yaml.tmp'
        with open(temporary, 'w', encoding='utf-8') as stream:
            stream.write('\n'.join(lines) + '\n')
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, self.path / 'metadata.yaml')
