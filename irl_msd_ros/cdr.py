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
CDR, the one module that knows its layout: exact sizes, exact bytes, demonstrations.

- :func:`cdr_size` walks a ROS message's fields (the generated class's field types) and
  returns the exact length of its CDR serialisation; :func:`serialize` is rclpy's
  serialisation trimmed to it (rclpy's Fast DDS buffer has trailing bytes that rosbags
  rejects).
- :func:`demonstration_cdr` and :func:`demonstration_from_cdr` encode and decode a
  demonstration (``conversions.demonstration_to_msg``'s layout) straight from and to
  arrays, byte for byte what rclpy would produce, without message objects
  (``benchmarks/bench_bags.py`` measures both paths); any other layout falls back to
  rclpy.

``test/test_conversions.py`` and ``test/test_bag_io.py`` check all of it against rclpy.
"""

import functools
import struct

from irl_msd_ros.core.containers import FloatArray
import numpy as np

_PRIMITIVE_SIZES = {
    'bool': 1, 'boolean': 1, 'byte': 1, 'char': 1, 'octet': 1, 'int8': 1, 'uint8': 1,
    'int16': 2, 'uint16': 2, 'int32': 4, 'uint32': 4, 'float': 4,
    'int64': 8, 'uint64': 8, 'double': 8,
}
"""Sizes of the CDR primitive types, in bytes."""


_PLANS: dict[type, tuple] = {}


def _plan(cls) -> tuple:
    """Per message class: ``(attribute, kind, detail)`` for every field, cached."""
    plan = _PLANS.get(cls)
    if plan is not None:
        return plan
    steps = []
    for name, field_type in cls.get_fields_and_field_types().items():
        # the generated classes store field ``x`` in slot ``_x`` (its property adds checks)
        attribute = f'_{name}' if f'_{name}' in getattr(cls, '__slots__', ()) else name
        sequence = field_type.startswith('sequence<')
        inner = field_type[len('sequence<'):-1].split(',')[0] if sequence else field_type
        array = not sequence and inner.endswith(']')
        if array:
            inner = inner[:inner.index('[')]
        if inner.startswith('wstring'):
            raise ValueError('wstring fields are not supported')
        if inner in _PRIMITIVE_SIZES:
            kind = 'primitive'
            detail = _PRIMITIVE_SIZES[inner]
        elif inner == 'string' or inner.startswith('string<'):
            kind, detail = 'string', None
        else:
            kind, detail = 'message', None   # sized by the nested value's own plan
        steps.append((attribute, kind, detail, sequence, array))
    plan = _PLANS[cls] = tuple(steps)
    return plan


def _message_size(message, offset: int) -> int:
    plan = _PLANS.get(type(message))
    if plan is None:
        if not hasattr(message, 'get_fields_and_field_types'):
            raise ValueError(f'cannot size a CDR field holding {type(message).__name__}')
        plan = _plan(type(message))
    for attribute, kind, detail, sequence, array in plan:
        value = getattr(message, attribute)
        if sequence:
            offset += (-offset % 4) + 4
        if sequence or array:
            if kind == 'primitive':
                if len(value):
                    offset += (-offset % detail) + detail * len(value)
            elif kind == 'string':
                for item in value:
                    offset += (-offset % 4) + 5 + len(item.encode('utf-8'))
            else:
                for item in value:
                    offset = _message_size(item, offset)
        elif kind == 'primitive':
            offset += (-offset % detail) + detail
        elif kind == 'string':
            offset += (-offset % 4) + 5 + len(value.encode('utf-8'))
        else:
            offset = _message_size(value, offset)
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


def _point_fields(base: int, T: int, joints: int) -> tuple[np.ndarray, int]:
    """
    Payload offsets of every point's fields in a canonical demonstration, and the end.

    A canonical point has ``joints`` positions, velocities and accelerations, no effort.
    Its layout depends only on its start offset modulo 8 (0 or 4), so the two possible
    layouts are computed once.  Columns: the three sequence counts, the effort count, the three
    double arrays, the ``time_from_start`` pair; shape ``(T, 8)``.
    """
    layouts = {}
    for start in (0, 4):
        offset = start
        counts, data = [], []
        for _ in range(3):
            offset += -offset % 4
            counts.append(offset)
            offset += 4
            if joints:
                offset += -offset % 8
            data.append(offset)
            offset += 8 * joints
        offset += -offset % 4
        counts.append(offset)
        layouts[start] = (np.array(counts + data + [offset + 4]) - start, offset + 12 - start)
    # which of the two layouts each point uses: the next point's start modulo 8 depends
    # only on this one's, so the sequence settles after at most one point into a constant
    # or alternating pattern
    step = {kind: (kind + layouts[kind][1]) % 8 for kind in (0, 4)}
    first = base % 8
    second = step[first]
    if step[second] == second:
        kinds = np.full(T, second)
        kinds[:1] = first
    else:
        kinds = np.where(np.arange(T) % 2 == 0, first, second)
    sizes = np.where(kinds == 0, layouts[0][1], layouts[4][1])
    starts = base + np.concatenate([[0], np.cumsum(sizes[:-1])]).astype(np.int64)
    relative = np.where((kinds == 0)[:, None], layouts[0][0], layouts[4][0])
    return relative + starts[:, None], int(base + sizes.sum())


@functools.lru_cache(maxsize=16)
def _point_bytes(base: int, T: int, joints: int) -> tuple[np.ndarray, int]:
    """
    Body offsets of every payload byte of the points.

    Per point: the four sequence counts (positions, velocities, accelerations, effort),
    the positions, velocities and accelerations, then ``time_from_start``.

    :return: ``(T, 16 + 24 joints + 8)`` offsets relative to ``base``, and the body size.
        Computed once per layout (the simulator writes thousands of equal-sized messages);
        16 layouts are kept, so hostile frame ids of many lengths cannot grow the cache
        without bound (at T = 2000 with 7 joints an entry is about 3 MB).
    """
    fields, size = _point_fields(base, T, joints)
    fields = fields - base
    widths = [4] * 4 + [8 * joints] * 3 + [8]
    index = np.concatenate([fields[:, [c]] + np.arange(w) for c, w in enumerate(widths)],
                           axis=1)
    index.setflags(write=False)
    return index, size - base


@functools.lru_cache(maxsize=16)
def _header_after_stamp(frame_id: str, joints: int, T: int) -> bytes:
    """
    Return the bytes between the stamp and the points: frame id, joint names, point count.

    The stamp is 8 bytes after the 4-byte encapsulation, so every alignment here is the
    same for every message of one layout.  16 layouts are kept (as in :func:`_point_bytes`).
    """
    head = bytearray(12)      # encapsulation and stamp: their length is what matters here

    def align(size: int) -> None:
        head.extend(bytes(-(len(head) - 4) % size))

    def string(text: str) -> None:
        data = text.encode('utf-8')
        align(4)
        head.extend(struct.pack('<I', len(data) + 1))
        head.extend(data + b'\x00')

    string(frame_id)
    align(4)
    head.extend(struct.pack('<I', joints))
    from irl_msd_ros.conversions import joint_names
    for name in joint_names(joints):
        string(name)
    align(4)
    head.extend(struct.pack('<I', T))
    return bytes(head[12:])


@functools.lru_cache(maxsize=16)
def _point_template(T: int, joints: int, dt: float) -> np.ndarray:
    """
    Return each point's payload with its sequence counts and ``time_from_start`` set.

    Shape ``(T, 3 + 3 joints)`` of float64 slots, viewed as bytes: 16 bytes of counts
    (positions, velocities, accelerations, effort), the three double arrays, 8 bytes of
    time; the row is a whole number of 8-byte slots, so the arrays are copied in as
    floats.  Read-only: :func:`demonstration_cdr` copies it.
    """
    template = np.zeros((T, 3 + 3 * joints))
    raw = template.view(np.uint8)
    counts = np.zeros((T, 4), dtype='<u4')
    counts[:, :3] = joints
    raw[:, :16] = counts.view(np.uint8)
    nanoseconds = np.rint(np.arange(T) * dt * 1e9).astype(np.int64)
    stamps = np.stack([nanoseconds // 1_000_000_000, nanoseconds % 1_000_000_000],
                      axis=1).astype('<u4')
    raw[:, -8:] = stamps.view(np.uint8)
    template.setflags(write=False)
    return template


def demonstration_cdr(states: FloatArray, actions: FloatArray, dt: float, stamp_ns: int,
                      frame_id: str = '') -> bytes:
    """
    Return the exact CDR bytes of :func:`demonstration_to_msg`, encoded straight from the arrays.

    Byte for byte what ``rclpy`` serialises (trailing bytes trimmed), without building
    the message; the simulator and the benchmarks use it.  What is equal for every
    message of one layout (the header after the stamp, the points' counts and times) is
    built once per layout.
    """
    states = np.asarray(states, dtype='<f8')
    actions = np.asarray(actions, dtype='<f8')
    T, n = states.shape
    joints = n // 2
    if n != 2 * joints or actions.shape != (T - 1, joints):
        raise ValueError(f'states {states.shape} and actions {actions.shape} do not fit')
    head = b'\x00\x01\x00\x00' + struct.pack(      # encapsulation: CDR, little endian
        '<iI', int(stamp_ns // 1_000_000_000), int(stamp_ns % 1_000_000_000)) + \
        _header_after_stamp(frame_id, joints, T)
    index, size = _point_bytes(len(head) - 4, T, joints)
    rows = _point_template(T, joints, float(dt)).copy()
    rows[:, 2:2 + n] = states                   # positions then velocities, as in the state
    rows[:-1, 2 + n:2 + n + joints] = actions   # accelerations; the last point's stay zero
    body = np.zeros(size, dtype=np.uint8)
    body[index] = rows.view(np.uint8)
    return head + body.tobytes()


def demonstration_from_cdr(data: bytes, *, joints: int, horizon: int,
                           dt: float | None = None) -> tuple[FloatArray, FloatArray]:
    """
    Decode a demonstration's CDR bytes straight to arrays (no ROS message objects).

    Same checks and result as :func:`msg_to_demonstration`; a message in the canonical
    layout (``joints`` positions, velocities and accelerations per point, no effort) is
    decoded with a few vector operations, anything else through ``rclpy``.

    :raises ValueError: naming the problem, also for bytes that are not a
        ``JointTrajectory`` at all.
    """
    try:
        return _decode_canonical(bytes(data), joints, horizon, dt)
    except _NotCanonical:
        pass
    from rclpy.serialization import deserialize_message
    from trajectory_msgs.msg import JointTrajectory
    try:
        message = deserialize_message(bytes(data), JointTrajectory)
    except Exception as error:  # noqa: B902 - the C deserializer raises various types
        raise ValueError(f'not a valid JointTrajectory ({type(error).__name__})') from None
    from irl_msd_ros.conversions import msg_to_demonstration
    return msg_to_demonstration(message, joints=joints, horizon=horizon, dt=dt)


class _NotCanonical(Exception):
    pass


def _decode_canonical(data: bytes, joints: int, horizon: int, dt):
    if len(data) < 16 or data[:4] != b'\x00\x01\x00\x00':
        raise _NotCanonical
    view = memoryview(data)[4:]
    offset = 8                                             # header.stamp

    def u32(at: int) -> int:
        if at + 4 > len(view):
            raise _NotCanonical
        return struct.unpack_from('<I', view, at)[0]

    def skip_string(at: int) -> tuple[int, bytes]:
        at += -at % 4
        size = u32(at)
        if size < 1 or at + 4 + size > len(view):
            raise _NotCanonical
        return at + 4 + size, bytes(view[at + 4:at + 3 + size])

    offset, _ = skip_string(offset)                        # header.frame_id
    offset += -offset % 4
    count = u32(offset)
    offset += 4
    if count > len(view):
        raise _NotCanonical
    names = []
    for _ in range(count):
        offset, name = skip_string(offset)
        names.append(name)
    if len(names) != joints:
        raise ValueError(f'expected {joints} joints, got {len(names)}')
    if len(set(names)) != len(names):
        raise ValueError('joint_names contains duplicates')
    offset += -offset % 4
    points = u32(offset)
    offset += 4
    if points != horizon:
        raise ValueError(f'expected {horizon} points (the horizon), got {points}')
    index, size = _point_bytes(offset, horizon, joints)
    if offset + size != len(view):
        raise _NotCanonical
    row = np.frombuffer(view, dtype=np.uint8)[offset:][index]
    width = 8 * joints

    def take(start: int, size: int, dtype) -> np.ndarray:
        return np.ascontiguousarray(row[:, start:start + size]).view(dtype)

    counts = take(0, 16, '<u4')
    if (counts[:, :3] != joints).any() or counts[:, 3].any():
        raise _NotCanonical
    states = np.empty((horizon, 2 * joints))
    if joints:
        states[:, :joints] = take(16, width, '<f8')
        states[:, joints:] = take(16 + width, width, '<f8')
        actions = take(16 + 2 * width, width, '<f8')
    else:
        actions = np.zeros((horizon, 0))
    times = take(16 + 3 * width, 8, '<u4').astype(np.int64)
    sec = times[:, 0].astype(np.int32).astype(np.int64)   # Duration.sec is signed
    elapsed = sec + 1e-9 * times[:, 1]
    # report the first point with a problem, checked in msg_to_demonstration's order
    not_increasing = np.flatnonzero(np.diff(elapsed) <= 0) + 1
    off_grid = np.flatnonzero(np.abs(elapsed - np.arange(horizon) * dt) > 1e-6) \
        if dt is not None else np.array([], dtype=np.int64)
    first_bad = min([int(a[0]) for a in (not_increasing, off_grid) if a.size], default=None)
    if first_bad is not None:
        t = first_bad
        if not_increasing.size and not_increasing[0] == t:
            raise ValueError(f'point {t}: time_from_start is not increasing')
        raise ValueError(f'point {t}: time_from_start {elapsed[t]:.9g} s, expected '
                         f'{t * dt:.9g} s (dt = {dt})')
    if not (np.isfinite(states).all() and np.isfinite(actions).all()):
        raise ValueError('positions, velocities or accelerations contain NaN or Inf')
    return states, actions[:-1].copy()
