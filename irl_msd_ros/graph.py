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
A graph of nodes in one process: a private context, one executor, a spinning thread.

``irl-msd demo``, the in-process tests and the benchmarks all run their nodes through
:class:`InProcessGraph`.  Its context lives in a DDS domain of its own with discovery
confined to loopback (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` is asserted before the
context starts).  An exception raised by a callback stops the spin and is re-raised by
:meth:`InProcessGraph.check` (and by :meth:`close`) with its traceback, so a crashing
callback fails fast instead of showing up as a timeout.

The graph spins its nodes on one ``SingleThreadedExecutor``, the executor every node's
``main()`` spins on (:func:`irl_msd_ros.nodes.run`), so what the tests and benchmarks
measure is the product's configuration.  It used to be a ``MultiThreadedExecutor`` with
4 threads, which in rclpy 7.1 re-submits a ready callback to its pool on every
``spin_once`` until the pool has taken it (ros2/rclpy#1452), a loop that holds the
interpreter lock the DDS listener and the solver thread need.  With it a demonstration
took 12-87 ms (medians) from its publish to the inference node's buffer and the p99 of
the latency reached 0.2-1.6 s; with the single-threaded one, 1.1-2.0 ms and within 1.8x
the median (``benchmarks/bench_latency.py`` and its ``--executor multi``, alternating
runs; the README's benchmarks).  No node blocks in a callback (the inference node solves on a
thread of its own, the player plays on one), so one thread serves every node.

Shutdown order (rclpy's executor does not wait for in-flight callbacks before it tears
down its guard conditions): detach the nodes from the executor, join the spinning thread
(the one that runs every callback), drain the pool of a multi-threaded executor if one
was asked for, shut the executor down, then destroy the nodes and shut the context down.
A callback run after the shutdown (which destroys the executor's guard condition) or
after its node is destroyed fails with "cannot use Destroyable".
"""

import os
import threading
import time


def assert_loopback_only() -> None:
    """Raise unless DDS discovery is confined to loopback and a domain id is set."""
    if os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') != 'LOCALHOST':
        raise RuntimeError('ROS_AUTOMATIC_DISCOVERY_RANGE must be LOCALHOST before a ROS 2 '
                           'context starts (network rule of this project)')
    if not os.environ.get('ROS_DOMAIN_ID', '').isdigit():
        raise RuntimeError('ROS_DOMAIN_ID must be set to a number')


def _single_threaded(context):
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor(context=context)


def _multi_threaded(context):
    from rclpy.executors import MultiThreadedExecutor
    return MultiThreadedExecutor(num_threads=4, context=context)


EXECUTORS = {'single': _single_threaded, 'multi': _multi_threaded}
"""The executors a graph can spin on, by name, each built from the graph's context."""
EXECUTOR_HELP = ("the graph's executor: single = the nodes' own (rclpy.spin's); multi = a "
                 '4-thread MultiThreadedExecutor, which the benchmarks used before '
                 '2026-12-24, to measure what it costs')
"""What a benchmark's ``--executor`` option says (the choices are :data:`EXECUTORS`)."""


class GraphError(RuntimeError):
    """A callback of a node in the graph raised; the original is the ``__cause__``."""


class InProcessGraph:
    """
    Nodes in a private context, spun by one executor on a background thread.

    :param domain_id: the DDS domain of the context.
    :param executor: a key of :data:`EXECUTORS`: ``'single'``, the nodes' own, or
        ``'multi'``, to measure what it costs (``benchmarks/bench_latency.py`` and
        ``benchmarks/soak.py``, ``--executor multi``).
    :raises ValueError: for another executor name (before any context exists).
    """

    def __init__(self, domain_id: int, *, executor: str = 'single'):
        if executor not in EXECUTORS:
            raise ValueError(f'executor must be one of {", ".join(EXECUTORS)}, not '
                             f'{executor!r}')
        assert_loopback_only()
        import rclpy
        from rclpy.context import Context
        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.executor = EXECUTORS[executor](self.context)
        self.nodes = []
        self._error: BaseException | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._spin, daemon=True,
                                        name=f'graph-{domain_id}')
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException
        try:
            while self.context.ok() and not self._closed:
                self.executor.spin_once(timeout_sec=0.1)
        except ExternalShutdownException:
            pass
        except BaseException as error:  # noqa: B902 - handed to the test thread
            if not self._closed:
                self._error = error

    def add(self, cls, *, namespace: str = '', **parameters):
        """Construct ``cls`` in this context with parameter overrides and spin it."""
        from rclpy.parameter import Parameter
        overrides = [Parameter(k, value=v) for k, v in parameters.items()]
        kwargs = {'context': self.context, 'parameter_overrides': overrides}
        if namespace:
            kwargs['namespace'] = namespace
        node = cls(**kwargs)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def probe(self, name: str):
        """Return a plain node for publishing and subscribing in tests and benchmarks."""
        node = self._rclpy.create_node(name, context=self.context)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def remove(self, node) -> None:
        """Stop spinning ``node`` and destroy it."""
        self.executor.remove_node(node)
        self.nodes.remove(node)
        node.destroy_node()

    def check(self) -> None:
        """Re-raise the first exception a callback raised (as :class:`GraphError`)."""
        if self._error is not None:
            raise GraphError(f'a callback raised {type(self._error).__name__}: '
                             f'{self._error}') from self._error

    def wait(self, condition, timeout: float, what: str = 'the condition') -> None:
        """
        Wait until ``condition()`` is true; check for callback errors while waiting.

        :raises TimeoutError: naming ``what``.
        """
        deadline = time.monotonic() + timeout
        while not condition():
            self.check()
            if time.monotonic() > deadline:
                raise TimeoutError(f'timed out after {timeout} s waiting for {what}')
            time.sleep(0.01)
        self.check()

    def close(self) -> None:
        """Shut down in the order of the module docstring; re-raise a callback error."""
        if self._closed:
            return
        self._closed = True
        for node in list(self.nodes):
            self.executor.remove_node(node)
        self._thread.join(timeout=10)
        # a MultiThreadedExecutor leaves callbacks queued in its pool (rclpy's private
        # attribute; a SingleThreadedExecutor has none): they run while all they use exists
        pool = getattr(self.executor, '_executor', None)
        if pool is not None:
            pool.shutdown(wait=True)
        self.executor.shutdown(timeout_sec=10)
        for node in self.nodes:
            node.destroy_node()
        self.nodes.clear()
        self.context.try_shutdown()
        self.check()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
