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
Lint exactly as ``colcon test`` does on a ROS 2 machine: ament_flake8 and ament_pep257.

``ament_flake8`` runs flake8 with ament's configuration (max line 99, google import order,
single quotes, its pep257 conventions) and the plugins it brings on a ROS system
(flake8-docstrings, -import-order, -quotes, -builtins, -comprehensions), all pinned in
``requirements/test.txt``.
"""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHECKED = ['irl_msd_ros', 'test', 'benchmarks', 'launch', 'setup.py']


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(monkeypatch):
    from ament_flake8.main import main_with_errors
    monkeypatch.chdir(ROOT)
    rc, errors = main_with_errors(argv=CHECKED)
    assert rc == 0, f'Found {len(errors)} code style errors / warnings:\n' + \
        '\n'.join(errors)


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257(monkeypatch):
    from ament_pep257.main import main
    monkeypatch.chdir(ROOT)
    assert main(argv=CHECKED) == 0, 'Found code style errors / warnings'


def test_copyright_headers():
    folders = [name for name in CHECKED if (ROOT / name).is_dir()]
    missing = [str(path.relative_to(ROOT)) for folder in folders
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
