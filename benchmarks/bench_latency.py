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
Online latency benchmark (a script, not a test): ``make bench``.

A probe node publishes seeded expert demonstrations of the default task every
``--period`` seconds into an inference node (MSD-REG, its default Anderson step) in the
same process and measures the
time from each publish to the ``learned_reward`` that includes it, for the full state and
for positions only.  It prints the median and p90 latency and how much of it the solve
took (the node's own measurement).
"""

import argparse
import json
import os
import threading
import time

# a benchmark is a private experiment: its DDS traffic never leaves loopback
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

from irl_msd_ros.conversions import demonstration_to_msg  # noqa: E402
from irl_msd_ros.core.expert import make_expert, sample_demonstrations  # noqa: E402
from irl_msd_ros.core.task import DEFAULT_TASK  # noqa: E402
from irl_msd_ros.nodes.inference import InferenceNode, latched  # noqa: E402
import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import MultiThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402


def measure(ignore_velocities: bool, count: int, period: float, domain: int) -> dict:
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    executor = MultiThreadedExecutor(num_threads=4, context=context)
    node = InferenceNode(context=context, parameter_overrides=[
        Parameter('ignore_velocities', value=ignore_velocities)])
    probe = rclpy.create_node('latency_probe', context=context)
    publisher = probe.create_publisher(JointTrajectory, 'demonstrations', latched(1000))
    executor.add_node(node)
    executor.add_node(probe)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    demos = sample_demonstrations(make_expert(DEFAULT_TASK), count, seed=11)
    while publisher.get_subscription_count() == 0:
        time.sleep(0.01)
    sent = []
    for i, (s, a) in enumerate(zip(demos.states, demos.actions)):
        message = demonstration_to_msg(s, a, DEFAULT_TASK.dt, i)
        sent.append(time.perf_counter())
        publisher.publish(message)
        time.sleep(period)
    deadline = time.monotonic() + 60
    while node.last_solved_count < count and time.monotonic() < deadline:
        time.sleep(0.01)
    executor.remove_node(node)
    executor.remove_node(probe)
    executor.shutdown(timeout_sec=10)
    thread.join(timeout=10)
    node.destroy_node()
    probe.destroy_node()
    context.try_shutdown()
    # (publish time, demonstrations received behind it, solve seconds), stamped by the node
    # right after it published the update
    arrivals = list(node.publish_log)
    latency, solve = [], []
    for index in range(1, count):  # the first reward needs min_demos = 2
        hits = [(t, seconds) for t, n, seconds in arrivals if n >= index + 1]
        if hits:
            latency.append(hits[0][0] - sent[index])
            solve.append(hits[0][1])
    latency, solve = np.array(latency), np.array(solve)
    return {'ignore_velocities': ignore_velocities, 'demonstrations': count,
            'period_s': period, 'updates': len(arrivals),
            'median_ms': 1e3 * float(np.median(latency)),
            'p90_ms': 1e3 * float(np.percentile(latency, 90)),
            'median_solve_ms': 1e3 * float(np.median(solve))}


def offline_updates(count: int) -> list:
    """Warm-started updates over the same demonstrations, per tolerance (no ROS)."""
    from irl_msd_ros.core.irl_msd import irl_msd, MsdOptions
    from irl_msd_ros.core.targets import TargetEstimator
    task = DEFAULT_TASK
    states = sample_demonstrations(make_expert(task), count, seed=11).states
    rows = []
    for ignore_velocities in (True, False):
        for step, tolerance in (('adaptive', 1e-8), ('anderson', 1e-8), ('anderson', 1e-6),
                                ('anderson', 1e-4)):
            estimator = TargetEstimator(task.horizon, task.n_state)
            warm, iterations, seconds = None, [], []
            for demo in states:
                estimator.add(demo)
                if estimator.count < 2:
                    continue
                started = time.perf_counter()
                result = irl_msd(task.dynamics(), task.initial_mean, task.initial_cov,
                                 estimator.targets(),
                                 MsdOptions(sigma0_sq=1e4, ignore_velocities=ignore_velocities,
                                            tolerance=tolerance, step=step), warm_start=warm)
                seconds.append(time.perf_counter() - started)
                iterations.append(result.iterations)
                warm = result.state
            rows.append({'ignore_velocities': ignore_velocities, 'step': step,
                         'tolerance': tolerance,
                         'median_iterations': float(np.median(iterations)),
                         'median_ms': 1e3 * float(np.median(seconds))})
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--demos', type=int, default=30)
    parser.add_argument('--period', type=float, default=0.2)
    parser.add_argument('--json', default='benchmarks/results_latency.json')
    args = parser.parse_args(argv)
    domain = int(os.environ.get('ROS_DOMAIN_ID', '42'))
    results = [measure(flag, args.demos, args.period, domain + i)
               for i, flag in enumerate((False, True))]
    for r in results:
        label = 'positions only' if r['ignore_velocities'] else 'full state    '
        print(f"MSD-REG {label}: demonstration -> learned_reward median {r['median_ms']:.1f} "
              f"ms, p90 {r['p90_ms']:.1f} ms (median solve {r['median_solve_ms']:.1f} ms, "
              f"{r['updates']} updates for {r['demonstrations']} demonstrations)")
    offline = offline_updates(args.demos)
    print('warm-started updates offline (same demonstrations):')
    for row in offline:
        label = 'positions only' if row['ignore_velocities'] else 'full state    '
        print(f"  {label} {row['step']:9s} tolerance {row['tolerance']:.0e}: median "
              f"{row['median_iterations']:.0f} iterations, {row['median_ms']:.0f} ms")
    with open(args.json, 'w', encoding='utf-8') as stream:
        json.dump({'online': results, 'offline_updates': offline}, stream, indent=1)
    print(f'wrote {args.json}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
