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
from pathlib import Path
import shutil
import subprocess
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


ROOT = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent


def private_context(domain_id: int):
    """
    Return a fresh rclpy Context in DDS domain ``domain_id``, on loopback only.

    Every test that starts ROS 2 in-process goes through here (``test_lint`` checks), so
    the network rule is asserted before each context, not just set once.
    """
    from irl_msd_ros.graph import assert_loopback_only
    assert_loopback_only()
    import rclpy
    from rclpy.context import Context
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    return context


def module_context(domain_id: int):
    """Return a module-scope fixture: a :func:`private_context`, shut down after the module."""
    @pytest.fixture(scope='module')
    def context():
        made = private_context(domain_id)
        yield made
        made.try_shutdown()
    return context


@pytest.fixture(scope='session', autouse=True)
def _loopback_only():
    from irl_msd_ros.graph import assert_loopback_only
    assert_loopback_only()


@pytest.fixture(scope='session')
def colcon_install(tmp_path_factory):
    """Build the package with colcon (ament_python layout); return its install prefix."""
    colcon = shutil.which('colcon', path=str(VENV_BIN)) or shutil.which('colcon')
    if colcon is None:
        pytest.skip('colcon is not installed')
    base = tmp_path_factory.mktemp('colcon')
    env = dict(os.environ, AMENT_PREFIX_PATH=os.environ.get('AMENT_PREFIX_PATH', sys.prefix),
               PATH=f'{VENV_BIN}{os.pathsep}{os.environ["PATH"]}')
    result = subprocess.run(
        [colcon, '--log-base', str(base / 'log'), 'build', '--base-paths', str(ROOT),
         '--build-base', str(base / 'build'), '--install-base', str(base / 'install')],
        cwd=base, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    return base / 'install' / 'irl_msd_ros'


def installed_env(install: Path, domain: int) -> dict:
    """Return the environment of a process running the colcon-built package in ``domain``."""
    site = next((install / 'lib').glob('python3*/site-packages'))
    env = dict(os.environ, PYTHONPATH=f'{site}{os.pathsep}{os.environ.get("PYTHONPATH", "")}',
               AMENT_PREFIX_PATH=f'{install}{os.pathsep}'
               f'{os.environ.get("AMENT_PREFIX_PATH", sys.prefix)}',
               PATH=f'{VENV_BIN}{os.pathsep}{os.environ["PATH"]}',
               ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED='1')
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    return env


@pytest.fixture(scope='session')
def task():
    from irl_msd_ros.core.task import DEFAULT_TASK
    return DEFAULT_TASK


@pytest.fixture(scope='session')
def expert(task):
    from irl_msd_ros.core.expert import make_expert
    return make_expert(task)
