"""Several nodes in one OS process on one executor (executable ``container``), as ROS 2's component
containers host components.

Each hosted node is still its own rclpy Node: its own name, namespace,
parameter files, remappings, logger and /diagnostics, built from the same
``--ros-args`` it would get as a process of its own. Only the number of
processes changes. A node kind is composable when its module names its
class in ``NODE_CLASS`` (:func:`node_class`); such a node does all its work
in callbacks.

The launcher writes the process's nodes to a JSON file (``--spec``) and
reads back one JSON line per node that ends (``--status``): ``finished``
(it ended on its own), ``failed`` (it raised, or ended with a non-zero
code; its traceback is in the log), ``refused`` (its parameters), or
``stopped`` (a signal, or a node whose end stops the process). A node's
``on_exit`` applies inside the process: ``stop`` ends the others, and
``continue`` keeps them spinning.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import json
import os
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from types import TracebackType
from typing import Any

#: Options of a process of several nodes (the ``processes:`` section of a launch profile).
PROCESS_OPTIONS = {
    "executor": "events or single: the executor every node of the process spins on (default: events, single "
                "if a node needs it)",
    "intra_process": "true (default): nodes of the process hand each other message objects, written to DDS only "
                     "for readers outside it (dcsteer_common.composition); false: every message through DDS",
    "process_tap": "true (default, with intra_process): what is read outside the process only by nodes that read "
                   "its tap (the recorder, dcsteer nodes) goes to them serialized, in one write per pass of "
                   "in-process delivery, on /_process_tap/PROCESS; false: one DDS "
                   "write per message",
    "gc_freeze": "true: move every object made while the nodes were built out of the collector's reach "
                 "(gc.freeze), so its pauses only scan what the loop allocates",
    "cpu_affinity": "list of CPU numbers the process may run on (os.sched_setaffinity); none: any",
    "sched_fifo_priority": "1..99: run the process SCHED_FIFO at this priority (needs the right to); 0: off",
}


class CompositionError(ValueError):
    """A node kind that cannot be hosted with others, or a process option that is wrong."""


def node_class(package: str, executable: str) -> type:
    """The Node class of ``package``'s executable ``executable`` (its module's ``NODE_CLASS``).

    Raises CompositionError when the executable is not a console script of
    the package or its module keeps a loop of its own (no ``NODE_CLASS``).
    """
    for entry in metadata.entry_points(group="console_scripts", name=executable):
        module_name = entry.value.split(":", 1)[0]
        if module_name.split(".", 1)[0] != package:
            continue
        cls = getattr(importlib.import_module(module_name), "NODE_CLASS", None)
        if cls is None:
            raise CompositionError(
                f"{package}/{executable} cannot share a process: {module_name} runs a loop of its own "
                "(no NODE_CLASS); give it a process of its own")
        return cls
    raise CompositionError(f"{package}/{executable} is no console script of {package}")


def check_options(options: Any, where: str) -> dict[str, Any]:
    """A process's options, checked; CompositionError names the option, the value and what is allowed."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise CompositionError(f"{where} must map option names to values ({', '.join(PROCESS_OPTIONS)})")
    unknown = sorted(set(options) - set(PROCESS_OPTIONS))
    if unknown:
        raise CompositionError(f"{where}: unknown option(s) {', '.join(unknown)}; allowed: "
                               + "; ".join(f"{k}: {v}" for k, v in PROCESS_OPTIONS.items()))
    executor = options.get("executor", "events")
    if executor not in ("events", "single"):
        raise CompositionError(f"{where}: executor {executor!r} must be events or single")
    for name in ("gc_freeze", "intra_process", "process_tap"):
        if not isinstance(options.get(name, False), bool):
            raise CompositionError(f"{where}: {name} {options[name]!r} must be true or false")
    cpus = options.get("cpu_affinity")
    count = os.cpu_count() or 1
    if cpus is not None and (not isinstance(cpus, list) or not cpus
                             or not all(isinstance(c, int) and not isinstance(c, bool) and 0 <= c < count
                                        for c in cpus)):
        raise CompositionError(f"{where}: cpu_affinity {cpus!r} must be a non-empty list of CPU numbers "
                               f"in 0..{count - 1}")
    priority = options.get("sched_fifo_priority", 0)
    if isinstance(priority, bool) or not isinstance(priority, int) or not 0 <= priority <= 99:
        raise CompositionError(f"{where}: sched_fifo_priority {priority!r} must be a whole number in 0..99")
    return dict(options)


@dataclass(frozen=True)
class HostedNode:
    """A node of the process, as the launcher gives it."""

    name: str
    package: str
    executable: str
    ros_args: tuple[str, ...]
    on_exit: str


class _Status:
    """The status lines the launcher reads back."""

    def __init__(self, path: Path | None) -> None:
        self._path = path

    def write(self, node: str, event: str, code: int) -> None:
        print(f"[container] node {node} {event} (code {code})", flush=True)
        if self._path is not None:
            with self._path.open("a") as out:
                out.write(json.dumps({"node": node, "event": event, "code": code}) + "\n")


def _culprit(tb: TracebackType | None, hosted: dict[Any, HostedNode]) -> Any:
    """The hosted node whose callback raised: the outermost frame whose ``self`` is one of them."""
    while tb is not None:
        owner = tb.tb_frame.f_locals.get("self")
        if owner is not None and any(owner is node for node in hosted):
            return owner
        tb = tb.tb_next
    return None


def _on_every_thread(apply: Callable[[int], None]) -> int:
    """``apply(thread id)`` on each thread of the process, how many: Linux sets affinity and policy per thread,
    and the middleware's receive threads exist by now (a thread started later inherits from its starter)."""
    done = 0
    for tid in sorted(int(t) for t in os.listdir("/proc/self/task")):
        try:
            apply(tid)
            done += 1
        except ProcessLookupError:
            continue  # a thread that ended meanwhile
    return done


def _apply_os_options(options: dict[str, Any]) -> None:
    """CPU affinity and SCHED_FIFO, when asked for, on every thread of the process; each is reported."""
    if options.get("cpu_affinity"):
        cpus = set(options["cpu_affinity"])
        count = _on_every_thread(lambda tid: os.sched_setaffinity(tid, cpus))
        print(f"[container] CPU affinity {sorted(cpus)} on {count} threads", flush=True)
    priority = options.get("sched_fifo_priority", 0)
    if priority:
        try:
            count = _on_every_thread(lambda tid: os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority)))
            print(f"[container] SCHED_FIFO priority {priority} on {count} threads", flush=True)
        except PermissionError as exc:
            print(f"[container] SCHED_FIFO priority {priority} refused by the OS ({exc}); running SCHED_OTHER",
                  flush=True)


class CollectorPauses:
    """The garbage collector's pauses in the process, per generation (``gc.callbacks``): how many, the
    longest and their sum. A pause of the collector is a pause of every node of the process, so the
    process says them as it ends (``collector pauses {JSON}``)."""

    def __init__(self) -> None:
        self.pauses: dict[int, list[float]] = {0: [], 1: [], 2: []}
        self._started_ns: int | None = None

    def __call__(self, phase: str, info: dict[str, int]) -> None:
        if phase == "start":
            self._started_ns = time.perf_counter_ns()
        elif self._started_ns is not None:  # a collection that began before the hook is not timed
            self.pauses[info["generation"]].append((time.perf_counter_ns() - self._started_ns) * 1e-6)
            self._started_ns = None

    def figures(self) -> dict[str, dict[str, float]]:
        """Per generation: count, max_ms, total_ms."""
        return {str(g): {"count": len(p), "max_ms": round(max(p, default=0.0), 3),
                         "total_ms": round(sum(p, 0.0), 3)} for g, p in self.pauses.items()}


def _nothing() -> None:
    """The task that wakes the host's executor."""


def _close_tap(tap: Any) -> None:
    """The last of the process: the tap's own messages acknowledged (as a node's), then its node gone."""
    from dcsteer_common.node_main import acknowledgement_deadline_s, wait_for_acknowledgements

    tap.flush()
    if wait_for_acknowledgements(tap.node, acknowledgement_deadline_s()):
        print(f"[container] process tap not acknowledged by every reader: {tap.sent_messages} messages "
              "sent through it", flush=True)
    tap.node.destroy_node()


def _build_nodes(nodes: list[HostedNode], resolve: Callable[[str, str], type], status: _Status,
                 hosted: dict[Any, HostedNode]) -> int:
    """Build each node into ``hosted``; a node that refuses its parameters is named and left out. The worst
    exit code of the refusals (0: none)."""
    from dcsteer_common.graph import GRAPH_PREFIX
    from dcsteer_common.limits import LIMITS_PREFIX
    from dcsteer_common.node_main import REFUSALS
    from dcsteer_common.parameters import refuse_undeclared
    from dcsteer_common.spec import REFUSED_EXIT_CODE

    worst = 0
    for entry in nodes:
        try:
            node = resolve(entry.package, entry.executable)(cli_args=list(entry.ros_args), use_global_arguments=False)
            refuse_undeclared(node, (GRAPH_PREFIX, LIMITS_PREFIX))
        except REFUSALS as exc:
            print(f"[{entry.name}] refused to start: {exc}", file=sys.stderr, flush=True)
            status.write(entry.name, "refused", REFUSED_EXIT_CODE)
            worst = max(worst, REFUSED_EXIT_CODE)
            continue
        hosted[node] = entry
    return worst


def _spin_once(executor: Any, bus: Any, hosted: dict[Any, HostedNode]) -> list[tuple[Any, str, int]]:
    """One turn of the executor (and of in-process delivery); the nodes that ended in it, each with its event
    and exit code. A callback that raised ends its node (every node, when it cannot be told which), with the
    traceback; a stop (KeyboardInterrupt, shutdown) is raised on."""
    from rclpy.executors import ExternalShutdownException

    from dcsteer_common.node_main import exit_code

    ended: list[tuple[Any, str, int]] = []
    try:
        if bus is not None:
            bus.deliver()
        executor.spin_once(timeout_sec=0.0 if bus is not None and bus.queue else 0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        raise
    except Exception as exc:
        culprit = _culprit(exc.__traceback__, hosted)
        name = hosted[culprit].name if culprit is not None else "an unknown node"
        print(f"[{name}] raised in a callback:\n{traceback.format_exc()}", file=sys.stderr, flush=True)
        ended = [(n, "failed", 1) for n in ([culprit] if culprit is not None else list(hosted))]
    ended += [(n, "failed" if exit_code(n) else "finished", exit_code(n) or 0)
              for n in hosted if exit_code(n) is not None and all(n is not e[0] for e in ended)]
    return ended


def _start(hosted: dict[Any, HostedNode], options: dict[str, Any], bus: Any, process: str) -> Any:
    """The executor of the hosted nodes (None without any), and in-process delivery linked with its tap."""
    import rclpy

    from dcsteer_common.composition import TAP_TOPIC_PREFIX, ProcessTap
    from dcsteer_common.node_main import make_executor

    executor = None
    if hosted:
        # A node that needs what only the single-threaded executor has (guard conditions) picks it.
        wants = {getattr(node, "executor_kind", None) for node in hosted} - {None}
        first, *rest = hosted
        executor = make_executor(first, options.get("executor") or ("single" if "single" in wants else None))
        for node in rest:
            executor.add_node(node)
        if bus is not None:
            wake = executor.create_task  # thread-safe, and wakes a spin_once of either executor
            bus.wake = lambda: wake(_nothing)
    if bus is not None:
        served = bus.link()
        print(f"[container] in-process delivery on {', '.join(served) or 'no topic'}", flush=True)
        if options.get("process_tap", True):
            bus.tap = ProcessTap(rclpy.create_node(f"_process_tap_{process}"), TAP_TOPIC_PREFIX + process)
    return executor


def host(nodes: list[HostedNode], options: dict[str, Any], status: _Status,
         resolve: Callable[[str, str], type] = node_class, process: str = "container") -> int:
    """Build every node, spin them on one executor until they end or a signal comes; the exit code.

    ``resolve(package, executable)`` gives a node's class (:func:`node_class`); ``process`` names the
    process tap's node and topic.

    0: every node finished or was stopped; 2: only refusals (parameters);
    1: a node failed.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from dcsteer_common.composition import enable_intra_process
    from dcsteer_common.node_main import (
        acknowledgement_deadline_s,
        install_stop_signal,
        stop_signalled,
        wait_for_acknowledgements,
    )

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    install_stop_signal()
    hosted: dict[Any, HostedNode] = {}
    pauses = CollectorPauses()
    executor = None
    bus = enable_intra_process() if options.get("intra_process", True) else None

    def retire(node: Any, event: str, code: int) -> None:
        entry = hosted.pop(node)
        if executor is not None:
            executor.remove_node(node)
        if bus is not None:
            bus.forget(node)
            if bus.tap is not None:
                bus.tap.flush()
        unacknowledged = wait_for_acknowledgements(node, acknowledgement_deadline_s())
        if unacknowledged:
            print(f"[{entry.name}] not acknowledged by every reader as it ended: {', '.join(unacknowledged)}",
                  flush=True)
        node.destroy_node()
        status.write(entry.name, event, code)

    try:
        worst = _build_nodes(nodes, resolve, status, hosted)
        if worst:
            # A graph with a node missing is not the graph asked for: every refusal is named, then it ends.
            for node in list(hosted):
                retire(node, "stopped", 0)
            return worst
        executor = _start(hosted, options, bus, process)
        if options.get("gc_freeze"):
            gc.collect()
            gc.freeze()
            print(f"[container] gc.freeze: {gc.get_freeze_count()} objects out of the collector's reach", flush=True)
        _apply_os_options(options)
        gc.callbacks.append(pauses)
        stopping = False
        while hosted and not stopping and not stop_signalled() and executor is not None:
            try:
                ended = _spin_once(executor, bus, hosted)
            except (KeyboardInterrupt, ExternalShutdownException):
                break
            for node, event, code in ended:
                stopping = stopping or hosted[node].on_exit == "stop"
                worst = max(worst, 1 if code else 0)
                retire(node, event, code)
    finally:
        if pauses in gc.callbacks:
            gc.callbacks.remove(pauses)
            print(f"[container] collector pauses {json.dumps(pauses.figures())}", flush=True)
        for node in list(hosted):
            retire(node, "stopped", 0)
        if bus is not None and bus.tap is not None:
            _close_tap(bus.tap)
        rclpy.try_shutdown()
    return worst


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``container --spec FILE [--status FILE]``."""
    parser = argparse.ArgumentParser(prog="container", description=__doc__.splitlines()[0])
    parser.add_argument("--spec", type=Path, required=True, help="JSON: {options: {...}, nodes: [...]}")
    parser.add_argument("--status", type=Path, help="append one JSON line per node that ends")
    args = parser.parse_args(argv)
    spec = json.loads(args.spec.read_text())
    nodes = [HostedNode(n["name"], n["package"], n["executable"], tuple(n["ros_args"]), n["on_exit"])
             for n in spec["nodes"]]
    try:
        options = check_options(spec.get("options"), f"process {spec.get('process', '?')}")
    except CompositionError as exc:
        print(f"[container] refused: {exc}", file=sys.stderr, flush=True)
        return 2
    return host(nodes, options, _Status(args.status), process=spec.get("process", "container"))


if __name__ == "__main__":
    sys.exit(main())
