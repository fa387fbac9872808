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
"""Importing the numerical core must not import rclpy (it runs without ROS)."""

import subprocess
import sys


def test_core_does_not_import_rclpy():
    code = ('import sys, irl_msd_ros.core.irl_msd, irl_msd_ros.core.maxent_irl, '
            'irl_msd_ros.core.expert, irl_msd_ros.core.extraction, irl_msd_ros.cli\n'
            'bad = [m for m in sys.modules if m.split(".")[0] in '
            '("rclpy", "mcap", "std_msgs", "trajectory_msgs")]\n'
            'assert not bad, bad')
    subprocess.run([sys.executable, '-c', code], check=True)
