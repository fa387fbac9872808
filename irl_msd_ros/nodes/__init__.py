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
"""The ROS 2 nodes of irl_msd_ros: thin adapters between topics and the core."""

from rcl_interfaces.msg import ParameterDescriptor


def declare(node, name: str, default, description: str, *, read_only: bool = True):
    """Declare a parameter with its description and return its value."""
    return node.declare_parameter(
        name, default, ParameterDescriptor(description=description,
                                           read_only=read_only)).value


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


def run(name: str, make_node, args=None, *, executor=None, errors=(), spin_node=None) -> None:
    """
    The ``main()`` of every node: init, construct, spin until shutdown, destroy, shut down.

    :param name: printed before a configuration error.
    :param make_node: builds the node (after ``rclpy.init``).
    :param executor: a factory for the executor (called after ``rclpy.init``); default
        the global single-threaded one.
    :param errors: exception types that mean "bad configuration": printed on one line.
    :param spin_node: replaces :func:`spin` (the player stops when it is done).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        if spin_node is not None:
            spin_node(node)
        else:
            spin(node, executor() if executor is not None else None)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except errors as error:
        print(f'{name}: error: {error}')
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
