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
"""Message conversion: demonstrations <-> JointTrajectory, validation, direct CDR."""

import numpy as np
import pytest

rclpy_serialization = pytest.importorskip('rclpy.serialization')
from irl_msd_ros.cdr import (  # noqa: E402,I100 - needs the ROS messages
    demonstration_cdr, demonstration_from_cdr, serialize)
from irl_msd_ros.conversions import (  # noqa: E402
    demonstration_to_msg, joint_names, msg_to_demonstration)


def arrays(T=50, joints=3, seed=0):
    rng = np.random.default_rng(seed)
    return rng.standard_normal((T, 2 * joints)), rng.standard_normal((T - 1, joints))


def test_message_layout_and_round_trip():
    states, actions = arrays()
    message = demonstration_to_msg(states, actions, 0.1, 1_500_000_000_250)
    assert list(message.joint_names) == joint_names(3) == ['joint_1', 'joint_2', 'joint_3']
    assert message.header.stamp.sec == 1500 and message.header.stamp.nanosec == 250
    assert message.points[10].time_from_start.sec == 1
    assert list(message.points[-1].accelerations) == [0.0, 0.0, 0.0]
    s, a = msg_to_demonstration(message, joints=3, horizon=50, dt=0.1)
    np.testing.assert_array_equal(s, states)
    np.testing.assert_array_equal(a, actions)


@pytest.mark.parametrize('T', [2, 3, 7, 50, 51])
@pytest.mark.parametrize('joints', [0, 1, 2, 3, 5, 7, 12])
@pytest.mark.parametrize('frame', ['', 'w', 'ab', 'abc', 'abcd'])
def test_direct_cdr_equals_rclpy(T, joints, frame):
    states, actions = arrays(T, joints, seed=T)
    ours = demonstration_cdr(states, actions, 0.1, 123_456_789_012, frame)
    reference = serialize(demonstration_to_msg(states, actions, 0.1, 123_456_789_012, frame))
    # same length and content; rclpy (Fast DDS) leaves its padding bytes uninitialised
    assert len(ours) == len(reference)
    JointTrajectory = type(demonstration_to_msg(states, actions, 0.1, 0))
    assert rclpy_serialization.deserialize_message(ours, JointTrajectory) == \
        rclpy_serialization.deserialize_message(reference, JointTrajectory)
    # and the direct decoder reads both back exactly
    for data in (ours, reference):
        s, a = demonstration_from_cdr(data, joints=joints, horizon=T, dt=0.1)
        np.testing.assert_array_equal(s, states)
        np.testing.assert_array_equal(a, actions)


def test_direct_decoder_falls_back_for_other_layouts():
    states, actions = arrays()
    message = demonstration_to_msg(states, actions, 0.1, 0)
    message.points[3].effort = [1.0, 2.0, 3.0]
    for point in message.points:
        point.accelerations = []
    s, a = demonstration_from_cdr(serialize(message), joints=3, horizon=50, dt=0.1)
    np.testing.assert_array_equal(s, states)
    assert np.all(a == 0)


@pytest.mark.parametrize('data', [b'', b'\x00\x01\x00\x00garbage', b'\xff' * 300])
def test_direct_decoder_rejects_garbage(data):
    with pytest.raises(ValueError):
        demonstration_from_cdr(data, joints=3, horizon=50)


def broken(change):
    states, actions = arrays()
    message = demonstration_to_msg(states, actions, 0.1, 0)
    change(message)
    return message


@pytest.mark.parametrize('change,problem', [
    (lambda m: setattr(m, 'joint_names', ['a', 'b']), 'expected 3 joints'),
    (lambda m: setattr(m, 'joint_names', ['a', 'a', 'b']), 'duplicates'),
    (lambda m: setattr(m, 'points', m.points[:49]), 'expected 50 points'),
    (lambda m: setattr(m.points[3], 'positions', [1.0, float('nan'), 0.0]), 'NaN or Inf'),
    (lambda m: setattr(m.points[3], 'velocities', [1.0, float('inf'), 0.0]), 'NaN or Inf'),
    (lambda m: setattr(m.points[3], 'positions', [1.0]), 'positions/velocities'),
    (lambda m: setattr(m.points[3], 'accelerations', [1.0, 2.0]), 'accelerations'),
    (lambda m: setattr(m.points[4], 'time_from_start', m.points[2].time_from_start),
     'not increasing'),
    (lambda m: setattr(m.points[4].time_from_start, 'sec', 3), 'expected'),
])
def test_invalid_demonstrations(change, problem):
    message = broken(change)
    with pytest.raises(ValueError, match=problem):
        msg_to_demonstration(message, joints=3, horizon=50, dt=0.1)
    # the direct decoder reports the same problem from the bytes
    with pytest.raises(ValueError, match=problem):
        demonstration_from_cdr(serialize(message), joints=3, horizon=50, dt=0.1)


def test_array_outputs_carry_the_values_bit_for_bit_as_a_double_array():
    """Send a typed array, not a list of floats: NaN and infinite entries included."""
    import array
    from irl_msd_ros.conversions import array_to_multiarray, multiarray_to_array
    values = np.array([[1.0, np.nan, -0.0], [np.inf, 5e-324, -1.7976931348623157e308]])
    message = array_to_multiarray(values, ['step', 'axis'], 3)
    assert isinstance(message.data, array.array) and message.data.typecode == 'd'
    assert np.asarray(message.data).tobytes() == values.tobytes()
    goals = np.array([[1.0, 2.0], [np.nan, np.nan]])        # an undetermined goal
    back = multiarray_to_array(array_to_multiarray(goals, ['step', 'axis'], 3),
                               ['step', 'axis'], goals.shape, allow_nan=True)
    np.testing.assert_array_equal(back, goals)
