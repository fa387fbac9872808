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
How long the host keeps a ready process waiting for a CPU: run it beside a benchmark.

Sleeps 1 ms in a loop for ``--seconds`` and prints by how much each sleep overshot
(p50, p99, max, and how many overshot by more than ``--over`` ms).  A process of its own
has an interpreter lock of its own, so what it sees is the host's scheduling, not another
thread of the measured process.  ROS-free.

    python benchmarks/scheduling_delay.py --seconds 160 &
    python benchmarks/soak.py --demos 3000
"""

import argparse
import time

import numpy as np


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seconds', type=float, default=60.0)
    parser.add_argument('--over', type=float, default=20.0, help='ms; counted overshoots')
    args = parser.parse_args(argv)
    overshoot = []
    end = time.perf_counter() + args.seconds
    while time.perf_counter() < end:
        started = time.perf_counter()
        time.sleep(0.001)
        overshoot.append(time.perf_counter() - started - 0.001)
    ms = 1e3 * np.array(overshoot)
    print(f'scheduling delay over {args.seconds:.0f} s ({len(ms)} sleeps of 1 ms): overshoot '
          f'p50 {np.median(ms):.2f} ms, p99 {np.percentile(ms, 99):.2f} ms, max '
          f'{ms.max():.1f} ms; {int((ms > args.over).sum())} above {args.over:.0f} ms')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
