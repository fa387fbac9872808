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
"""Lint with the ament_flake8 settings mirrored in setup.cfg."""

from pathlib import Path
import subprocess
import sys

ROOT = Path(__file__).resolve().parents[1]


def test_flake8():
    result = subprocess.run(
        [sys.executable, '-m', 'flake8', 'irl_msd_ros', 'test', 'benchmarks', 'setup.py'],
        cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_copyright_headers():
    missing = [str(path.relative_to(ROOT)) for folder in ('irl_msd_ros', 'test', 'benchmarks')
               for path in (ROOT / folder).rglob('*.py')
               if path.stat().st_size and 'Licensed under the Apache License' not in
               path.read_text(encoding='utf-8')]
    assert not missing


def test_ros_contexts_start_through_the_isolation_helper():
    """A test that called ``rclpy.init`` itself would skip the loopback assertion."""
    offenders = [path.name for path in (ROOT / 'test').glob('test_*.py')
                 if path.name != 'test_lint.py' and
                 'rclpy.' + 'init(' in path.read_text(encoding='utf-8')]
    assert not offenders
