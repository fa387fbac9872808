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
metadata version 9, exactly as :mod:`irl_msd_ros.bag_metadata` describes).  The MCAP file
uses profile ``ros2`` and starts with the ``rosbag2`` Metadata record; each schema is named
``pkg/msg/Type`` with encoding ``ros2msg`` and the full dependency text (the top-level
``.msg``, then per nested type a line of 80 ``=``, ``MSG: pkg/Type`` and its text); messages
are ``cdr``; channels carry ``offered_qos_profiles`` (one profile per recorded publisher)
and ``topic_type_hash`` metadata, so a bare ``.mcap`` has everything ``metadata.yaml``
has.

Crash safety: every message is written as its own chunk and the file is flushed after
it, so a writer killed at any point loses no message that :meth:`BagWriter.write`
returned for (the chunk overhead is about 100 bytes per message).  ``metadata.yaml`` is
written at :meth:`BagWriter.close` through a temporary file and a rename.

Exact CDR: with Fast DDS ``rclpy.serialization.serialize_message`` returns an upper-bound
buffer with trailing bytes after the payload, which ``rosbags`` rejects; the writer stores
the exact CDR bytes (:func:`irl_msd_ros.cdr.serialize`).

Reading (:class:`BagReader`) is always a bounded streaming read of the MCAP records, so
the same code reads finished bags, bags recorded by rosbag2 (a directory with
``metadata.yaml``, or a bare ``.mcap``) and bags whose writer died (no summary, no
footer): every complete message before the damage is returned and the reader reports
where and why it stopped.  It never trusts a declared length: no record may be longer
than what is left of the file, compressed chunks may not claim more than 1 GiB or 1000x
their size, and nothing in a bag is executed (``metadata.yaml`` is read with
``yaml.safe_load`` and only its file names are used, which must stay inside the bag).
"""

from dataclasses import dataclass
import importlib
import json
import os
from pathlib import Path
import re
import struct
import sys
import time

from irl_msd_ros.bag_metadata import (
    bag_metadata, dump_metadata, dump_profiles, load_profiles, MCAP_METADATA_NAME,
    mcap_metadata_record, QosProfile)
from irl_msd_ros.cdr import serialize
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Footer, Message, Schema
from mcap.stream_reader import breakup_chunk, StreamReader
from mcap.writer import CompressionType, Writer
import yaml

SEPARATOR = '=' * 80
DEFAULT_OFFER = (QosProfile(depth=1000, durability='transient_local'),)
"""The offer recorded for a topic added without profiles: what the demonstrator offers."""


_PACKAGE_NAME = re.compile(r'[a-z][a-z0-9_]*')
_TYPE_NAME = re.compile(r'[A-Z][A-Za-z0-9]*')


def _interface_index(package: str) -> str | None:
    """Return the ament ``rosidl_interfaces`` index entry of ``package``, or None."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    for prefix in prefixes + [sys.prefix]:
        entry = Path(prefix) / 'share' / 'ament_index' / 'resource_index' / \
            'rosidl_interfaces' / package
        if entry.is_file():
            return entry.read_text(encoding='utf-8', errors='replace')
    return None


def message_class(type_name: str):
    """
    Return the Python class of ``pkg/msg/Type`` (or ``pkg/Type``).

    Type names come from bag files, so nothing is imported unless the ament index lists
    ``pkg`` as an interface package with ``msg/Type.msg``: a bag cannot make this
    process import an arbitrary module.  Raises ``ValueError`` otherwise.
    """
    parts = type_name.split('/') if isinstance(type_name, str) else []
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if (len(parts) != 3 or parts[1] != 'msg' or not _PACKAGE_NAME.fullmatch(parts[0])
            or not _TYPE_NAME.fullmatch(parts[2])):
        raise ValueError(f'not a message type name: {type_name!r}')
    index = _interface_index(parts[0])
    if index is None or f'msg/{parts[2]}.msg' not in index.split():
        raise ValueError(f'unknown message type {type_name!r} (not in the ament index)')
    try:
        module = importlib.import_module(f'{parts[0]}.msg')
        return getattr(module, parts[2])
    except (ImportError, AttributeError):
        raise ValueError(f'unknown message type {type_name!r}') from None


class BagError(ValueError):
    """A bag cannot be read or written as asked (the message names the problem)."""


def _share_directory(package: str) -> Path:
    """``share/<package>`` in ``AMENT_PREFIX_PATH`` or, failing that, this Python prefix."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    for prefix in prefixes + [sys.prefix]:
        path = Path(prefix) / 'share' / package
        if (path / 'package.xml').exists() or (path / 'msg').is_dir():
            return path
    raise BagError(f'message package {package!r} not found (AMENT_PREFIX_PATH is '
                   f'{os.environ.get("AMENT_PREFIX_PATH", "unset")!r})')


def schema_text(type_name: str) -> str:
    """Return the ``ros2msg`` schema of a type: its ``.msg`` and every nested type's, in order."""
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
    """Return the ``RIHS01_...`` type description hash from ``share/<pkg>/msg/<Type>.json``."""
    package, _, name = type_name.partition('/msg/')
    path = _share_directory(package) / 'msg' / f'{name}.json'
    data = json.loads(path.read_text(encoding='utf-8'))
    for entry in data['type_hashes']:
        if entry['type_name'] == type_name:
            return entry['hash_string']
    raise ValueError(f'no type hash for {type_name} in {path}')


class BagWriter:
    """
    Write a rosbag2-compatible MCAP bag.

    :param path: the bag directory to create (must not exist).
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'bag {self.path} already exists')
        try:
            self.path.mkdir(parents=True)
        except OSError as error:
            raise BagError(f'bag {self.path}: {error.strerror or error}') from None
        self.file_name = f'{self.path.name}_0.mcap'
        self._stream = open(self.path / self.file_name, 'wb')
        # chunk_size=1: every message closes its own chunk, so it reaches the file at once
        self._writer = Writer(self._stream, chunk_size=1,
                              compression=CompressionType.NONE)
        self._writer.start(profile='ros2', library='irl_msd_ros')
        # at the start, not at close: the bare .mcap of a killed recorder has it too
        self._writer.add_metadata(MCAP_METADATA_NAME, mcap_metadata_record())
        self._stream.flush()
        self.bytes_written = self._stream.tell()
        self._topics: dict[str, dict] = {}
        self._first_ns = None
        self._last_ns = None
        self.message_count = 0
        self._closed = False

    def add_topic(self, topic: str, type_name: str, profiles=DEFAULT_OFFER, *,
                  schema: bytes | None = None, hash_string: str | None = None) -> None:
        """
        Register a topic of ``pkg/msg/Type`` (idempotent for the same type).

        :param profiles: the offers of its publishers (a sequence of
            :class:`~irl_msd_ros.bag_metadata.QosProfile`, or rosbag2's YAML text of them).
        :param schema: ``ros2msg`` schema text; built from the installed ``.msg`` files
            when omitted.
        :param hash_string: ``RIHS01_...`` type hash; read from the installed ``.json``
            when omitted.
        :raises ValueError: on unreadable profiles or another type for a known topic.
        """
        if topic in self._topics:
            if self._topics[topic]['type'] != type_name:
                raise ValueError(f'topic {topic} already has type {self._topics[topic]["type"]}')
            return
        profiles = load_profiles(profiles) if isinstance(profiles, str) else list(profiles)
        if schema is None:
            schema = schema_text(type_name).encode()
        if hash_string is None:
            hash_string = type_hash(type_name)
        schema_id = self._writer.register_schema(name=type_name, encoding='ros2msg',
                                                 data=schema)
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding='cdr', schema_id=schema_id,
            metadata={'offered_qos_profiles': dump_profiles(profiles),
                      'topic_type_hash': hash_string})
        self._topics[topic] = {'type': type_name, 'channel': channel_id, 'count': 0,
                               'profiles': profiles, 'hash': hash_string}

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
        self.bytes_written = self._stream.tell()
        entry['count'] += 1
        self.message_count += 1
        self._first_ns = now if self._first_ns is None else min(self._first_ns, now)
        self._last_ns = now if self._last_ns is None else max(self._last_ns, now)

    def topic_count(self, topic: str) -> int:
        """Messages written on ``topic`` so far (0 for a topic not added)."""
        entry = self._topics.get(topic)
        return entry['count'] if entry else 0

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
        topics = [{'name': topic, 'type': entry['type'], 'profiles': entry['profiles'],
                   'type_hash': entry['hash'], 'count': entry['count']}
                  for topic, entry in self._topics.items()]
        files = [{'path': self.file_name, 'starting_ns': start, 'duration_ns': duration,
                  'count': self.message_count}]
        text = dump_metadata(bag_metadata(topics, files, message_count=self.message_count,
                                          starting_ns=start, duration_ns=duration))
        temporary = self.path / 'metadata.yaml.tmp'
        with open(temporary, 'w', encoding='utf-8') as stream:
            stream.write(text)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, self.path / 'metadata.yaml')


MAX_CHUNK_BYTES = 1 << 30
MAX_COMPRESSION_RATIO = 1000


@dataclass
class TopicInfo:
    """What a bag holds on one topic."""

    name: str
    type_name: str
    count: int = 0
    offered_qos_profiles: str = ''
    type_hash: str = ''
    schema: bytes = b''
    schema_encoding: str = ''
    message_encoding: str = ''
    first_ns: int | None = None
    last_ns: int | None = None

    @property
    def profiles(self) -> list[QosProfile]:
        """Return the recorded offers (empty when absent or unreadable: the bag is untrusted)."""
        try:
            return load_profiles(self.offered_qos_profiles)
        except ValueError:
            return []


@dataclass(frozen=True)
class BagMessage:
    """One stored message: exact CDR bytes and its times (nanoseconds)."""

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


class _BoundedFile:
    """
    A read-only file whose reads never ask for more than what is left of it.

    (Not an ``io`` class on purpose: ``mcap`` would wrap it in a ``BufferedReader``, which
    allocates the full requested size before reading.)
    """

    def __init__(self, stream, size: int):
        self._stream = stream
        self._size = size
        # reads are sequential, so the position is counted here rather than asked of the
        # stream for every read (mcap reads a record in several pieces)
        self._position = stream.tell()

    def read(self, n: int = -1) -> bytes:
        left = self._size - self._position
        if n is None or n < 0 or n > left:
            n = max(left, 0)
        data = self._stream.read(n)
        self._position += len(data)
        return data

    def tell(self) -> int:
        return self._position


def bag_files(path: str | Path) -> list[Path]:
    """
    Return the MCAP files of a bag.

    A bag is a bare ``.mcap`` or a directory: its ``metadata.yaml``'s
    ``relative_file_paths`` when present and valid, else its ``*.mcap`` files.

    :raises BagError: when there is no such bag.
    """
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise BagError(f'bag {path}: no such file or directory')
    files = []
    metadata = path / 'metadata.yaml'
    if metadata.is_file() and metadata.stat().st_size < (1 << 20):
        try:
            info = yaml.safe_load(metadata.read_text(encoding='utf-8'))
            names = info['rosbag2_bagfile_information']['relative_file_paths']
            # metadata.yaml is not trusted: only plain, short names of files inside the
            # bag count (no nested aliases turned into strings, no paths out of the bag)
            if not isinstance(names, list) or len(names) > 10000:
                names = []
            for name in names:
                if not isinstance(name, str) or len(name) > 4096:
                    continue
                candidate = (path / name).resolve()
                if path.resolve() in candidate.parents and candidate.is_file():
                    files.append(candidate)
        except (yaml.YAMLError, UnicodeDecodeError, KeyError, TypeError, ValueError,
                OSError):
            files = []
    if not files:
        files = sorted(p for p in path.glob('*.mcap') if p.is_file())
    if not files:
        raise BagError(f'bag {path}: no .mcap file in the directory')
    return files


class BagReader:
    """
    Stream the messages of a bag (see the module docstring).

    After iterating :meth:`messages`, :attr:`complete` tells whether every file ended
    with a valid footer, :attr:`problem` says where and why reading stopped otherwise,
    and :attr:`topics` describes every topic seen.

    :param path: a bag directory or a ``.mcap`` file.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.files = bag_files(path)
        self.topics: dict[str, TopicInfo] = {}
        self.complete = True
        self.problem = ''
        self.message_count = 0

    def messages(self, topics=None):
        """
        Yield :class:`BagMessage` in file order, optionally only of ``topics``.

        :raises BagError: when a file is not MCAP at all, or its channels contradict
            each other (the same id with another topic or schema).
        """
        wanted = None if topics is None else set(topics)
        for file_path in self.files:
            yield from self._file_messages(file_path, wanted)

    def _file_messages(self, file_path: Path, wanted):
        try:
            size = file_path.stat().st_size
            raw = open(file_path, 'rb')
        except OSError as error:
            raise BagError(f'{file_path}: {error.strerror or error}') from None
        with raw:
            if size < 8 or raw.read(8) != b'\x89MCAP0\r\n':
                raise BagError(f'{file_path}: not an MCAP file')
            raw.seek(0)
            reader = StreamReader(_BoundedFile(raw, size), emit_chunks=True,
                                  record_size_limit=size)
            schemas: dict[int, Schema] = {}
            channels: dict[int, Channel] = {}
            footer = False
            try:
                for record in reader.records:
                    if isinstance(record, Chunk):
                        records = self._chunk_records(record, file_path)
                    else:
                        records = [record]
                    for item in records:
                        if isinstance(item, Footer):
                            footer = True
                        message = self._handle(item, schemas, channels, file_path)
                        if message is not None and (wanted is None or
                                                    message.topic in wanted):
                            yield message
            except BagError:
                raise
            except (McapError, struct.error, ValueError, UnicodeDecodeError, EOFError,
                    MemoryError, OSError) as error:
                where = raw.tell()
                self.complete = False
                reason = type(error).__name__ if not str(error) else str(error)
                self.problem = (f'{file_path.name}: stopped at byte {where} of {size} '
                                f'({reason}); the messages before it were read')
                return
            if not footer:
                self.complete = False
                self.problem = f'{file_path.name}: the file ends without a footer'

    def _chunk_records(self, chunk: Chunk, file_path: Path):
        if chunk.uncompressed_size > MAX_CHUNK_BYTES or (
                chunk.compression and chunk.uncompressed_size >
                MAX_COMPRESSION_RATIO * max(len(chunk.data), 1)):
            raise ValueError(f'a chunk claims {chunk.uncompressed_size} bytes')
        if chunk.compression not in ('', 'zstd', 'lz4'):
            raise ValueError(f'unknown chunk compression {chunk.compression!r}')
        # the data are in memory now, so the records inside cannot over-read
        return breakup_chunk(chunk)

    def _handle(self, item, schemas, channels, file_path: Path):
        if isinstance(item, Schema):
            known = schemas.get(item.id)
            if known is not None and (known.name, known.data) != (item.name, item.data):
                raise BagError(f'{file_path}: schema id {item.id} is defined twice, '
                               'differently')
            schemas[item.id] = item
            return None
        if isinstance(item, Channel):
            known = channels.get(item.id)
            if known is not None and (known.topic, known.schema_id) != \
                    (item.topic, item.schema_id):
                raise BagError(f'{file_path}: channel id {item.id} is defined twice, '
                               'differently')
            channels[item.id] = item
            schema = schemas.get(item.schema_id)
            type_name = schema.name if schema is not None else ''
            info = self.topics.get(item.topic)
            if info is None:
                self.topics[item.topic] = TopicInfo(
                    item.topic, type_name, 0, item.metadata.get('offered_qos_profiles', ''),
                    item.metadata.get('topic_type_hash', ''),
                    schema.data if schema is not None else b'',
                    schema.encoding if schema is not None else '', item.message_encoding)
            elif info.type_name != type_name:
                raise BagError(f'{file_path}: topic {item.topic} has two types, '
                               f'{info.type_name or "none"} and {type_name or "none"}')
            return None
        if isinstance(item, Message):
            channel = channels.get(item.channel_id)
            if channel is None:
                raise ValueError(f'a message refers to unknown channel {item.channel_id}')
            info = self.topics[channel.topic]
            info.count += 1
            info.first_ns = item.log_time if info.first_ns is None else \
                min(info.first_ns, item.log_time)
            info.last_ns = item.log_time if info.last_ns is None else \
                max(info.last_ns, item.log_time)
            self.message_count += 1
            return BagMessage(channel.topic, info.type_name, item.log_time,
                              item.publish_time, item.data)
        return None


def check_topic(reader: BagReader, topic: str, type_name: str, *,
                require_messages: bool = True) -> None:
    """
    Raise :class:`BagError` unless ``topic`` is in the bag with type ``type_name``.

    Call it after reading, or with ``require_messages=False`` once the topic's first
    message has been read (its channel and schema are known then).
    """
    info = reader.topics.get(topic)
    if info is None:
        listed = ', '.join(sorted(reader.topics)) or 'none'
        raise BagError(f'bag {reader.path}: no topic {topic} (topics: {listed})')
    if not info.type_name:
        raise BagError(f'bag {reader.path}: topic {topic} has no schema')
    if info.type_name != type_name:
        raise BagError(f'bag {reader.path}: topic {topic} has type {info.type_name}, '
                       f'expected {type_name}')
    if info.schema_encoding != 'ros2msg' or info.message_encoding != 'cdr':
        raise BagError(f'bag {reader.path}: topic {topic} has schema encoding '
                       f'{info.schema_encoding!r} and message encoding '
                       f"{info.message_encoding!r}; expected 'ros2msg' and 'cdr'")
    if require_messages and info.count == 0:
        raise BagError(f'bag {reader.path}: no messages on {topic}')


def deserialize(message: BagMessage):
    """Return the ROS message object of a stored message (raises ``BagError`` if malformed)."""
    from rclpy.serialization import deserialize_message
    cls = message_class(message.type_name)
    try:
        return deserialize_message(message.data, cls)
    except Exception as error:  # noqa: B902 - the C deserializer raises various types
        raise BagError(f'a {message.type_name} message on {message.topic} cannot be '
                       f'deserialized ({type(error).__name__})') from None


def bag_info(path: str | Path) -> dict:
    """Topics, types, counts, duration and completeness, like ``ros2 bag info``."""
    reader = BagReader(path)
    for _ in reader.messages():
        pass
    starts = [t.first_ns for t in reader.topics.values() if t.first_ns is not None]
    ends = [t.last_ns for t in reader.topics.values() if t.last_ns is not None]
    files = [{'path': str(f), 'size': f.stat().st_size} for f in reader.files]
    return {
        'path': str(path), 'files': files, 'message_count': reader.message_count,
        'start_ns': min(starts) if starts else None,
        'end_ns': max(ends) if ends else None,
        'duration_ns': (max(ends) - min(starts)) if starts else 0,
        'complete': reader.complete, 'problem': reader.problem,
        'topics': [{'name': t.name, 'type': t.type_name, 'count': t.count,
                    'serialization_format': 'cdr'} for t in reader.topics.values()],
    }


def recover_bag(source: str | Path, target: str | Path) -> dict:
    """
    Rewrite a (possibly unfinished) bag as a finished, indexed bag.

    Every complete message is kept with its times, topic, schema, QoS and type hash.

    :return: ``{'messages': count, 'complete': bool, 'problem': str}`` of the source.
    """
    reader = BagReader(source)
    writer = BagWriter(target)
    try:
        for message in reader.messages():
            if message.topic not in writer._topics:
                info = reader.topics[message.topic]
                if not info.type_name:
                    raise BagError(f'topic {message.topic} has no schema')
                writer.add_topic(message.topic, info.type_name,
                                 info.profiles or DEFAULT_OFFER,
                                 schema=info.schema, hash_string=info.type_hash or None)
            writer.write(message.topic, message.data, message.log_time_ns,
                         message.publish_time_ns)
    finally:
        writer.close()
    return {'messages': reader.message_count, 'complete': reader.complete,
            'problem': reader.problem}
