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
What the inference node's resident memory consists of, stage by stage, in one process.

Prints the resident set size (MiB, from ``/proc/self/status``) after each stage of what
the node's process does before its first update: the interpreter, numpy and scipy,
numba, the package's core, the compiled kernels loaded from the cache, rclpy and the
messages, an initialised context, and a constructed inference node.  Each stage's
increase is what it adds; the last line is about what the soak's RSS starts from.
Initialises ROS 2: run it with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a
``ROS_DOMAIN_ID`` of its own.

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=70 python benchmarks/memory_breakdown.py
"""

import importlib
import os
import sys

from procfs import resident_mib


def main() -> int:
    if os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') != 'LOCALHOST':
        print('set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (and a ROS_DOMAIN_ID)',
              file=sys.stderr)
        return 2
    rows = [('interpreter', resident_mib())]

    def stage(name, action):
        action()
        rows.append((name, resident_mib()))

    stage('numpy, scipy.linalg', lambda: [importlib.import_module(name)
                                          for name in ('numpy', 'scipy.linalg')])
    stage('numba', lambda: importlib.import_module('numba'))
    stage('irl_msd_ros.core', lambda: importlib.import_module('irl_msd_ros.core.inference'))
    kernels = importlib.import_module('irl_msd_ros.core.kernels')
    stage('kernels loaded (warm_up)', kernels.warm_up)
    stage('rclpy and the messages', lambda: importlib.import_module(
        'irl_msd_ros.nodes.inference'))
    rclpy = importlib.import_module('rclpy')
    context = rclpy.context.Context()
    stage('rclpy context initialised', lambda: rclpy.init(context=context))
    inference = importlib.import_module('irl_msd_ros.nodes.inference')
    node = []
    stage('inference node constructed', lambda: node.append(
        inference.InferenceNode(context=context)))
    previous = 0.0
    for name, rss in rows:
        print(f'{name:28s} {rss:7.1f} MiB  (+{rss - previous:6.1f})')
        previous = rss
    node[0].destroy_node()
    context.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
