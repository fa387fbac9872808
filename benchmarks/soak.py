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
Soak: stream many demonstrations into a live inference node and watch memory and latency.

``make soak`` (10,000 demonstrations at 20 Hz, ``max_demos`` 200: about 9 minutes).  The
node runs in-process (:class:`~irl_msd_ros.graph.InProcessGraph`), in its own DDS domain
on loopback; a probe publishes the demonstrations over DDS.

Per window of demonstrations it reports the latency from a demonstration's publish to the
first update whose statistics include it (the node's ``updates`` log: p50, p99, max), the
number of solves and their time inside the node (p50, and the slowest one's wall-clock
and CPU time: a solve that waited shows a CPU time far below its wall-clock time, and
of that wait, the CPU time the host withheld (steal) and the time the solver thread was
runnable but had no CPU (run queue), from :class:`SchedulingSampler`), the host's steal
over the window, the full garbage collections and their longest pause (every thread
stops for one), the longest ``publish`` call of the probe, the resident set size and
the demonstrations the node holds.  The demonstrations are sampled before the clock
starts: the probe shares the node's interpreter lock, and sampling them on the way
stalled the solver.  ``--executor multi`` spins the graph on the 4-thread
``MultiThreadedExecutor`` it used before (``irl_msd_ros/graph.py``): the tail of seconds
that the soaks before measured, read then as the host's wake-up latency, was that
executor's (README, reliability).  ``--keep-cpus-awake`` runs a lowest-priority busy
process per CPU meanwhile (:func:`keep_cpus_awake`), a diagnostic of the host's wake-up
latency.
Like the node's ``main()``, the soak exempts what is alive after start-up from the
garbage collector (``settle_garbage_collector``, which says how many objects);
``--keep-gc`` leaves the collector as Python starts it, to measure what that costs, and
``--switch-interval`` sets the interpreter's thread switch interval
(:func:`sys.setswitchinterval`).  ``benchmarks/scheduling_delay.py``, run beside it in
another process, tells whether the host delays a sleeping process's wake-ups meanwhile
(it did not see the idle-CPU wake-up latency that ``--keep-cpus-awake`` shows).  At the end
it checks that the node's last reward equals an offline solve over the last ``max_demos``
demonstrations (the ring buffer's add/remove statistics have not drifted), and that memory
after the first window stays within a bound. Exit status 1 if either check fails.
"""

import argparse
from collections import deque
import gc
import json
import os
import subprocess
import sys
import threading
import time

from irl_msd_ros.conversions import demonstration_to_msg
from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.inference import solve, targets_from_states
from irl_msd_ros.core.task import DEFAULT_TASK
from irl_msd_ros.graph import EXECUTOR_HELP, EXECUTORS, InProcessGraph
from irl_msd_ros.nodes import settle_garbage_collector
from irl_msd_ros.nodes.inference import InferenceNode
from irl_msd_ros.qos import demonstrations_publisher
import numpy as np
from procfs import host_steal_ns, resident_mib, thread_schedstat_ns
from trajectory_msgs.msg import JointTrajectory


class SchedulingSampler(threading.Thread):
    """
    Every ``period`` seconds: the host's steal counter and a thread's schedstat.

    Tells, for a solve that took far more wall-clock time than CPU time, how much of the
    difference the host withheld (steal), how much the thread waited for a CPU of this
    machine (run queue), and leaves the rest: waits inside the process (the interpreter
    lock, locks).  The sampler itself takes the interpreter lock for a few microseconds
    per sample.
    """

    def __init__(self, native_id: int, period: float = 0.005):
        super().__init__(daemon=True, name='soak-scheduling-sampler')
        self.watched, self.period = native_id, period
        # (perf_counter, steal, waiting) in ns; trimmed by forget_before, so that the
        # soak's memory check measures the node, not these samples (about 150 bytes
        # each, 200 per second)
        self.samples = deque()
        self._stopping = threading.Event()

    def run(self):
        while not self._stopping.wait(self.period):
            self.samples.append((time.perf_counter(), host_steal_ns(),
                                 thread_schedstat_ns(self.watched)[1]))

    def stop(self):
        self._stopping.set()
        self.join()

    def forget_before(self, cutoff: float) -> None:
        """Drop the samples no ``between`` from ``cutoff`` on needs (it reads one before)."""
        samples = self.samples
        while len(samples) > 1 and samples[1][0] < cutoff:
            samples.popleft()     # the sampler thread only appends on the other end

    def between(self, start: float, end: float) -> tuple[float, float]:
        """``(steal, run-queue wait)`` in ms over ``[start, end]`` (perf_counter seconds)."""
        samples = list(self.samples)   # one snapshot: the sampler thread appends
        first = next((i for i, sample in enumerate(samples) if sample[0] >= start),
                     len(samples))
        window = [sample for sample in samples[max(first - 1, 0):] if sample[0] <= end]
        if len(window) < 2 or window[0][1] < 0:
            return float('nan'), float('nan')
        return ((window[-1][1] - window[0][1]) / 1e6, (window[-1][2] - window[0][2]) / 1e6)


SAMPLES_KEPT_S = 60.0
"""Seconds of scheduling samples kept for solves not collected yet (one takes ms)."""
KEEP_AWAKE = ('import os\nos.nice(19)\nparent = os.getppid()\n'
              'while os.getppid() == parent:\n    for _ in range(100000):\n        pass\n')
"""A busy loop at the lowest priority: it runs only when a CPU would otherwise be idle,
and ends with the soak's process, however that ends."""


def keep_cpus_awake() -> list:
    """
    Start one lowest-priority busy process per CPU, so that no CPU of the machine idles.

    A diagnostic, not a setting: on a virtual machine a CPU that idles is halted, and a
    thread woken on it waits until the host runs that CPU again.  A tail that shrinks
    with the CPUs kept busy depends on that wake-up latency; it need not be caused by it
    alone (the multi-threaded executor's tail shrank with it too).  Returns the
    processes (terminate them when done).
    """
    return [subprocess.Popen([sys.executable, '-c', KEEP_AWAKE])
            for _ in range(os.cpu_count() or 1)]


def demonstration_batches(total: int, batch: int, seed: int):
    """Expert demonstrations in batches (seeded per batch), without holding all of them."""
    expert = make_expert(DEFAULT_TASK)
    for start in range(0, total, batch):
        yield sample_demonstrations(expert, min(batch, total - start), seed=seed + start)


class CollectionPauses:
    """Durations (s) of the full (oldest-generation) garbage collections, from ``gc.callbacks``."""

    def __init__(self):
        self.pauses = []
        self._started = None

    def __call__(self, phase, info):
        if info['generation'] != 2:
            return
        if phase == 'start':
            self._started = time.perf_counter()
        elif self._started is not None:
            self.pauses.append(time.perf_counter() - self._started)
            self._started = None

    def take(self) -> list:
        """Return the pauses since the last call and forget them."""
        taken, self.pauses = self.pauses, []
        return taken


def first_answers(sent_count: int, first: int, answered) -> list:
    """
    When each of ``sent_count`` demonstrations from number ``first`` on was first answered.

    ``answered`` holds ``(time, received)`` in update order, ``received`` not decreasing,
    so one pass serves the whole window (it runs in the process it measures).
    Returns the answering update's publish time, or None, per demonstration.
    """
    hits, position = [], 0
    for offset in range(sent_count):
        needed = first + offset + 1
        while position < len(answered) and answered[position][1] < needed:
            position += 1
        hits.append(answered[position][0] if position < len(answered) else None)
    return hits


def soak(total: int, rate_hz: float, max_demos: int, window: int, seed: int,
         domain: int, keep_gc: bool = False, executor: str = 'single') -> dict:
    graph = InProcessGraph(domain, executor=executor)
    node = graph.add(InferenceNode, max_demos=max_demos)
    frozen = 0
    if not keep_gc:
        frozen = settle_garbage_collector()   # as the node's main() does once constructed
        print(f'garbage collector: {frozen} start-up objects exempt', flush=True)
    collections = CollectionPauses()
    gc.callbacks.append(collections)
    solver = next(thread for thread in threading.enumerate()
                  if thread.name == f'{node.get_name()}-solver')
    sampler = SchedulingSampler(solver.native_id)
    sampler.start()
    probe = graph.probe('soak_probe')
    publisher = probe.create_publisher(JointTrajectory, 'demonstrations',
                                       demonstrations_publisher(1000))
    # (publish time, demonstrations received behind the update), from the node's public
    # update log, consumed per window
    arrivals = deque()
    # (received, wall, CPU seconds, published at) of the updates not summarised yet
    solve_times = deque()
    publish_seconds = []    # the probe's publish calls of the current window
    seen = [0]   # number of the newest update already copied

    def collect():
        # called on every publish: walk back only over the updates not seen yet
        new = []
        for update in reversed(node.updates):
            if update.number <= seen[0]:
                break
            new.append(update)
        if new:
            arrivals.extend((u.published_at, u.received) for u in reversed(new))
            solve_times.extend((u.received, u.solve_seconds, u.solve_cpu_seconds,
                                u.published_at) for u in reversed(new))
            seen[0] = new[0].number
    graph.wait(lambda: publisher.get_subscription_count() > 0, 30, 'matching')

    period = 1.0 / rate_hz if rate_hz > 0 else 0.0
    sent = []             # publish times of the current, not yet fully answered window(s)
    first_unanswered = 0  # index (global) of sent[0]
    recent = deque(maxlen=max_demos)   # the demonstrations the node should hold at the end
    windows, index, started = [], 0, time.perf_counter()

    def close_windows(final=False):
        """Summarise every window whose demonstrations all have an answer."""
        nonlocal first_unanswered
        collect()
        while len(sent) >= window or (final and sent):
            size = min(window, len(sent))
            last = first_unanswered + size   # received count that answers the window's last
            answered = [(t, n) for t, n in arrivals if n >= first_unanswered + 1]
            if not final and (not answered or answered[-1][1] < last):
                return
            hits = first_answers(size, first_unanswered, answered)
            latency = [hit - sent[k] for k, hit in enumerate(hits) if hit is not None]
            latency = 1e3 * np.array(latency) if latency else np.array([np.nan])
            solves = [(wall, cpu) for n, wall, cpu, _ in solve_times if n <= last]
            solve_ms = 1e3 * np.array(solves) if solves else np.full((1, 2), np.nan)
            slowest = int(np.argmax(solve_ms[:, 0])) if solves else 0
            # the slowest solve ended shortly before its update was published
            ends = [(at - wall, at) for n, wall, _, at in solve_times if n <= last]
            stolen_ms, queued_ms = sampler.between(*ends[slowest]) if ends else (
                float('nan'), float('nan'))
            window_start = ends[0][0] if ends else started
            window_steal_ms = sampler.between(window_start, time.perf_counter())[0]
            while solve_times and solve_times[0][0] <= last:
                solve_times.popleft()
            pauses = 1e3 * np.array(collections.take() or [0.0])
            publish_max_ms = 1e3 * max(publish_seconds[:size], default=float('nan'))
            del publish_seconds[:size]
            windows.append({
                'demonstrations': [first_unanswered + 1, last],
                'answered': int(np.isfinite(latency).sum()),
                'p50_ms': float(np.percentile(latency, 50)),
                'p99_ms': float(np.percentile(latency, 99)),
                'max_ms': float(np.max(latency)),
                'solves': sum(1 for _, n in answered if n <= last),
                'solve_p50_ms': float(np.median(solve_ms[:, 0])),
                'solve_max_ms': float(solve_ms[slowest, 0]),
                'solve_max_cpu_ms': float(solve_ms[slowest, 1]),
                'solve_max_steal_ms': stolen_ms,
                'solve_max_run_queue_ms': queued_ms,
                'host_steal_ms': window_steal_ms,
                'full_collections': int(np.count_nonzero(pauses)),
                'collection_max_ms': float(pauses.max()),
                'publish_max_ms': publish_max_ms,
                'rss_mib': resident_mib(),
                'buffer': node.latest.demonstrations if node.latest else 0,
                'elapsed_s': time.perf_counter() - started})
            row = windows[-1]
            print(f"  {row['demonstrations'][0]:6d}-{row['demonstrations'][1]:6d}: "
                  f"p50 {row['p50_ms']:6.1f} ms  p99 {row['p99_ms']:6.1f} ms  max "
                  f"{row['max_ms']:6.1f} ms  solves {row['solves']:4d} (p50 "
                  f"{row['solve_p50_ms']:5.1f}, max {row['solve_max_ms']:6.1f} ms with "
                  f"{row['solve_max_cpu_ms']:5.1f} ms CPU, {row['solve_max_steal_ms']:5.1f} ms "
                  f"stolen, {row['solve_max_run_queue_ms']:5.1f} ms run queue)  host steal "
                  f"{row['host_steal_ms']:6.1f} ms  full GCs "
                  f"{row['full_collections']} (max {row['collection_max_ms']:5.1f} ms)  "
                  f"publish max {row['publish_max_ms']:5.1f} ms  RSS "
                  f"{row['rss_mib']:6.1f} MiB  buffer {row['buffer']}", flush=True)
            # drop what the next windows cannot need: their solves start after the
            # ones still listed (or, not collected yet, less than a minute ago)
            while arrivals and arrivals[0][1] < last:
                arrivals.popleft()
            sampler.forget_before(min([at - wall for _, wall, _, at in solve_times] +
                                      [time.perf_counter() - SAMPLES_KEPT_S]))
            del sent[:size]
            first_unanswered = last

    # sampled before the clock starts: sampling a batch in the loop held the interpreter
    # lock for 150-250 ms, which the node's solver (same process) waited for, and that
    # wait was the soak's latency tail, not the node's
    batches = list(demonstration_batches(total, 500, seed))
    next_time = time.perf_counter()
    for batch in batches:
        for s, a in zip(batch.states, batch.actions):
            message = demonstration_to_msg(s, a, DEFAULT_TASK.dt, index)
            recent.append(s)
            delay = next_time - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            next_time += period
            sent.append(time.perf_counter())
            publisher.publish(message)
            publish_seconds.append(time.perf_counter() - sent[-1])
            index += 1
            close_windows()
    last = node.wait_for_update(received=total, timeout=120)
    close_windows(final=True)
    sampler.stop()
    config = node.config
    gc.callbacks.remove(collections)
    graph.close()
    offline = solve(DEFAULT_TASK, targets_from_states(np.stack(recent), config), config)
    online = last.result
    scale = np.abs(offline.state_linear).max()
    difference = float(np.abs(online.state_linear - offline.state_linear).max() / scale)
    summary = {'received': node.received, 'rejected': node.rejected, 'solves': last.number,
               'last_solved_received': last.received,
               'relative_difference_to_offline': difference}
    return {'demonstrations': total, 'rate_hz': rate_hz, 'max_demos': max_demos,
            'window': window, 'garbage_collector': 'as started' if keep_gc else 'settled',
            'frozen_objects': frozen, 'switch_interval_s': sys.getswitchinterval(),
            'windows': windows, 'summary': summary}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--demos', type=int, default=10000)
    parser.add_argument('--rate', type=float, default=20.0, help='demonstrations per second')
    parser.add_argument('--max-demos', type=int, default=200)
    parser.add_argument('--window', type=int, default=1000)
    parser.add_argument('--seed', type=int, default=100)
    parser.add_argument('--rss-growth-mib', type=float, default=50.0,
                        help='allowed RSS growth after the first window')
    parser.add_argument('--keep-gc', action='store_true',
                        help="leave the garbage collector as Python starts it (the node's "
                             'main() exempts the start-up objects)')
    parser.add_argument('--switch-interval', type=float, default=None,
                        help="the interpreter's thread switch interval in seconds "
                             "(default: Python's, 0.005)")
    parser.add_argument('--keep-cpus-awake', action='store_true',
                        help='run a lowest-priority busy process per CPU meanwhile (a '
                             "diagnostic of the host's wake-up latency, not a setting)")
    parser.add_argument('--executor', choices=tuple(EXECUTORS), default='single',
                        help=EXECUTOR_HELP)
    parser.add_argument('--json', default='benchmarks/results_soak.json')
    args = parser.parse_args(argv)
    if args.switch_interval is not None:
        sys.setswitchinterval(args.switch_interval)
    domain = int(os.environ.get('ROS_DOMAIN_ID', '42'))
    print(f'soak: {args.demos} demonstrations at {args.rate} Hz into an inference node '
          f'with max_demos {args.max_demos}')
    spinners = keep_cpus_awake() if args.keep_cpus_awake else []
    try:
        result = soak(args.demos, args.rate, args.max_demos, args.window, args.seed, domain,
                      args.keep_gc, args.executor)
    finally:
        for spinner in spinners:
            spinner.terminate()
            spinner.wait()
    result['cpus_kept_awake'] = bool(spinners)
    result['executor'] = args.executor
    windows, summary = result['windows'], result['summary']
    growth = windows[-1]['rss_mib'] - windows[0]['rss_mib']
    result['rss_growth_after_first_window_mib'] = growth
    checks = {
        'every demonstration received': summary['received'] == args.demos,
        'every demonstration answered': sum(w['answered'] for w in windows) == args.demos,
        'buffer bounded by max_demos': all(w['buffer'] <= args.max_demos for w in windows),
        f'RSS growth after the first window <= {args.rss_growth_mib} MiB':
            growth <= args.rss_growth_mib,
        'last reward equals the offline solve (rel. 1e-5)':
            summary['relative_difference_to_offline'] <= 1e-5}
    result['checks'] = checks
    print(f"{summary['received']} received, {summary['solves']} solves; RSS growth after the "
          f'first window {growth:+.1f} MiB; last reward vs offline solve over the last '
          f"{args.max_demos}: relative difference {summary['relative_difference_to_offline']:.1e}")
    for name, ok in checks.items():
        print(f"  {'ok  ' if ok else 'FAIL'} {name}")
    with open(args.json, 'w', encoding='utf-8') as stream:
        json.dump(result, stream, indent=1)
    print(f'wrote {args.json}')
    return 0 if all(checks.values()) else 1


if __name__ == '__main__':
    raise SystemExit(main())
