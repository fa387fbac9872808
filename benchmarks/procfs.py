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
Readings of this process and machine from ``/proc`` (Linux), for the benchmarks.

Standard library only, so that ``memory_breakdown.py`` can import it before anything it
measures.
"""

import os


def resident_mib() -> float:
    """Resident set size of this process (MiB), from /proc."""
    with open('/proc/self/status', encoding='ascii') as status:
        for line in status:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return float('nan')


def host_steal_ns() -> int:
    """
    CPU time the hypervisor withheld from this machine's CPUs since boot (ns), or -1.

    The ``steal`` column of ``/proc/stat`` (in clock ticks): time a virtual CPU had work but
    the host ran something else.  A thread's CPU time (``time.thread_time``) excludes it,
    so a solve on a CPU the host takes away is slow in wall-clock time only.
    """
    try:
        with open('/proc/stat', encoding='ascii') as stat:
            fields = stat.readline().split()
    except OSError:
        return -1
    if fields[0] != 'cpu' or len(fields) < 9:
        return -1
    return int(fields[8]) * 1_000_000_000 // os.sysconf('SC_CLK_TCK')


def thread_schedstat_ns(native_id: int) -> tuple[int, int]:
    """``(on CPU, runnable but waiting for a CPU)`` of a thread of this process (ns)."""
    try:
        with open(f'/proc/self/task/{native_id}/schedstat', encoding='ascii') as stat:
            running, waiting, _ = stat.read().split()
    except (OSError, ValueError):
        return -1, -1
    return int(running), int(waiting)
