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
Bag throughput benchmark (a script, not a test): ``make bench``.

Writes and reads ``--messages`` JointTrajectory messages of 50 points (3 joints) in one
process and prints messages per second:

- write from ROS message objects (exact CDR via rclpy plus the size walker), from arrays
  (``demonstration_cdr``, what ``irl-msd simulate`` does), each appended as its own
  flushed chunk (the crash-safe default), and from arrays into normal 1 MiB chunks
  without per-message flushes, to show what crash safety costs;
- read + deserialise: stream the bag and decode every message to arrays
  (``demonstration_from_cdr``, what ``irl-msd infer BAG`` does), and into ROS message
  objects with ``rclpy``.
"""

import argparse
import json
from pathlib import Path
import shutil
import tempfile
import time

from irl_msd_ros.bag_io import BagReader, BagWriter, deserialize
from irl_msd_ros.cdr import demonstration_cdr, demonstration_from_cdr
from irl_msd_ros.conversions import demonstration_to_msg, DEMONSTRATION_TYPE
from mcap.writer import Writer
import numpy as np


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--messages', type=int, default=5000)
    parser.add_argument('--json', default='benchmarks/results_bags.json')
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    arrays = [(rng.standard_normal((50, 6)), rng.standard_normal((49, 3)))
              for _ in range(args.messages)]
    messages = [demonstration_to_msg(s, a, 0.1, i) for i, (s, a) in enumerate(arrays)]
    folder = Path(tempfile.mkdtemp(prefix='bench_bags_'))
    results = {'messages': args.messages}
    try:
        started = time.perf_counter()
        with BagWriter(folder / 'safe') as writer:
            writer.add_topic('/demonstrations', DEMONSTRATION_TYPE)
            for i, message in enumerate(messages):
                writer.write('/demonstrations', message, log_time_ns=i)
        results['write_messages_per_s'] = args.messages / (time.perf_counter() - started)
        started = time.perf_counter()
        with BagWriter(folder / 'safe_arrays') as writer:
            writer.add_topic('/demonstrations', DEMONSTRATION_TYPE)
            for i, (s, a) in enumerate(arrays):
                writer.write('/demonstrations', demonstration_cdr(s, a, 0.1, i), log_time_ns=i)
        results['write_per_s'] = args.messages / (time.perf_counter() - started)
        # for comparison only: one big chunk per MiB and no per-message flush
        started = time.perf_counter()
        with open(folder / 'plain.mcap', 'wb') as stream:
            plain = Writer(stream)
            plain.start(profile='ros2')
            schema = plain.register_schema(DEMONSTRATION_TYPE, 'ros2msg', b'')
            channel = plain.register_channel('/demonstrations', 'cdr', schema)
            for i, (s, a) in enumerate(arrays):
                plain.add_message(channel, i, demonstration_cdr(s, a, 0.1, i), i)
            plain.finish()
        results['write_unflushed_per_s'] = args.messages / (time.perf_counter() - started)
        started = time.perf_counter()
        count = 0
        for stored in BagReader(folder / 'safe').messages():
            demonstration_from_cdr(stored.data, joints=3, horizon=50, dt=0.1)
            count += 1
        results['read_deserialize_per_s'] = count / (time.perf_counter() - started)
        started = time.perf_counter()
        count = 0
        for stored in BagReader(folder / 'safe').messages():
            deserialize(stored)
            count += 1
        results['read_deserialize_messages_per_s'] = count / (time.perf_counter() - started)
        results['bytes_per_message_safe'] = (folder / 'safe' / 'safe_0.mcap').stat().st_size \
            / args.messages
        results['bytes_per_message_plain'] = (folder / 'plain.mcap').stat().st_size / \
            args.messages
    finally:
        shutil.rmtree(folder)
    print(f"write from arrays, flushed chunk per message:   {results['write_per_s']:8.0f} "
          'messages/s')
    print(f'write from ROS messages, flushed chunk per msg: '
          f"{results['write_messages_per_s']:8.0f} messages/s")
    print(f'write from arrays, 1 MiB chunks, no flush:      '
          f"{results['write_unflushed_per_s']:8.0f} messages/s")
    print(f'read + deserialize to arrays:                   '
          f"{results['read_deserialize_per_s']:8.0f} messages/s")
    print(f'read + deserialize to ROS messages (rclpy):     '
          f"{results['read_deserialize_messages_per_s']:8.0f} messages/s")
    print(f"file size per message: {results['bytes_per_message_safe']:.0f} B crash-safe, "
          f"{results['bytes_per_message_plain']:.0f} B with big chunks")
    with open(args.json, 'w', encoding='utf-8') as stream:
        json.dump(results, stream, indent=1)
    print(f'wrote {args.json}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
