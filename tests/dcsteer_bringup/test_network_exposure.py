"""Nothing of the steering graph listens beyond this machine: every socket of its processes on loopback."""

from __future__ import annotations

import io
import ipaddress
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from dcsteer_bringup.launcher import Graph, GraphError
from dcsteer_bringup.profile import Profile
from dcsteer_common.dds import dds_environment

TCP_LISTEN = "0A"


def _address(hex_address: str) -> ipaddress.IPv4Address | ipaddress.IPv6Address:
    """An address of /proc/net/{udp,tcp}[6]: hex, each 32-bit word in the machine's (little-endian) order."""
    raw = bytes.fromhex(hex_address)
    words = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
    return ipaddress.ip_address(words)


def _tree(root: int) -> list[int]:
    """``root`` and every process descended from it, from /proc."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found, pending = [], [root]
    while pending:
        pid = pending.pop()
        found.append(pid)
        pending += children.get(pid, [])
    return found


def sockets_of(pids: list[int]) -> list[tuple[int, str, ipaddress.IPv4Address | ipaddress.IPv6Address, int, str]]:
    """(pid, protocol, local address, port, state) of every internet socket the processes hold."""
    found = []
    for pid in pids:
        try:
            inodes = {os.readlink(f"/proc/{pid}/fd/{fd}")[8:-1] for fd in os.listdir(f"/proc/{pid}/fd")
                      if os.readlink(f"/proc/{pid}/fd/{fd}").startswith("socket:[")}
        except OSError:  # the process ended meanwhile
            continue
        for protocol in ("udp", "udp6", "tcp", "tcp6"):
            try:
                lines = Path(f"/proc/{pid}/net/{protocol}").read_text().splitlines()[1:]
            except OSError:
                continue
            for line in lines:
                fields = line.split()
                if fields[9] in inodes:
                    address, port = fields[1].split(":")
                    found.append((pid, protocol, _address(address), int(port, 16), fields[3]))
    return found


def _on_loopback(address: ipaddress.IPv4Address | ipaddress.IPv6Address) -> bool:
    mapped = address.ipv4_mapped if isinstance(address, ipaddress.IPv6Address) else None
    return address.is_loopback or (mapped is not None and mapped.is_loopback)


@pytest.mark.graph
@pytest.mark.parametrize("options", [[], ["--plant", "can", "--ros-interface", "127.0.0.1"]],
                         ids=["simulated plant", "CAN bridge, loopback named"])
def test_every_socket_of_a_running_sim_is_on_loopback(tmp_path: Path, options: list[str]) -> None:
    sim = subprocess.Popen(
        [sys.executable, "-m", "dcsteer_bringup.cli", "sim", "--duration", "60", *options,
         "--out", str(tmp_path / "run")],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
    )
    seen: list[str] = []
    try:
        assert sim.stdout is not None
        for line in sim.stdout:  # the plant steps: every participant has discovered the others
            seen.append(line)
            if "[plant]: simulated" in line:
                break
        assert "[plant]: simulated" in seen[-1], "".join(seen)[-3000:]
        processes = _tree(sim.pid)
        sockets = sockets_of(processes)
        sim.send_signal(signal.SIGINT)
        output = "".join(seen) + sim.communicate(timeout=60)[0]
    finally:
        if sim.poll() is None:
            os.killpg(sim.pid, signal.SIGKILL)
    assert len(processes) >= 4, processes
    assert "neither authenticated nor encrypted" not in output
    outside = [s for s in sockets if not _on_loopback(s[2])]
    assert not outside, outside
    # Not vacuous: the UDP sockets of each process of the graph were read (the chain, the supervisor, the
    # recorder, and with --plant can the truck), and the simulated bus's server.
    graph_processes = 4 if "can" in options else 3
    assert len({pid for pid, protocol, *_ in sockets if protocol == "udp"}) >= graph_processes, sockets
    if "can" in options:
        assert any(p == "tcp" and state == TCP_LISTEN for _, p, _, _, state in sockets), sockets


def test_another_interface_is_said_to_be_unprotected_and_given_to_every_process(
        tmp_path: Path, external_address: str) -> None:
    """Only the graph's set-up is looked at: no process starts, so nothing is sent on that interface."""
    address = external_address
    output = io.StringIO()
    graph = Graph(Profile(tmp_path / "profile.yaml", "", ()), output=output, ros_interface=address)
    try:
        environment = graph.environment()
        profile = Path(environment["FASTRTPS_DEFAULT_PROFILES_FILE"])
        assert f"<address>{address}</address>" in profile.read_text()
        assert environment["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    finally:
        graph.stop()
    assert output.getvalue() == (f"[dcsteer launch] warning: the graph is reachable on {address}: its DDS traffic is "
                                 "neither authenticated nor encrypted (no DDS Security in these wheels; "
                                 "docs/security.md)\n")
    assert not profile.exists()  # the launcher's files go with the graph


def test_loopback_named_explicitly_changes_nothing_and_a_foreign_address_is_refused(tmp_path: Path) -> None:
    output = io.StringIO()
    graph = Graph(Profile(tmp_path / "profile.yaml", "", ()), output=output, ros_interface="127.0.0.1")
    try:
        assert {k: graph.environment()[k] for k in dds_environment()} == dds_environment()
    finally:
        graph.stop()
    assert output.getvalue() == ""
    with pytest.raises(GraphError, match=re.escape("--ros-interface 198.51.100.7: not an address of this machine")):
        Graph(Profile(tmp_path / "profile.yaml", "", ()), ros_interface="198.51.100.7")
    refused = subprocess.run([sys.executable, "-m", "dcsteer_bringup.cli", "sim", "--ros-interface", "198.51.100.7",
                              "--out", str(tmp_path / "run")], capture_output=True, text=True, check=False)
    assert refused.returncode == 2 and "not an address of this machine" in refused.stderr, refused.stderr
    assert not (tmp_path / "run").exists()
