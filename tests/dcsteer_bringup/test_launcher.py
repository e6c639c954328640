"""The launcher: separate processes, readiness, clean stop, culprits, bad profiles."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

from dcsteer_bringup.profile import ProfileError, load_profile

REPO = Path(__file__).resolve().parents[2]
RELAY = {"package": "dcsteer_bag", "executable": "topic_relay"}
CONTROLLER = {"package": "dcsteer_control", "executable": "swash_plate_controller"}


def _write(tmp_path: Path, document: Any, name: str = "profile.yaml") -> Path:
    path = tmp_path / name
    path.write_text(document if isinstance(document, str) else yaml.safe_dump(document))
    return path


def _launch(*args: str) -> subprocess.Popen[str]:
    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID", None)  # the launcher must reserve its own
    return subprocess.Popen(
        [sys.executable, "-m", "dcsteer_bringup.cli", "launch", *args],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, start_new_session=True,
    )


def _read_until(process: subprocess.Popen[str], needle: str, timeout_s: float) -> str:
    """Lines of the launcher's output up to the first that holds ``needle``."""
    assert process.stdout is not None
    seen = []
    deadline = time.monotonic() + timeout_s
    os.set_blocking(process.stdout.fileno(), False)
    while time.monotonic() < deadline:
        line = process.stdout.readline()
        if line:
            seen.append(line)
            if needle in line:
                return "".join(seen)
        elif process.poll() is not None:
            break
        else:
            time.sleep(0.02)
    raise AssertionError(f"{needle!r} not seen in:\n{''.join(seen)}")


def _node_pids(process: subprocess.Popen[str]) -> list[int]:
    """PIDs of the processes the launcher started (its children)."""
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(process.pid)], capture_output=True, text=True, check=False)
    return [int(p) for p in out.stdout.split()]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    stat = Path(f"/proc/{pid}/stat").read_text().split()
    return stat[2] != "Z"


@pytest.mark.graph
def test_profile_starts_separate_processes_and_stops_on_sigint_without_a_kill() -> None:
    launcher = _launch("relay_chain")
    try:
        output = _read_until(launcher, "ready: 3 node(s) up", 30)
        pids = _node_pids(launcher)
        assert len(pids) == 3, output
        assert len(set(pids)) == 3
        assert "ROS_DOMAIN_ID=" in output
        launcher.send_signal(signal.SIGINT)
        rest = launcher.communicate(timeout=30)[0]
        assert launcher.returncode == 0, rest  # with "stopped cleanly": no process needed the kill after 5 s
        assert "stopped cleanly" in rest
        assert not [pid for pid in pids if _alive(pid)]
    finally:
        if launcher.poll() is None:
            os.killpg(launcher.pid, signal.SIGKILL)


@pytest.mark.graph
@pytest.mark.parametrize(("bad_parameters", "said"), [
    ({"depth": 5000}, ("depth", "5000", "1000")),  # which parameter, which value, which range
    ({"depht": 5}, ("has no parameter 'depht' (did you mean 'depth'?): misspelt",)),
])
def test_node_refusing_its_parameter_is_reported_by_name(
    tmp_path: Path, bad_parameters: dict[str, int], said: tuple[str, ...]
) -> None:
    _write(tmp_path, {"bad_relay": {"ros__parameters": bad_parameters}}, "bad.yaml")
    profile = _write(tmp_path, {"nodes": [
        {"name": "good_relay", **RELAY},
        {"name": "bad_relay", **RELAY, "parameters": ["bad.yaml"]},
    ]})
    launcher = _launch(str(profile))
    output = launcher.communicate(timeout=60)[0]
    assert launcher.returncode == 2  # a refusal, not a crash (1)
    assert "node bad_relay exited with code 2" in output
    assert "refused: bad_relay" in output
    assert all(text in output for text in said), output


@pytest.mark.graph
def test_crash_under_continue_policy_keeps_the_rest_and_names_the_culprit(tmp_path: Path) -> None:
    profile = _write(tmp_path, {"on_node_exit": "continue", "nodes": [
        {"name": "relay_one", **RELAY}, {"name": "relay_two", **RELAY}, {"name": "relay_three", **RELAY},
    ]})
    launcher = _launch(str(profile), "--duration", "6")
    try:
        _read_until(launcher, "ready: 3 node(s) up", 30)
        victim = _node_pids(launcher)[1]
        os.kill(victim, signal.SIGKILL)
        output = launcher.communicate(timeout=30)[0]
        assert "node relay_two exited with code -9; the rest keeps running" in output
        assert "duration of 6 s reached" in output
        assert launcher.returncode == 1
        assert "failed: relay_two" in output
    finally:
        if launcher.poll() is None:
            os.killpg(launcher.pid, signal.SIGKILL)


@pytest.mark.parametrize(
    ("document", "message"),
    [
        ({"nodes": [{"name": "x", "package": "no_such_pkg", "executable": "y"}]},
         "nodes[0] (x): package 'no_such_pkg' is not installed"),
        ({"nodes": [{"name": "x", "package": "dcsteer_bag", "executable": "no_such_exe"}]},
         "nodes[0] (x): package 'dcsteer_bag' has no executable 'no_such_exe' (it has: "),
        ({"nodes": [{"name": "x", **RELAY, "parameters": ["missing.yaml"]}]},
         "nodes[0] (x): parameter file 'missing.yaml' not found"),
        ({"nodes": [{"name": "twin", **RELAY}, {"name": "twin", **RELAY}]},
         "nodes[1] and nodes[0] are both named '/twin'"),
        ({"nodes": [{"name": "x", **RELAY, "colour": "red"}]}, "nodes[0] (x): unknown key(s) colour"),
        ({"nodes": [{"name": "9lives", **RELAY}]}, "name '9lives' is not a valid ROS node name"),
        ({"nodes": []}, "'nodes' must be a non-empty list"),
        ({"on_node_exit": "panic", "nodes": [{"name": "x", **RELAY}]}, "on_node_exit 'panic' must be one of"),
        ("nodes: [name: x\n  package: y", "not valid YAML"),
        ({"nodes": [{"name": "rec", "package": "dcsteer_bag", "executable": "recorder", "process": "chain"}]},
         "nodes[0] (rec): dcsteer_bag/recorder cannot share a process: dcsteer_bag.recorder runs a loop of its"),
        ({"nodes": [{"name": "s", **CONTROLLER, "process": ["one", "two"]}]},
         "nodes[0] (s): process ['one', 'two'] must be one name"),
        ({"nodes": [{"name": "s", **CONTROLLER, "process": "chain", "environment": {"A": "1"}}]},
         "nodes[0] (s): environment belong(s) to a process; a node in process 'chain' cannot have them"),
        ({"processes": {"chain": {"colour": "red"}}, "nodes": [{"name": "s", **CONTROLLER, "process": "chain"}]},
         "processes: chain: unknown option(s) colour; allowed: executor"),
        ({"processes": {"chain": {"sched_fifo_priority": 120}},
          "nodes": [{"name": "s", **CONTROLLER, "process": "chain"}]},
         "processes: chain: sched_fifo_priority 120 must be a whole number in 0..99"),
        ({"processes": {"chian": {}}, "nodes": [{"name": "s", **CONTROLLER, "process": "chain"}]},
         "processes: 'chian' is the process of no node (nodes name: chain)"),
        ({"environment": {"FASTRTPS_DEFAULT_PROFILES_FILE": "/tmp/open.xml"}, "nodes": [{"name": "x", **RELAY}]},
         "'environment' sets FASTRTPS_DEFAULT_PROFILES_FILE: the launcher sets them so that DDS stays on 127.0.0.1"),
        ({"nodes": [{"name": "x", **RELAY, "environment": {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}}]},
         "nodes[0] (x): 'environment' sets ROS_AUTOMATIC_DISCOVERY_RANGE: the launcher sets them"),
        ({"discovery_range": "SUBNET", "nodes": [{"name": "x", **RELAY}]}, "unknown key(s) discovery_range"),
    ],
)
def test_bad_profiles_are_refused_naming_the_entry(tmp_path: Path, document: Any, message: str) -> None:
    with pytest.raises(ProfileError) as refused:
        load_profile(str(_write(tmp_path, document)))
    assert message in str(refused.value)


def test_bad_profile_starts_nothing_and_exits_2(tmp_path: Path) -> None:
    profile = _write(tmp_path, {"nodes": [{"name": "x", "package": "no_such_pkg", "executable": "y"}]})
    launcher = _launch(str(profile))
    output = launcher.communicate(timeout=30)[0]
    assert launcher.returncode == 2
    assert "refused" in output and "no_such_pkg" in output
    assert "started" not in output


def test_unknown_profile_name_lists_the_installed_ones() -> None:
    with pytest.raises(ProfileError, match=r"installed: .*relay_chain"):
        load_profile("no_such_profile")


def _controller_files(tmp_path: Path, name: str, bad: dict[str, Any] | None = None) -> list[str]:
    """The swash-plate controller's files for a node called ``name`` (its own file is for its own name)."""
    from dcsteer_common.config import share_path

    own = yaml.safe_load(share_path("dcsteer_control", "config/swash_plate_controller.yaml").read_text())
    files = ["package://dcsteer_common/config/graph_lockstep.yaml",
             "package://dcsteer_common/config/limits_single_rack.yaml",
             str(_write(tmp_path, {name: own["swash_plate_controller"]}, f"{name}-own.yaml"))]
    if bad:
        files.append(str(_write(tmp_path, {name: {"ros__parameters": bad}}, f"{name}.yaml")))
    return files


def test_check_shows_each_process_and_each_node_with_its_exit_policy(tmp_path: Path) -> None:
    profile = _write(tmp_path, {
        "nodes": [
            {"name": "spc_a", **CONTROLLER, "process": "chain", "parameters": _controller_files(tmp_path, "spc_a")},
            {"name": "spc_b", **CONTROLLER, "process": "chain", "on_exit": "continue"},
            {"name": "relay", **RELAY, "stop_last": True},
        ],
        "processes": {"chain": {"gc_freeze": True}},
    })
    launcher = _launch(str(profile), "--check")
    output = launcher.communicate(timeout=60)[0]
    assert launcher.returncode == 0, output
    files = len(_controller_files(tmp_path, "spc_a"))
    assert output.splitlines()[1:] == [
        "process chain (gc_freeze=True)",
        f"  /spc_a: dcsteer_control/swash_plate_controller, on exit stop, {files} parameter file(s)",
        "  /spc_b: dcsteer_control/swash_plate_controller, on exit continue, 0 parameter file(s)",
        "process relay",
        "  /relay: dcsteer_bag/topic_relay, on exit stop, stopped last, 0 parameter file(s)",
    ], output
    assert "started" not in output  # nothing ran


@pytest.mark.graph
def test_nodes_sharing_a_process_are_each_in_the_graph_and_every_refusal_is_named(tmp_path: Path) -> None:
    profile = _write(tmp_path, {"nodes": [
        {"name": "spc_good", **CONTROLLER, "process": "chain", "parameters": _controller_files(tmp_path, "spc_good")},
        {"name": "spc_bad", **CONTROLLER, "process": "chain",
         "parameters": _controller_files(tmp_path, "spc_bad", {"bandwidth_rad_s": 1e9})},
        {"name": "spc_worse", **CONTROLLER, "process": "chain",
         "parameters": _controller_files(tmp_path, "spc_worse", {"no_such_parameter": 1.0})},
    ]})
    launcher = _launch(str(profile))
    output = launcher.communicate(timeout=60)[0]
    assert "started 3 node(s) in 1 process(es)" in output
    assert launcher.returncode == 2, output
    assert "[spc_bad] refused to start: parameter 'bandwidth_rad_s'" in output
    assert "[spc_worse] refused to start: node 'spc_worse' has no parameter 'no_such_parameter'" in output
    assert "refused: spc_bad, spc_worse" in output


@pytest.mark.graph
def test_a_composed_process_stops_cleanly_on_sigint_and_its_nodes_have_their_own_names(tmp_path: Path) -> None:
    profile = _write(tmp_path, {"nodes": [
        {"name": f"spc_{i}", **CONTROLLER, "process": "chain", "parameters": _controller_files(tmp_path, f"spc_{i}")}
        for i in range(3)
    ]})
    launcher = _launch(str(profile))
    try:
        output = _read_until(launcher, "ready: 3 node(s) up", 30)
        assert len(_node_pids(launcher)) == 1, output
        launcher.send_signal(signal.SIGINT)
        rest = launcher.communicate(timeout=15)[0]
        assert launcher.returncode == 0, rest
        assert all(f"node spc_{i} stopped (code 0)" in rest for i in range(3)), rest
        assert "stopped cleanly" in rest
        # As it ends, the process says its collector's pauses, per generation.
        said = re.search(r"\[container\] collector pauses (\{.*\})", rest)
        assert said is not None, rest
        assert set(json.loads(said.group(1))) == {"0", "1", "2"}
    finally:
        if launcher.poll() is None:
            os.killpg(launcher.pid, signal.SIGKILL)


_RAISING_HOST = """
import sys
from rclpy.clock import Clock, ClockType
from dcsteer_common.composition import ComposableNode
from dcsteer_bringup.container import HostedNode, _Status, host

class Steady(ComposableNode):
    def __init__(self, **options):
        super().__init__("steady", **options)
        self.ticks = 0
        self.create_timer(0.01, self.tick, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def tick(self):
        self.ticks += 1
        if self.ticks == 100:
            print("steady still ticking", flush=True)

class Faulty(ComposableNode):
    def __init__(self, **options):
        super().__init__("faulty", **options)
        self.create_timer(0.05, self.explode, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def explode(self):
        raise RuntimeError("a defect in a callback")

classes = {"steady": Steady, "faulty": Faulty}
policy = sys.argv[2]
nodes = [HostedNode(n, "test", n, ("--ros-args", "-r", f"__node:={n}"), policy) for n in ("steady", "faulty")]
sys.exit(host(nodes, {}, _Status(__import__("pathlib").Path(sys.argv[1])), resolve=lambda _p, e: classes[e]))
"""


@pytest.mark.graph
@pytest.mark.parametrize("policy", ["stop", "continue"])
def test_a_node_that_raises_in_a_shared_process_is_named_and_its_policy_applies(tmp_path: Path, policy: str) -> None:
    status = tmp_path / "status"
    host = subprocess.Popen([sys.executable, "-c", _RAISING_HOST, str(status), policy], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        if policy == "stop":
            output = host.communicate(timeout=60)[0]
        else:
            output = _read_until(host, "steady still ticking", 60)
            host.send_signal(signal.SIGINT)
            output += host.communicate(timeout=20)[0]
    finally:
        if host.poll() is None:
            os.killpg(host.pid, signal.SIGKILL)
    assert host.returncode == 1, output
    assert "[faulty] raised in a callback:" in output and "RuntimeError: a defect in a callback" in output
    assert "in explode" in output  # the traceback names the callback
    events = [yaml.safe_load(line) for line in status.read_text().splitlines()]
    assert {"node": "faulty", "event": "failed", "code": 1} in events
    assert {"node": "steady", "event": "stopped", "code": 0} in events
    assert ("steady still ticking" in output) == (policy == "continue")


_STUCK = """
import time
from dcsteer_common.node_main import install_stop_signal
install_stop_signal()
print("waiting", flush=True)
def stuck_in_teardown():
    while True:
        time.sleep(0.05)
stuck_in_teardown()
"""


def test_a_process_that_does_not_stop_shows_where_it_is_then_is_killed(tmp_path: Path) -> None:
    import io

    from dcsteer_bringup.launcher import STOP_GRACE_S, Graph, NodeProcess
    from dcsteer_bringup.profile import Profile

    stuck = subprocess.Popen([sys.executable, "-c", _STUCK], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             text=True, start_new_session=True)
    assert stuck.stdout is not None and stuck.stdout.readline().strip() == "waiting"
    said = io.StringIO()
    graph = Graph(Profile(tmp_path / "profile.yaml", "", ()), domain_id=int(os.environ["ROS_DOMAIN_ID"]), output=said)
    graph.nodes = [NodeProcess("stuck", (), stuck)]
    graph.stop()
    assert f"process stuck did not stop within {STOP_GRACE_S:g} s after SIGINT; its threads' stacks follow" \
        in said.getvalue()
    assert stuck.returncode == -signal.SIGKILL
    stacks = stuck.stdout.read()
    assert "(most recent call first)" in stacks and "stuck_in_teardown" in stacks, stacks


def test_process_options_reach_every_thread_of_the_process_also_those_started_before() -> None:
    """Linux sets affinity and policy per thread: the middleware's receive threads, started before the options
    are applied, must get them too, and a thread started later inherits them."""
    cpu = max(os.sched_getaffinity(0))  # on a machine of several CPUs, not where a thread runs by default
    script = f"""
import os, threading
from dcsteer_bringup.container import _apply_os_options
ready, done = threading.Event(), threading.Event()
seen = {{}}
def before():
    seen["tid"] = threading.get_native_id()
    ready.set()
    done.wait()
earlier = threading.Thread(target=before)
earlier.start()
ready.wait()
_apply_os_options({{"cpu_affinity": [{cpu}]}})
later = []
thread = threading.Thread(target=lambda: later.append(os.sched_getaffinity(0)))
thread.start(); thread.join()
print(sorted(os.sched_getaffinity(seen["tid"])), sorted(later[0]), sorted(os.sched_getaffinity(0)))
done.set()
"""
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60, check=True)
    assert result.stdout.splitlines()[-1] == f"[{cpu}] [{cpu}] [{cpu}]", result.stdout
    assert "CPU affinity" in result.stdout and "on 2 threads" in result.stdout


def test_the_collector_pauses_are_counted_per_generation_with_their_longest() -> None:
    import gc

    from dcsteer_bringup.container import CollectorPauses

    pauses = CollectorPauses()
    pauses("stop", {"generation": 2})  # a collection that began before the hook: not timed
    gc.callbacks.append(pauses)
    try:
        for _ in range(3):
            cycle: list[object] = []
            cycle.append(cycle)  # garbage only the collector frees
            del cycle
            gc.collect(2)
    finally:
        gc.callbacks.remove(pauses)
    figures = pauses.figures()
    assert figures["2"]["count"] >= 3  # the three asked for, and any the allocations started
    assert 0.0 < figures["2"]["max_ms"] <= figures["2"]["total_ms"]
    assert figures["2"]["total_ms"] == pytest.approx(sum(pauses.pauses[2]), abs=2e-3)
