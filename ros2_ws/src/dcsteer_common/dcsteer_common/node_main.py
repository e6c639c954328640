"""The standard main() of every dcsteer node."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from typing import Any, TypeVar

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from dcsteer_common.graph import GRAPH_PREFIX
from dcsteer_common.limits import LIMITS_PREFIX
from dcsteer_common.parameters import refuse_undeclared
from dcsteer_common.spec import ParameterError

N = TypeVar("N", bound=Node)

#: Executors a node can spin with; ``events`` (rclpy's C++ EventsExecutor) takes a raw message
#: at about a sixth of the single-threaded executor's CPU (README, Performance).
EXECUTORS = ("events", "single")


def make_executor(node: Node, kind: str | None = None) -> Executor:
    """The executor of a node: ``kind``, else DCSTEER_EXECUTOR=events (default) or single."""
    kind = kind or os.environ.get("DCSTEER_EXECUTOR", "events")
    if kind not in EXECUTORS:
        raise ParameterError(f"DCSTEER_EXECUTOR={kind!r} is not one of {', '.join(EXECUTORS)}")
    executor = (EventsExecutor if kind == "events" else SingleThreadedExecutor)(context=node.context)
    executor.add_node(node)
    return executor


def spin(node: Node, executor_kind: str | None = None) -> None:
    """Spin ``node`` until its context shuts down."""
    executor = make_executor(node, executor_kind)
    while rclpy.ok(context=node.context):
        executor.spin_once(timeout_sec=0.1)


def run(node_factory: Callable[[], N], args: list[str] | None = None,
        body: Callable[[N], Any] | None = None, executor_kind: str | None = None,
        rclpy_signal_handlers: bool = True) -> int:
    """Init rclpy, build the node, spin it (or run ``body(node)``) until shutdown.

    ``executor_kind`` forces an executor, else a node's own ``executor_kind``
    attribute does: the EventsExecutor cannot deliver a message's info
    (sequence number, source timestamp), so a node that needs it asks for
    ``single``. With ``rclpy_signal_handlers`` false, SIGINT and SIGTERM do
    not shut rclpy down: ``body`` handles them (the recorder drains first).

    A ParameterError while the node is built, or a parameter file value the
    node has no parameter for, ends the process with code 2 and the message
    on stderr, so that a launcher shows what was refused.
    Returns the process exit code.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.ALL if rclpy_signal_handlers
               else SignalHandlerOptions.NO)
    node: N | None = None
    try:
        node = node_factory()
        refuse_undeclared(node, (GRAPH_PREFIX, LIMITS_PREFIX))
        if body is None:
            spin(node, executor_kind or getattr(node, "executor_kind", None))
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
