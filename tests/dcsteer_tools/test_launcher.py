"""The launcher: separate processes, readiness, clean stop, culprits, bad profiles."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

from dcsteer_tools.profile import ProfileError, load_profile

REPO = Path(__file__).resolve().parents[2]
RELAY = {"package": "dcsteer_tools", "executable": "topic_relay"}


def _write(tmp_path: Path, document: Any, name: str = "profile.yaml") -> Path:
    path = tmp_path / name
    path.write_text(document if isinstance(document, str) else yaml.safe_dump(document))
    return path


def _launch(*args: str) -> subprocess.Popen[str]:
    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID", None)  # the launcher must reserve its own
    return subprocess.Popen(
        [sys.executable, "-m", "dcsteer_tools.cli", "launch", *args],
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
def test_profile_starts_separate_processes_and_stops_on_sigint_within_5_s() -> None:
    launcher = _launch("relay_chain")
    try:
        output = _read_until(launcher, "ready: 3 node(s) up", 30)
        pids = _node_pids(launcher)
        assert len(pids) == 3, output
        assert len(set(pids)) == 3
        assert "ROS_DOMAIN_ID=" in output
        started = time.monotonic()
        launcher.send_signal(signal.SIGINT)
        rest = launcher.communicate(timeout=10)[0]
        assert time.monotonic() - started < 5.0
        assert launcher.returncode == 0, rest
        assert "stopped cleanly" in rest
        assert not [pid for pid in pids if _alive(pid)]
    finally:
        if launcher.poll() is None:
            os.killpg(launcher.pid, signal.SIGKILL)


@pytest.mark.graph
@pytest.mark.parametrize(("bad_parameters", "said"), [
    ({"depth": 5000}, ("depth", "5000", "1000")),  # which parameter, which value, which range
    ({"depht": 5}, ("has no parameter 'depht': misspelt",)),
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
    assert launcher.returncode == 1
    assert "node bad_relay exited with code" in output
    assert "failed: bad_relay" in output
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
        ({"nodes": [{"name": "x", "package": "dcsteer_tools", "executable": "no_such_exe"}]},
         "nodes[0] (x): package 'dcsteer_tools' has no executable 'no_such_exe' (it has: "),
        ({"nodes": [{"name": "x", **RELAY, "parameters": ["missing.yaml"]}]},
         "nodes[0] (x): parameter file 'missing.yaml' not found"),
        ({"nodes": [{"name": "twin", **RELAY}, {"name": "twin", **RELAY}]},
         "nodes[1] and nodes[0] are both named '/twin'"),
        ({"nodes": [{"name": "x", **RELAY, "colour": "red"}]}, "nodes[0] (x): unknown key(s) colour"),
        ({"nodes": [{"name": "9lives", **RELAY}]}, "name '9lives' is not a valid ROS node name"),
        ({"nodes": []}, "'nodes' must be a non-empty list"),
        ({"on_node_exit": "panic", "nodes": [{"name": "x", **RELAY}]}, "on_node_exit 'panic' must be one of"),
        ("nodes: [name: x\n  package: y", "not valid YAML"),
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
