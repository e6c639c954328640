"""The standard main() of every dcsteer node."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any, TypeVar

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from dcsteer_common.spec import ParameterError

N = TypeVar("N", bound=Node)


def run(node_factory: Callable[[], N], args: list[str] | None = None,
        body: Callable[[N], Any] | None = None) -> int:
    """Init rclpy, build the node, spin it (or run ``body(node)``) until shutdown.

    A ParameterError while the node is built ends the process with code 2
    and the message on stderr, so that a launcher shows what was refused.
    Returns the process exit code.
    """
    rclpy.init(args=args)
    node: N | None = None
    try:
        node = node_factory()
        if body is None:
            rclpy.spin(node)
        else:
            body(node)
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
