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

A probe node publishes seeded expert demonstrations every ``--period`` seconds into an
inference node (its defaults apart from the matching) in the same process, over DDS on
loopback, and measures the time from each publish to the publication of the first update
whose statistics include it (the node's :attr:`~InferenceNode.updates`), with the solve
time the node measured and where the rest went: to the node (publish until the
demonstration is buffered: DDS, the executor, the conversion), waiting for the solver
thread, the statistics, and after the solve (goals, messages, publishing).  Cases: the
built-in task with task-space, positions-only and full-state matching; the 7-joint arm
(T = 100) with task-space and positions-only matching.  Prints median, p90, p99 and max.
The graph spins on the nodes' own single-threaded executor; ``--executor multi`` measures
the 4-thread ``MultiThreadedExecutor`` it used before (``irl_msd_ros/graph.py`` says why
it no longer does).
"""

import argparse
import itertools
import json
import os
from pathlib import Path
import tempfile
import time

from irl_msd_ros.conversions import demonstration_to_msg
from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.task import DEFAULT_TASK, task_from_dict
from irl_msd_ros.evaluation.tasks import ARM7_TASK_DICT
from irl_msd_ros.graph import EXECUTOR_HELP, EXECUTORS, InProcessGraph
from irl_msd_ros.nodes.inference import InferenceNode
from irl_msd_ros.qos import demonstrations_publisher
import numpy as np
from summary import format_ms
from trajectory_msgs.msg import JointTrajectory
import yaml

CASES = (('builtin', 'task'), ('builtin', 'positions'), ('builtin', 'full'),
         ('arm7', 'task'), ('arm7', 'positions'))


def latencies(updates, sent: list) -> tuple[np.ndarray, np.ndarray, dict]:
    """
    Per demonstration ``i >= 2``: publish -> first update holding it; its solve time.

    :return: latencies, solve times (seconds) and, for the updates whose newest
        demonstration is the one measured, the parts of its latency: ``arrival`` (publish
        -> buffered), ``wait`` (buffered -> the solver thread takes it up), ``statistics``
        (-> the solve starts), ``after`` (solve end -> published).
    """
    latency, solve = [], []
    parts = {'arrival': [], 'wait': [], 'statistics': [], 'after': []}
    for index in range(1, len(sent)):        # the first update needs min_demos = 2
        hit = next((u for u in updates if u.received >= index + 1), None)
        if hit is not None:
            latency.append(hit.published_at - sent[index])
            solve.append(hit.solve_seconds)
            if hit.received == index + 1:    # its newest demonstration is this one
                parts['arrival'].append(hit.received_at - sent[index])
                parts['wait'].append(hit.started_at - hit.received_at)
                parts['statistics'].append(hit.solved_at - hit.solve_seconds - hit.started_at)
                parts['after'].append(hit.published_at - hit.solved_at)
    return np.array(latency), np.array(solve), {k: np.array(v) for k, v in parts.items()}


def measure(task_name: str, matching: str, count: int, period: float, domain: int,
            task_file: str, executor: str = 'single') -> dict:
    task = DEFAULT_TASK if task_name == 'builtin' else task_from_dict(ARM7_TASK_DICT)
    demos = sample_demonstrations(make_expert(task), count, seed=11)
    with InProcessGraph(domain, executor=executor) as graph:
        node = graph.add(InferenceNode, matching=matching, task_file=task_file)
        probe = graph.probe('latency_probe')
        publisher = probe.create_publisher(JointTrajectory, 'demonstrations',
                                           demonstrations_publisher(count))
        graph.wait(lambda: publisher.get_subscription_count() > 0, 30, 'matching')
        sent = []
        for i, (s, a) in enumerate(zip(demos.states, demos.actions)):
            message = demonstration_to_msg(s, a, task.dt, i)
            sent.append(time.perf_counter())
            publisher.publish(message)
            time.sleep(period)
        node.wait_for_update(received=count, timeout=120)
        latency, solve, parts = latencies(node.updates, sent)
        updates = len(node.updates)
    return {'task': task_name, 'matching': matching, 'demonstrations': count,
            'period_s': period, 'updates': updates,
            'median_ms': 1e3 * float(np.median(latency)),
            'p90_ms': 1e3 * float(np.percentile(latency, 90)),
            'p99_ms': 1e3 * float(np.percentile(latency, 99)),
            'max_ms': 1e3 * float(np.max(latency)),
            'median_solve_ms': 1e3 * float(np.median(solve)),
            # medians over the updates whose newest demonstration is the measured one
            **{f'median_{name}_ms': 1e3 * float(np.median(values)) if values.size else None
               for name, values in parts.items()}}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--demos', type=int, default=30)
    parser.add_argument('--period', type=float, default=0.3)
    parser.add_argument('--json', default='benchmarks/results_latency.json')
    parser.add_argument('--executor', choices=tuple(EXECUTORS), default='single',
                        help=EXECUTOR_HELP)
    args = parser.parse_args(argv)
    domains = itertools.count(int(os.environ.get('ROS_DOMAIN_ID', '42')))
    results = []
    with tempfile.TemporaryDirectory() as folder:
        arm_file = Path(folder) / 'arm7.yaml'
        arm_file.write_text(yaml.safe_dump(ARM7_TASK_DICT))
        for task_name, matching in CASES:
            task_file = '' if task_name == 'builtin' else str(arm_file)
            row = measure(task_name, matching, args.demos, args.period, next(domains),
                          task_file, args.executor)
            results.append(row)
            print(f'{task_name:8s} {matching:9s}: demonstration -> update median '
                  f"{row['median_ms']:.1f} ms, p90 {row['p90_ms']:.1f}, p99 "
                  f"{row['p99_ms']:.1f}, max {row['max_ms']:.1f} ms (median solve "
                  f"{row['median_solve_ms']:.1f} ms; {row['updates']} updates for "
                  f"{row['demonstrations']} demonstrations); medians: to the node "
                  f"{format_ms(row['median_arrival_ms'])} ms, wait "
                  f"{format_ms(row['median_wait_ms'])}, "
                  f"statistics {format_ms(row['median_statistics_ms'])}, after the solve "
                  f"{format_ms(row['median_after_ms'])}", flush=True)
    Path(args.json).write_text(json.dumps({'online': results, 'executor': args.executor},
                                          indent=1), encoding='utf-8')
    print(f'wrote {args.json}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
