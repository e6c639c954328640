"""The standard main() of every dcsteer node, and what a node may ask of the process it runs in.

A composable node (every node of the steering graph) is a class whose
``__init__(**node_options)`` passes the options to rclpy's Node and that
does all its work in callbacks: it never blocks the executor, so it runs
alone (:func:`run`) or beside others on one executor
(:mod:`dcsteer_bringup.container`). A node that ends on its own (the plant at
the end of its run) says so with :func:`end_node`; its host then stops
spinning it.
"""

from __future__ import annotations

import faulthandler
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from typing import Any, TypeVar
from weakref import WeakKeyDictionary

import rclpy
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from dcsteer_common.graph import GRAPH_PREFIX
from dcsteer_common.limits import LIMITS_PREFIX
from dcsteer_common.parameters import refuse_undeclared
from dcsteer_common.spec import REFUSED_EXIT_CODE, STACKS_SIGNAL, ParameterError

N = TypeVar("N", bound=Node)

#: Executors a node can spin with; ``events`` (rclpy's C++ EventsExecutor) takes a raw message
#: at about a sixth of the single-threaded executor's CPU (README, Performance).
EXECUTORS = ("events", "single")
#: Wall time a node that ends on its own (the plant at the end of its run) waits, in all, for its
#: readers to acknowledge what it published: longer than Fast DDS's 3 s heartbeat, which asks for repairs.
ACKNOWLEDGE_WAIT_S = 5.0
#: The same after SIGINT or SIGTERM, counted from the signal: well inside the 5 s the launcher gives a
#: stopped node before SIGKILL (dcsteer_bringup.launcher.STOP_GRACE_S).
STOPPED_ACKNOWLEDGE_WAIT_S = 2.0

#: What a node raises when its parameters are wrong: ours (the range and unit in the message), and rclpy's
#: for a value outside a descriptor's range or of the wrong type. The node is refused, not crashed.
REFUSALS = (ParameterError, ParameterException)


class _StopSignal:
    """SIGINT or SIGTERM once: loops see :func:`running` turn false; twice: KeyboardInterrupt."""

    def __init__(self) -> None:
        self.event = threading.Event()
        self.time_s = 0.0

    def install(self) -> None:
        self.event.clear()
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, self._handle)
        # A process that does not stop in time shows where it is before it is killed (the launcher asks).
        faulthandler.register(STACKS_SIGNAL, all_threads=True)

    def _handle(self, *_: object) -> None:
        if self.event.is_set():
            raise KeyboardInterrupt
        self.time_s = time.monotonic()
        self.event.set()


_stop = _StopSignal()
#: The exit code of each node that ended on its own (end_node), until its host destroys it.
_ended: WeakKeyDictionary[Node, int] = WeakKeyDictionary()


def end_node(node: Node, code: int = 0) -> None:
    """Say that ``node`` has ended on its own with exit code ``code`` (0: done; else a failure)."""
    _ended.setdefault(node, code)


def exit_code(node: Node) -> int | None:
    """The code ``node`` ended with (:func:`end_node`), None while it runs."""
    return _ended.get(node)


def stop_signalled() -> bool:
    """True once SIGINT or SIGTERM came."""
    return _stop.event.is_set()


def install_stop_signal() -> None:
    """Handle SIGINT and SIGTERM as :func:`run` does (once: stop; twice: KeyboardInterrupt)."""
    _stop.install()


def make_executor(node: Node, kind: str | None = None) -> Executor:
    """The executor of a node: ``kind``, else DCSTEER_EXECUTOR=events (default) or single."""
    kind = kind or os.environ.get("DCSTEER_EXECUTOR", "events")
    if kind not in EXECUTORS:
        raise ParameterError(f"DCSTEER_EXECUTOR={kind!r} is not one of {', '.join(EXECUTORS)}")
    executor = (EventsExecutor if kind == "events" else SingleThreadedExecutor)(context=node.context)
    executor.add_node(node)
    return executor


def running(node: Node) -> bool:
    """True until SIGINT or SIGTERM came (see :func:`run`), the node ended or its context shut down."""
    return not _stop.event.is_set() and node not in _ended and rclpy.ok(context=node.context)


def wait_unless_stopped(timeout_s: float) -> bool:
    """Sleep ``timeout_s`` unless SIGINT or SIGTERM comes first; True if it came."""
    return _stop.event.wait(timeout_s)


def spin(node: Node, executor_kind: str | None = None) -> None:
    """Spin ``node`` while it is :func:`running`."""
    executor = make_executor(node, executor_kind)
    while running(node):
        executor.spin_once(timeout_sec=0.1)


def wait_for_acknowledgements(node: Node, deadline_s: float) -> list[str]:
    """Wait until every reliable reader has every sample ``node`` published, until ``deadline_s``
    (``time.monotonic()``) at the latest for all publishers together; the topics that were not.

    A sample lost on its way (the full shared-memory queue of a busy
    recorder) is resent from the writer's history when the reader asks for
    it; a writer that is gone cannot resend it, so a node waits before it goes.
    """
    if not rclpy.ok(context=node.context):
        return []
    unacknowledged = []
    for publisher in list(node.publishers):
        remaining_s = max(0.0, deadline_s - time.monotonic())
        if not publisher.wait_for_all_acked(Duration(nanoseconds=round(remaining_s * 1e9))):
            unacknowledged.append(publisher.topic_name)
    return unacknowledged


def acknowledgement_deadline_s() -> float:
    """Till when a node that is ending waits for acknowledgements (after a signal: counted from it)."""
    if _stop.event.is_set():
        return _stop.time_s + STOPPED_ACKNOWLEDGE_WAIT_S
    return time.monotonic() + ACKNOWLEDGE_WAIT_S


def run(node_factory: Callable[[], N], args: list[str] | None = None,
        body: Callable[[N], Any] | None = None, executor_kind: str | None = None) -> int:
    """Init rclpy, build the node, spin it (or run ``body(node)``) until it stops.

    ``executor_kind`` forces an executor, else a node's own ``executor_kind``
    attribute does: the EventsExecutor cannot deliver a message's info
    (sequence number, source timestamp), so a node that needs it asks for
    ``single``. The first SIGINT or SIGTERM ends :func:`running` (every
    loop of a node checks it, and waits through :func:`wait_unless_stopped`),
    a second one raises KeyboardInterrupt; rclpy's own handlers, which would
    shut the context down at once, are not installed. Before the node is
    destroyed it waits for its readers' acknowledgements
    (:func:`wait_for_acknowledgements`; 5 s in all when it ended on its own,
    until 2 s after the signal when it was stopped).

    A refused parameter while the node is built (REFUSALS), or a parameter file value the
    node has no parameter for, ends the process with code 2 and the message
    on stderr, so that a launcher shows what was refused.
    Returns the process exit code.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    _stop.install()
    node: N | None = None
    try:
        node = node_factory()
        refuse_undeclared(node, (GRAPH_PREFIX, LIMITS_PREFIX))
        if body is None:
            spin(node, executor_kind or getattr(node, "executor_kind", None))
        else:
            body(node)
    except REFUSALS as exc:
        print(f"[{getattr(node_factory, '__name__', 'node')}] refused to start: {exc}", file=sys.stderr, flush=True)
        return REFUSED_EXIT_CODE
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        code = exit_code(node) if node is not None else None
        if node is not None:
            unacknowledged = wait_for_acknowledgements(node, acknowledgement_deadline_s())
            if unacknowledged:
                print(f"[{node.get_name()}] not acknowledged by every reader as it ended: "
                      f"{', '.join(unacknowledged)}", file=sys.stderr, flush=True)
            node.destroy_node()
        rclpy.try_shutdown()
    return code or 0
