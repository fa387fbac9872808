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
from irl_msd_ros.conversions import demonstration_to_msg, reward_to_msg  # noqa: E402
from irl_msd_ros.core.expert import make_expert, sample_demonstrations  # noqa: E402
from irl_msd_ros.core.irl_msd import irl_msd, MsdOptions  # noqa: E402
from irl_msd_ros.core.targets import estimate_targets  # noqa: E402
from irl_msd_ros.core.task import DEFAULT_TASK  # noqa: E402
from rclpy.context import Context  # noqa: E402
from std_msgs.msg import Float64MultiArray, MultiArrayDimension  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

FUZZ = settings(max_examples=1000, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow, HealthCheck.data_too_large])
values = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                   st.sampled_from([0.0, 1e308, -1e308, 1e-308]))


@pytest.fixture(scope='module')
def context():
    ctx = Context()
    rclpy.init(context=ctx, domain_id=97)
    yield ctx
    ctx.try_shutdown()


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
    @given(message=trajectories())
    def feed(message):
        node._on_demonstration(message)   # must not raise

    try:
        feed()
        assert node._estimator.count == node.received
        # whatever was accepted is finite; now a clean valid run gives the right answer
        node._on_reset(Trigger.Request(), Trigger.Response())
        demos = sample_demonstrations(make_expert(DEFAULT_TASK), 5, seed=2)
        for s, a in zip(demos.states, demos.actions):
            node._on_demonstration(demonstration_to_msg(s, a, 0.1, 0))
        node._solve_if_needed()
        assert np.all(np.isfinite(node.last_reward_matrices))
        task = DEFAULT_TASK
        offline = irl_msd(task.dynamics(), task.initial_mean, task.initial_cov,
                          estimate_targets(demos.states), MsdOptions(step='anderson'))
        np.testing.assert_allclose(node.last_result.state_linear, offline.state_linear,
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
