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
``ros2 run`` layout: colcon builds the package, every node executable starts and stops.

colcon (from PyPI) builds the ament_python package into a temporary directory; each of
the five executables in ``lib/irl_msd_ros`` is started the way ``ros2 run`` would, then
stopped with SIGINT and must exit cleanly (status 0).
"""

import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

from conftest import installed_env
import pytest

ROOT = Path(__file__).resolve().parents[1]
# DDS domains 150-170 belong to this file (test_node_graph.py uses 20-99)
NODES = ('demonstrator', 'inference', 'controller', 'recorder', 'player')
STARTUP = {'demonstrator': 'demonstrator:', 'inference': 'inference ready',
           'controller': 'controller ready', 'recorder': 'recording', 'player': 'playing'}


@pytest.fixture(scope='module')
def install(colcon_install):
    return colcon_install


def test_install_layout(install):
    for name in NODES:
        executable = install / 'lib' / 'irl_msd_ros' / name
        assert executable.is_file() and os.access(executable, os.X_OK), name
    assert (install / 'share' / 'irl_msd_ros' / 'package.xml').is_file()
    assert (install / 'share' / 'ament_index' / 'resource_index' / 'packages' /
            'irl_msd_ros').is_file()
    assert (install / 'share' / 'irl_msd_ros' / 'tasks' / 'default.yaml').is_file()


def test_pip_console_scripts_have_the_same_names():
    for name in NODES:
        assert (Path(sys.executable).parent / name).is_file(), name


def start(install, name, arguments, domain):
    return subprocess.Popen([str(install / 'lib' / 'irl_msd_ros' / name), '--ros-args',
                             *arguments], env=installed_env(install, domain),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_recorder_finishes_its_bag_on_sigterm(install, tmp_path):
    process = start(install, 'recorder', ['-p', f'output:={tmp_path / "bag"}'], 160)
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (tmp_path / 'bag').exists():
            time.sleep(0.05)
        time.sleep(1.0)
        process.send_signal(signal.SIGTERM)
        assert process.wait(timeout=20) == 0, process.stdout.read()
    finally:
        if process.poll() is None:
            process.kill()
            process.wait(timeout=10)
    assert (tmp_path / 'bag' / 'metadata.yaml').is_file()


def test_player_exits_when_done(install):
    process = start(install, 'player', ['-p', f'bag:={ROOT / "bags" / "demonstrations_7"}',
                                        '-p', 'rate:=0.0', '-p', 'linger:=0.5'], 161)
    try:
        assert process.wait(timeout=60) == 0
    finally:
        if process.poll() is None:
            process.kill()
            process.wait(timeout=10)
    assert 'done: 7 messages published' in process.stdout.read()


@pytest.mark.parametrize('name', NODES)
def test_executable_starts_and_stops_on_sigint(install, tmp_path, name):
    arguments = {'recorder': ['-p', f'output:={tmp_path / "bag"}'],
                 'player': ['-p', f'bag:={ROOT / "bags" / "demonstrations_7"}',
                            '-p', 'loop:=true', '-p', 'rate:=0.5'],
                 'controller': ['-p', 'rate:=100.0']}.get(name, [])
    process = start(install, name, arguments, 150 + NODES.index(name))
    try:
        output = []
        reader = threading.Thread(
            target=lambda: output.extend(iter(process.stdout.readline, '')), daemon=True)
        reader.start()
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and process.poll() is None and \
                STARTUP[name] not in ''.join(output):
            time.sleep(0.05)
        assert process.poll() is None, ''.join(output)
        assert STARTUP[name] in ''.join(output), ''.join(output)
        time.sleep(0.5)
        process.send_signal(signal.SIGINT)
        status = process.wait(timeout=20)
        reader.join(timeout=10)
    finally:
        # never leave a node running: it would talk to later tests in its domain
        if process.poll() is None:
            process.kill()
            process.wait(timeout=10)
    assert status == 0, ''.join(output)
    assert 'Traceback' not in ''.join(output)
    if name == 'recorder':
        assert (tmp_path / 'bag' / 'metadata.yaml').is_file()


def test_sigkilled_recorder_keeps_every_message_it_wrote(install, tmp_path):
    """SIGKILL mid-run: whatever the recorder had written is in the bag, intact."""
    from irl_msd_ros.bag_io import BagReader, recover_bag
    from irl_msd_ros.cdr import demonstration_from_cdr
    bag = tmp_path / 'bag'
    recorder = start(install, 'recorder', ['-p', f'output:={bag}'], 163)
    demonstrator = start(install, 'demonstrator', ['-p', 'num_demos:=200',
                                                   '-p', 'period:=0.1'], 163)

    def recorded():
        try:
            return [m.data for m in BagReader(bag).messages(['/demonstrations'])]
        except Exception:  # noqa: B902 - not created yet, or caught mid-record
            return []

    try:
        deadline = time.monotonic() + 60
        before = []
        while time.monotonic() < deadline and len(before) < 5:
            time.sleep(0.1)
            before = recorded()
        assert len(before) >= 5, 'the recorder wrote nothing'
        assert demonstrator.poll() is None and recorder.poll() is None
        recorder.send_signal(signal.SIGKILL)
        recorder.wait(timeout=20)
    finally:
        for process in (recorder, demonstrator):
            if process.poll() is None:
                process.kill()
            process.wait(timeout=10)
    after = recorded()
    assert not (bag / 'metadata.yaml').exists()     # it really died mid-run
    assert len(after) >= len(before) and after[:len(before)] == before
    for data in after:
        states, _ = demonstration_from_cdr(data, joints=3, horizon=50, dt=0.1)
        assert states.shape == (50, 6)
    summary = recover_bag(bag, tmp_path / 'recovered')
    assert [m.data for m in BagReader(tmp_path / 'recovered').messages(['/demonstrations'])] \
        == after, summary
