"""Starts a profile's processes and supervises them.

A node is a process of its own, or shares one with the nodes that name the
same ``process`` (a ``container``, :mod:`dcsteer_bringup.container`). Each
process runs in its own process group, so a stop reaches every process it
started. The graph gets its own ROS_DOMAIN_ID (unless one is given) and the
profile's discovery range; lines a process prints are prefixed with its
name. What became of each node of a shared process is read back from the
status file the container writes.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import IO, TextIO

from dcsteer_bringup.profile import NodeSpec, Profile, package_prefix
from dcsteer_common.dds import LOOPBACK, UNPROTECTED_WARNING, check_interface, dds_environment
from dcsteer_common.domain import DomainInUseError, DomainReservation, hold_domain_id, reserve_domain_id
from dcsteer_common.spec import REFUSED_EXIT_CODE, STACKS_SIGNAL

#: Seconds a node has to end after SIGINT before it is killed: its 2 s of waiting for acknowledgements
#: (node_main.STOPPED_ACKNOWLEDGE_WAIT_S) and a teardown that took over 1 s on this loaded two-core
#: machine (a fresh-clone test run killed a swash_plate_controller at the 3 s this was).
STOP_GRACE_S = 5.0
#: Wall time a process that did not stop has to write its stacks (spec.STACKS_SIGNAL) before SIGKILL.
STACKS_WAIT_S = 1.0
_CLOCK_TICKS = os.sysconf("SC_CLK_TCK")
#: Seconds between two CPU samples of the processes (the last one before a process ends is what it is
#: charged with: a short period keeps that close).
CPU_SAMPLE_S = 0.2
#: Seconds between the end of the other nodes and the stop of the ``stop_last`` ones: more than
#: Fast DDS's 3 s heartbeat, which reveals (and has resent) a sample lost at the very end.
DRAIN_S = 3.5


@dataclass
class NodeProcess:
    """A started process (one node, or several sharing it) and what became of it."""

    name: str
    specs: tuple[NodeSpec, ...]
    process: subprocess.Popen[str]
    status_file: Path | None = None  # a shared process's account of its nodes
    exit_code: int | None = None
    failed: bool = False
    killed: bool = False
    started_s: float = 0.0
    cpu_s: float = 0.0  # CPU time of the process group, last sampled
    wall_s: float = 0.0
    ready_cpu_s: float | None = None  # CPU and wall time when the graph was ready (start-up excluded)
    ready_wall_s: float = 0.0
    failed_nodes: list[str] = field(default_factory=list)
    refused_nodes: list[str] = field(default_factory=list)  # of failed_nodes, those that refused their parameters

    @property
    def spec(self) -> NodeSpec:
        """The first node of the process (the only one of a process of its own)."""
        return self.specs[0]

    @property
    def stop_last(self) -> bool:
        """True when the process is stopped after the others (a recorder that drains)."""
        return any(s.stop_last for s in self.specs)

    def node_events(self) -> dict[str, tuple[str, int]]:
        """What the container said of each node that ended: name to (event, code)."""
        if self.status_file is None or not self.status_file.exists():
            return {}
        events = {}
        for line in self.status_file.read_text().splitlines():
            with contextlib.suppress(ValueError, KeyError, TypeError):
                record = json.loads(line)
                events[str(record["node"])] = (str(record["event"]), int(record["code"]))
        return events

    def sample_cpu(self) -> None:
        """Read the CPU time (user + system) of the node's processes from /proc."""
        total = group_cpu_s(self.process.pid)
        if total:
            self.cpu_s = total
            self.wall_s = time.monotonic() - self.started_s


def group_cpu_s(group_id: int) -> float:
    """CPU time (user + system) so far of every process in process group ``group_id``, from /proc."""
    total = 0.0
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[2]) == group_id:  # process group id
            total += (int(fields[11]) + int(fields[12])) / _CLOCK_TICKS
    return total


#: The largest ROS_DOMAIN_ID Fast DDS maps to ports on Linux.
MAX_DOMAIN_ID = 232


class GraphError(RuntimeError):
    """The graph could not be started or a node failed."""


class Graph:
    """A running profile: ``start()``, ``wait_ready()``, ``supervise()``, ``stop()``."""

    def __init__(self, profile: Profile, domain_id: int | None = None, output: TextIO | None = None,
                 ros_interface: str = LOOPBACK) -> None:
        self.profile = profile
        try:
            self.ros_interface = check_interface(ros_interface)
        except ValueError as exc:
            raise GraphError(str(exc)) from None
        self._output = output
        self._print_lock = threading.Lock()
        self._reservation: DomainReservation | None = None
        if domain_id is None and "ROS_DOMAIN_ID" not in os.environ:
            self._reservation = reserve_domain_id()
        else:
            chosen = domain_id if domain_id is not None else os.environ["ROS_DOMAIN_ID"]
            if not str(chosen).isdigit() or int(chosen) > MAX_DOMAIN_ID:
                raise GraphError(f"ROS_DOMAIN_ID={chosen!r} refused: allowed a whole number 0..{MAX_DOMAIN_ID}")
            try:
                self._reservation = hold_domain_id(int(chosen))
            except DomainInUseError as exc:
                raise GraphError(str(exc)) from None
        self.domain_id = self._reservation.domain_id
        for segment in self._reservation.removed_segments:
            self.say(f"removed {segment}: an empty Fast DDS port segment a killed process left, on which a "
                     "node would hang at start")
        self.nodes: list[NodeProcess] = []
        self._readers: list[threading.Thread] = []
        self._stop_requested = threading.Event()
        self._spec_dir: Path | None = None
        if self.ros_interface == LOOPBACK:
            self.dds_environment = dds_environment()
        else:
            self.dds_environment = dds_environment(self.ros_interface, self._work_dir())
            self.say(UNPROTECTED_WARNING.format(address=self.ros_interface))

    def _work_dir(self) -> Path:
        """The launcher's own files for this graph (removed when it stops)."""
        if self._spec_dir is None:
            self._spec_dir = Path(tempfile.mkdtemp(prefix="dcsteer-launch-"))
        return self._spec_dir

    # ---- output
    def say(self, text: str) -> None:
        """Print a launcher line."""
        self._emit(f"[dcsteer launch] {text}\n")

    def _emit(self, text: str) -> None:
        with self._print_lock:
            stream = self._output
            if stream is None:
                import sys

                stream = sys.stdout
            stream.write(text)
            stream.flush()

    def _pump_output(self, name: str, pipe: IO[str]) -> None:
        for line in pipe:
            self._emit(f"[{name}] {line if line.endswith(chr(10)) else line + chr(10)}")
        pipe.close()

    # ---- life cycle
    def environment(self) -> dict[str, str]:
        """The environment every node of the graph gets."""
        env = dict(os.environ)
        env.update(self.profile.environment)
        env["ROS_DOMAIN_ID"] = str(self.domain_id)
        env.update(self.dds_environment)
        env["PYTHONUNBUFFERED"] = "1"
        return env

    def _command(self, name: str, specs: tuple[NodeSpec, ...], options: Mapping[str, object]) -> tuple[
            list[str], Path | None]:
        """The command line of a process, and the status file of a shared one."""
        if specs[0].process is None:
            return specs[0].command(), None
        spec_file, status_file = self._work_dir() / f"{name}.json", self._work_dir() / f"{name}.status"
        spec_file.write_text(json.dumps({"process": name, "options": dict(options), "nodes": [
            {"name": s.name, "package": s.package, "executable": s.executable, "ros_args": s.ros_arguments(),
             "on_exit": s.on_exit} for s in specs]}))
        container = package_prefix("dcsteer_bringup") / "lib" / "dcsteer_bringup" / "container"
        return [str(container), "--spec", str(spec_file), "--status", str(status_file)], status_file

    def start(self) -> None:
        """Start every process; nothing is started twice."""
        base_env = self.environment()
        for name, specs, options in self.profile.units():
            env = dict(base_env)
            env.update(specs[0].environment)
            command, status_file = self._command(name, specs, options)
            process = subprocess.Popen(
                command,
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
                bufsize=1,
                start_new_session=True,
            )
            self.nodes.append(NodeProcess(name, specs, process, status_file, started_s=time.monotonic()))
            reader = threading.Thread(target=self._pump_output, args=(name, process.stdout), daemon=True)
            reader.start()
            self._readers.append(reader)
        count = sum(len(n.specs) for n in self.nodes)
        self.say(f"started {count} node(s) in {len(self.nodes)} process(es) with ROS_DOMAIN_ID={self.domain_id}")

    def request_stop(self) -> None:
        """Ask supervise() to stop the graph (signal handlers call this)."""
        self._stop_requested.set()

    @property
    def stop_requested(self) -> bool:
        """True once a stop was asked for."""
        return self._stop_requested.is_set()

    def _poll(self) -> list[NodeProcess]:
        """Nodes that ended since the last poll."""
        ended = []
        for node in self.nodes:
            if node.exit_code is None and (code := node.process.poll()) is not None:
                node.exit_code = code
                ended.append(node)
        return ended

    def _handle_exits(self, ended: list[NodeProcess]) -> bool:
        """Report the nodes of ended processes; True when the graph must stop."""
        must_stop = False
        for unit in ended:
            unit.failed = unit.exit_code != 0
            events = unit.node_events()
            said: list[tuple[bool, str]] = []  # (stops the graph, what is said), the stopping ones said first
            for spec in unit.specs:
                if spec.process is None:
                    failed, what = unit.failed, (f"exited with code {unit.exit_code}" if unit.failed else "finished")
                    refused = unit.exit_code == REFUSED_EXIT_CODE
                elif spec.name in events:
                    event, code = events[spec.name]
                    failed, what = event in ("failed", "refused"), f"{event} (code {code}) in process {unit.name}"
                    refused = event == "refused"
                else:
                    failed, what = unit.failed, f"ended with its process {unit.name} (code {unit.exit_code})"
                    refused = False
                if failed:
                    unit.failed_nodes.append(spec.name)
                    if refused:
                        unit.refused_nodes.append(spec.name)
                said.append((spec.on_exit == "stop", f"node {spec.name} {what}"))
            stops = any(stop for stop, _ in said)
            for stop, line in sorted(said, key=lambda item: not item[0]):
                # A node whose process ended with a node that stops the graph does not keep anything running.
                suffix = "; stopping the graph" if stop else "" if stops else "; the rest keeps running"
                self.say(line + suffix)
            must_stop = must_stop or stops
        return must_stop

    def wait_ready(self, timeout_s: float | None = None) -> float:
        """Wait until every node is in the ROS graph; return how long it took.

        Raises GraphError naming the nodes that were not up in time or that
        ended while starting under the "stop" policy.
        """
        import rclpy
        from rclpy.context import Context
        from rclpy.signals import SignalHandlerOptions

        timeout_s = self.profile.ready_timeout_s if timeout_s is None else timeout_s
        os.environ["ROS_DOMAIN_ID"] = str(self.domain_id)
        os.environ.update(self.dds_environment)
        context = Context()
        rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
        started = time.monotonic()
        try:
            observer = rclpy.create_node("_dcsteer_launcher", context=context, start_parameter_services=False)
            expected = {spec.full_name for node in self.nodes for spec in node.specs}
            while True:
                if self._handle_exits(self._poll()):
                    if self.failed_names():
                        raise GraphError(f"node(s) {', '.join(self.failed_names())} ended while the graph started")
                    self._stop_requested.set()  # a node whose end ends the graph finished already
                    return time.monotonic() - started
                if self._stop_requested.is_set():
                    raise GraphError("stopped before the graph was ready")
                present = {
                    (ns.rstrip("/") + "/" + name) for name, ns in observer.get_node_names_and_namespaces()
                }
                ended = {s.full_name for n in self.nodes if n.exit_code is not None for s in n.specs}
                missing = sorted(expected - present - ended)
                if not missing:
                    for node in self.nodes:
                        node.sample_cpu()
                        node.ready_cpu_s, node.ready_wall_s = node.cpu_s, node.wall_s
                    elapsed = time.monotonic() - started
                    self.say(f"ready: {len(expected)} node(s) up in {elapsed:.1f} s")
                    return elapsed
                if time.monotonic() - started > timeout_s:
                    raise GraphError(f"node(s) {', '.join(missing)} not up after {timeout_s:g} s")
                time.sleep(0.1)
        finally:
            rclpy.try_shutdown(context=context)

    def supervise(self, duration_s: float | None = None) -> None:
        """Run until a stop is requested, the duration passed or a "stop" node ended."""
        deadline = None if duration_s is None else time.monotonic() + duration_s
        next_sample = time.monotonic()
        while not self._stop_requested.is_set():
            if time.monotonic() >= next_sample:
                for node in self.nodes:
                    if node.exit_code is None:
                        node.sample_cpu()
                next_sample = time.monotonic() + CPU_SAMPLE_S
            if self._handle_exits(self._poll()):
                return
            if all(node.exit_code is not None for node in self.nodes):
                self.say("every node has ended")
                return
            if deadline is not None and time.monotonic() >= deadline:
                self.say(f"duration of {duration_s:g} s reached")
                return
            self._stop_requested.wait(0.05)

    def stop(self) -> None:
        """SIGINT every node, SIGKILL what is left after STOP_GRACE_S; leave no process behind.

        Nodes marked ``stop_last`` (the recorder) are stopped after the
        others have ended and DRAIN_S has passed, so that they receive
        everything the others sent.
        """
        first = [n for n in self.nodes if n.exit_code is None and not n.stop_last]
        last = [n for n in self.nodes if n.exit_code is None and n.stop_last]
        self._stop_nodes(first)
        if last:
            time.sleep(DRAIN_S)
            self._stop_nodes(last)
        for node in self.nodes:
            # A node's own children share its group: make sure none outlives it.
            _signal_group(node.process, signal.SIGKILL)
        for reader in self._readers:
            reader.join(timeout=1.0)
        if self._reservation is not None:
            self._reservation.release()
            self._reservation = None
        if self._spec_dir is not None:
            shutil.rmtree(self._spec_dir, ignore_errors=True)

    def _stop_nodes(self, running: list[NodeProcess]) -> None:
        for node in running:
            _signal_group(node.process, signal.SIGINT)
        deadline = time.monotonic() + STOP_GRACE_S
        for node in running:
            try:
                node.exit_code = node.process.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                node.killed = True
                self.say(f"process {node.name} did not stop within {STOP_GRACE_S:g} s after SIGINT; "
                         "its threads' stacks follow, then it is killed")
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    node.process.send_signal(STACKS_SIGNAL)
                with contextlib.suppress(subprocess.TimeoutExpired):
                    node.process.wait(timeout=STACKS_WAIT_S)
                _signal_group(node.process, signal.SIGKILL)
                node.exit_code = node.process.wait()

    def cpu_table(self) -> str:
        """Share of one core each node used while it ran (sampled every CPU_SAMPLE_S)."""
        rows = [f"{n.name}: {100 * n.cpu_s / n.wall_s:.0f} %" for n in self.nodes if n.wall_s > 0]
        return "cpu (share of one core): " + ", ".join(rows) if rows else "cpu: not sampled"

    def process_figures(self) -> dict[str, dict[str, object]]:
        """Per process: its nodes, exit code, and CPU and wall seconds from the graph's readiness to its
        last sample (what the run itself cost, start-up excluded)."""
        return {n.name: {
            "nodes": [s.name for s in n.specs], "exit_code": n.exit_code,
            "cpu_s_since_ready": None if n.ready_cpu_s is None else n.cpu_s - n.ready_cpu_s,
            "wall_s_since_ready": None if n.ready_cpu_s is None else n.wall_s - n.ready_wall_s,
        } for n in self.nodes}

    def refused_names(self) -> list[str]:
        """Names of the nodes that refused their parameters (and so never ran)."""
        return [name for unit in self.nodes if not unit.killed for name in unit.refused_nodes]

    def failed_names(self) -> list[str]:
        """Names of the nodes that failed on their own, or whose process had to be killed."""
        names = []
        for unit in self.nodes:
            names += [s.name for s in unit.specs] if unit.killed else unit.failed_nodes
        return list(dict.fromkeys(names))


def _signal_group(process: subprocess.Popen[str], signum: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(process.pid, signum)


def launch(profile: Profile, domain_id: int | None = None, duration_s: float | None = None,
           figures_path: Path | None = None, ros_interface: str = LOOPBACK) -> int:
    """Run a profile in the foreground until Ctrl-C, SIGTERM or ``duration_s``; return the exit code.

    ``figures_path``: write :meth:`Graph.process_figures` there as JSON. ``ros_interface``: the one
    interface besides 127.0.0.1 that the graph's DDS may use (:mod:`dcsteer_common.dds`).
    """
    try:
        graph = Graph(profile, domain_id, ros_interface=ros_interface)
    except GraphError as exc:
        print(f"[dcsteer launch] failed: {exc}", flush=True)
        return 1

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        graph.say(f"{signal.Signals(signum).name} received; stopping the graph")
        graph.request_stop()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    startup_error = ""
    try:
        graph.start()
        try:
            graph.wait_ready()
        except GraphError as exc:
            if not graph.stop_requested:
                startup_error = str(exc)
                graph.say(f"error: {exc}")
        else:
            graph.supervise(duration_s)
    finally:
        graph.stop()
        graph.say(graph.cpu_table())
        if figures_path is not None:
            figures_path.write_text(json.dumps(graph.process_figures(), indent=2))
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    culprits = graph.failed_names()
    if startup_error and not culprits:
        graph.say(f"failed: {startup_error}")
        return 1
    if culprits and set(culprits) <= set(graph.refused_names()):
        graph.say(f"refused: {', '.join(culprits)} (their parameters; each said why above)")
        return REFUSED_EXIT_CODE
    if culprits:
        graph.say(f"failed: {', '.join(culprits)}")
        return 1
    if any(n.exit_code not in (0, None) for n in graph.nodes):
        bad = [f"{n.name} (code {n.exit_code})" for n in graph.nodes if n.exit_code not in (0, None)]
        graph.say(f"failed on stop: {', '.join(bad)}")
        return 1
    graph.say("stopped cleanly")
    return 0
