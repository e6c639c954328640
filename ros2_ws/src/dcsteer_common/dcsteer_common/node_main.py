"""The standard main() of every dcsteer node."""

from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from dcsteer_common.spec import ParameterError


def run(node_factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Init rclpy, build the node, spin it until shutdown; return the exit code.

    A ParameterError while the node is built ends the process with code 2
    and the message on stderr, so that a launcher shows what was refused.
    """
    rclpy.init(args=args)
    node: Node | None = None
    try:
        node = node_factory()
        rclpy.spin(node)
    except ParameterError as exc:
        print(f"[{getattr(node_factory, '__name__', 'node')}] refused to start: {exc}", file=sys.stderr, flush=True)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
