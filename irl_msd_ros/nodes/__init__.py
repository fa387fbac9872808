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
The ROS 2 nodes of irl_msd_ros: thin adapters between topics and the core.

What every node shares lives here: declaring parameters from
:class:`~irl_msd_ros.core.options.Parameter` tables (description, range and allowed values
in the descriptor, so ``ros2 param describe`` shows them), validating a whole set of
values with the same code at start-up and on ``ros2 param set``, and the ``main()``
skeleton (configuration errors: one line on stderr and exit status 2).
"""

import functools
import gc
import signal
import sys
import time

from irl_msd_ros.core import kernels
from irl_msd_ros.core.options import Parameter
from rcl_interfaces.msg import (
    FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult)

CONFIGURATION_ERROR = 2
"""Exit status of a node whose configuration is invalid."""


class ConfigurationError(ValueError):
    """A node's parameters or files are invalid (printed on one line, exit status 2)."""


def released_on_error(init):
    """
    Decorate a node's ``__init__``: when it raises, destroy the half-built node, then re-raise.

    By the time a node refuses its configuration, ``rclpy.node.Node.__init__`` has made its
    rcl node, parameter services and ``/rosout`` publisher.  A process exits then
    (:func:`run`), but where nodes are built in-process (:mod:`irl_msd_ros.graph`, tests)
    the error's traceback holds the half-built node, and with it those DDS entities and
    its place in the ROS graph, for as long as anyone keeps the error (a log handler, a
    retry loop, a test's ``excinfo``).  The node's own ``destroy_node`` runs (each one
    copes with a partly built node); if even that fails, because ``Node`` itself was never
    finished, the original error is the one raised.
    """
    @functools.wraps(init)
    def wrapper(self, *args, **kwargs):
        try:
            init(self, *args, **kwargs)
        except BaseException:
            try:
                self.destroy_node()
            except Exception:  # noqa: B902 - rclpy never finished the node: nothing to free
                pass
            raise
    return wrapper


def descriptor(parameter: Parameter, *, read_only: bool = False) -> ParameterDescriptor:
    """Return the ROS parameter descriptor of an option: description, range, choices."""
    description = ParameterDescriptor(description=parameter.help_text(), read_only=read_only)
    if parameter.choices:
        description.additional_constraints = 'one of: ' + ', '.join(
            repr(c) for c in parameter.choices)
    if parameter.kind is float and parameter.low is not None and parameter.high is not None:
        description.floating_point_range = [FloatingPointRange(
            from_value=float(parameter.low), to_value=float(parameter.high), step=0.0)]
        if parameter.low_open:
            description.additional_constraints = f'must be {parameter.range_text()}'
    elif parameter.kind is int and parameter.low is not None and parameter.high is not None:
        description.integer_range = [IntegerRange(
            from_value=int(parameter.low), to_value=int(parameter.high), step=1)]
    return description


def declare_all(node, parameters, *, read_only=()) -> dict:
    """
    Declare ``parameters`` on ``node``; return their values by name.

    rclpy checks an override (``-p name:=value``, a parameter file) against the declared
    type and range, as it checks ``ros2 param set``; :func:`checked` and the node's
    set-parameters callback add what a descriptor cannot say (choices, open bounds).

    :raises ConfigurationError: on an override of the wrong type or out of range.
    """
    from rclpy.exceptions import InvalidParameterTypeException, \
        InvalidParameterValueException
    values = {}
    for parameter in parameters:
        try:
            values[parameter.name] = node.declare_parameter(
                parameter.name, parameter.default,
                descriptor(parameter, read_only=parameter.name in read_only)).value
        except InvalidParameterTypeException as error:
            kind = {bool: 'true or false', int: 'an integer', float: 'a floating-point '
                    'number (write 1000.0, not 1000)', str: 'a string'}[parameter.kind]
            raise ConfigurationError(f'{parameter.name}: expected {kind} ({error})') \
                from None
        except InvalidParameterValueException:
            raise ConfigurationError(f'{parameter.name}: must be '
                                     f'{parameter.range_text()}') from None
    return values


def checked(parameters, values: dict) -> dict:
    """
    Check ``values`` against their :class:`Parameter` entries.

    :raises ConfigurationError: naming the first invalid parameter.
    """
    table = {p.name: p for p in parameters}
    try:
        return {name: table[name].coerce(value) if name in table else value
                for name, value in values.items()}
    except ValueError as error:
        raise ConfigurationError(str(error)) from None


def rejection(error: Exception) -> SetParametersResult:
    """Return the answer to a ``set_parameters`` request that changes nothing."""
    return SetParametersResult(successful=False, reason=str(error))


def spin(node, executor=None) -> None:
    """
    Spin ``node`` until shutdown.

    A signal (SIGINT, SIGTERM) shuts the context down from rclpy's handler, possibly while
    the executor is between steps; rclpy then raises ``RCLError`` ("context is not valid")
    instead of ``ExternalShutdownException``.  Either is a clean shutdown here; any error
    while the context is still valid is re-raised.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    try:
        if executor is None:
            rclpy.spin(node)
        else:
            executor.add_node(node)
            executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:  # noqa: B902 - see the docstring
        if node.context.ok():
            raise


def run(name: str, make_node, args=None, *, executor=None, spin_node=None) -> int:
    """
    Run a node's whole life: init, construct, spin until shutdown, destroy, shut down.

    This is the ``main()`` of every node.  Ctrl-C in a terminal sends SIGINT to the whole
    process group, and ``ros2 launch`` forwards another one: the second arrives while the
    node is being destroyed, after rclpy has given SIGINT back to Python, so it is
    ignored during teardown instead of ending it with a ``KeyboardInterrupt`` traceback.

    :param name: printed before a configuration error.
    :param make_node: builds the node (after ``rclpy.init``); raises
        :class:`ConfigurationError` (or ``ValueError``) when its configuration is invalid.
    :param executor: a factory for the executor (called after ``rclpy.init``); default
        the global single-threaded one.
    :param spin_node: replaces :func:`spin` (the player stops when it is done).
    :return: the process exit status: 0, or :data:`CONFIGURATION_ERROR`.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    rclpy.init(args=args)
    node = None
    status = 0
    spinner = None
    try:
        try:
            node = make_node()
        except ValueError as error:
            # a configuration error: one line, no traceback (the node never started)
            print(f'{name}: error: {error}', file=sys.stderr, flush=True)
            return CONFIGURATION_ERROR
        settle_garbage_collector()
        spinner = executor() if executor is not None else None
        if spin_node is not None:
            spin_node(node)
        else:
            spin(node, spinner)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            if spinner is not None:
                if node is not None:
                    spinner.remove_node(node)
                spinner.shutdown(timeout_sec=5)
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
        finally:
            signal.signal(signal.SIGINT, previous)
    return status


def settle_garbage_collector() -> int:
    """
    Exempt what is alive after start-up from Python's cyclic garbage collector.

    The imports of a node (rclpy, numpy, scipy, numba's compiler) leave over a hundred
    thousand objects that every full collection walks, and a full collection stops every
    thread of the process, the solver's included: ``benchmarks/soak.py`` prints how many
    and measures these pauses.  The objects live as long as the process, so
    :func:`gc.freeze` moves them to the permanent generation; what the node allocates
    afterwards is collected as before.  Called once, by :func:`run`, after the node is
    constructed (its kernels compiled).

    :return: the number of objects now exempt.
    """
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


def compile_kernels(node) -> None:
    """
    Compile (or load from numba's cache) the LQG kernels before the node reports ready.

    Otherwise the first update would wait for the compilation (seconds on a cold cache).
    """
    started = time.perf_counter()
    kernels.warm_up()
    elapsed = time.perf_counter() - started
    if elapsed > 0.5:
        node.get_logger().info(f'compiled the LQG kernels in {elapsed:.1f} s (cached for '
                               'the next start)')


def exit_with(status: int) -> None:
    """End a console script with ``status`` (0 returns normally)."""
    if status:
        sys.exit(status)
