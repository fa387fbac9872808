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
"""Shared fixtures: the default task and its expert, hypothesis profiles, ROS isolation."""

import os
import sys

from hypothesis import settings
import pytest

# Network rule: any ROS 2 context a test starts stays on loopback, in its own domain.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', '44')
# the venv made by the Makefile is an ament prefix (message .msg/.json files); on a ROS
# system AMENT_PREFIX_PATH is already set by sourcing its setup file
os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)

settings.register_profile('ci', derandomize=True, deadline=None, max_examples=50,
                          print_blob=True)
settings.register_profile('dev', deadline=None, max_examples=50)
settings.load_profile('ci' if os.environ.get('CI') else
                      os.environ.get('HYPOTHESIS_PROFILE', 'ci'))


def assert_loopback_only() -> None:
    """Fail before any DDS participant exists unless discovery is confined to loopback."""
    assert os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') == 'LOCALHOST', (
        'ROS_AUTOMATIC_DISCOVERY_RANGE must be LOCALHOST before a ROS 2 context starts')
    assert os.environ.get('ROS_DOMAIN_ID', '').isdigit(), 'ROS_DOMAIN_ID must be set'


def private_context(domain_id: int):
    """
    Return a fresh rclpy Context in DDS domain ``domain_id``, on loopback only.

    Every test that starts ROS 2 in-process goes through here (``test_lint`` checks), so
    the network rule is asserted before each context, not just set once.
    """
    assert_loopback_only()
    import rclpy
    from rclpy.context import Context
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    return context


@pytest.fixture(scope='session', autouse=True)
def _loopback_only():
    assert_loopback_only()


@pytest.fixture(scope='session')
def task():
    from irl_msd_ros.core.task import DEFAULT_TASK
    return DEFAULT_TASK


@pytest.fixture(scope='session')
def expert(task):
    from irl_msd_ros.core.expert import make_expert
    return make_expert(task)
