"""The CAN bridge against the simulated truck on its bus: topics both ways, bad frames counted, watchdog."""

from __future__ import annotations

import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import can
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray

from dcsteer_common.config import share_path
from dcsteer_common.qos import COMMAND_QOS, DIAGNOSTICS_QOS, SENSOR_QOS
from dcsteer_msgs.msg import ChargePumpCommand, PumpState, ValveCommand, VehicleState
from dcsteer_plant.can_bus import free_port
from dcsteer_tools.profile import package_prefix

pytestmark = pytest.mark.graph


def _node(tmp_path: Path, executable: str, files: list[Path], parameters: dict[str, Any]) -> subprocess.Popen[str]:
    node_name = "plant" if executable == "truck_can_sim" else "can_bridge"
    run_file = tmp_path / f"{executable}.yaml"
    run_file.write_text(yaml.safe_dump({node_name: {"ros__parameters": parameters}}))
    command = [str(package_prefix("dcsteer_plant") / f"lib/dcsteer_plant/{executable}"), "--ros-args"]
    for path in [share_path("dcsteer_common", "config/graph_realtime.yaml"), *files, run_file]:
        command += ["--params-file", str(path)]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


@pytest.fixture
def truck_and_bridge(tmp_path: Path) -> Iterator[str]:
    """The truck serving its bus on a free port and the bridge on it; yields the bus's URL."""
    port = free_port()
    config = share_path("dcsteer_plant", "config")
    truck = _node(tmp_path, "truck_can_sim",
                  [config / "fl60_truck.yaml", config / "actuator_single_rack.yaml", config / "simulation.yaml",
                   config / "can_truck.yaml"],
                  {"sim": {"duration_s": 60.0, "wait_for_subscribers_s": 0.0, "lockstep_inputs": "",
                           "scenario": "sinusoid", "speed_m_s": 0.0, "amplitude_rad": 0.0},
                   "can_server": {"port": port}})
    bridge = _node(tmp_path, "can_bridge", [config / "can_bridge.yaml"],
                   {"can": {"interface": "remote", "channel": f"ws://127.0.0.1:{port}/"}})
    try:
        yield f"ws://127.0.0.1:{port}/"
    finally:
        for process in (bridge, truck):
            process.terminate()
        outputs = [p.communicate(timeout=20)[0] for p in (bridge, truck)]
        for process, output in zip((bridge, truck), outputs, strict=True):
            assert process.returncode == 0, output[-3000:]


def test_the_bridge_carries_the_truck_both_ways_and_counts_bad_frames(
        truck_and_bridge: str, ros_node: Any, spin: Any) -> None:
    reports: list[str] = []
    betas: list[float] = []
    speeds: list[float] = []

    def on_diagnostics(msg: DiagnosticArray) -> None:
        reports.extend(f"{s.name}: {s.message} {[(v.key, v.value) for v in s.values]}" for s in msg.status)

    ros_node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, DIAGNOSTICS_QOS)
    ros_node.create_subscription(PumpState, "/pump/state", lambda m: betas.append(m.beta), SENSOR_QOS)
    ros_node.create_subscription(VehicleState, "/vehicle/state", lambda m: speeds.append(m.speed_m_s), SENSOR_QOS)
    valve = ros_node.create_publisher(ValveCommand, "/pump/valve_command", COMMAND_QOS)
    charge_pump = ros_node.create_publisher(ChargePumpCommand, "/pump/charge_pump_command", COMMAND_QOS)
    assert spin(ros_node, lambda: len(betas) > 100 and len(speeds) > 10 and valve.get_subscription_count() > 0,
                30.0), reports[-5:]
    # Frames to topics: the truck stands (speed 0 m/s) with the swash plate centred.
    assert all(abs(s) < 0.2 for s in speeds), [s for s in speeds if abs(s) >= 0.2][:5]
    assert abs(betas[-1]) < 0.05

    # Topics to frames: a valve voltage strokes the swash plate over the bus; 1 kHz keeps the watchdog fed.
    def command() -> None:
        valve.publish(ValveCommand(voltage_v=4.0))
        charge_pump.publish(ChargePumpCommand(speed_rpm=4562.0))  # appendix A.5: the charge flow moves the plate

    timer = ros_node.create_timer(0.001, command)
    assert spin(ros_node, lambda: betas[-1] > 0.5, 10.0), betas[-5:]
    timer.cancel()
    ros_node.destroy_timer(timer)
    # The valve's frames stop, the charge pump's go on: the watchdog's 0 V stops the stroke short of the end,
    # where the last 4 V held would have driven it.
    ros_node.create_timer(0.001, lambda: charge_pump.publish(ChargePumpCommand(speed_rpm=4562.0)))
    assert spin(ros_node, lambda: any("command frames stopped (valve); safe value applied" in r for r in reports),
                10.0), reports[-5:]
    held = betas[-1]
    count = len(betas)
    assert spin(ros_node, lambda: len(betas) > count + 500, 10.0)
    assert held < 0.9 and max(betas[count:]) < held + 0.02, (held, max(betas[count:]))

    # Out of range on the topic: the bridge refuses it by name and sends nothing.
    valve.publish(ValveCommand(voltage_v=55.0))
    assert spin(ros_node, lambda: any("refused /pump/valve_command: CAN frame ValveCommand: voltage_v = 55.0 "
                                      "refused, allowed -10..10" in r for r in reports), 10.0), reports[-5:]

    # Malformed frames from a third node on the bus: both ends count them and keep going.
    injector = can.Bus(interface="remote", channel=truck_and_bridge)
    try:
        injector.send(can.Message(arbitration_id=0x7FF, is_extended_id=False, data=b"\x01\x02"))
        injector.send(can.Message(arbitration_id=0x100, is_extended_id=False, is_fd=True, data=b"\x00" * 8))
        # 5 V for the valve in 3 bytes instead of 2: with the charge pump running it would stroke the plate.
        injector.send(can.Message(arbitration_id=0x80, is_extended_id=False, is_fd=True, data=b"\x88\x13\x00"))
    finally:
        injector.shutdown()
    before = betas[-1]
    count = len(betas)
    # The bridge reads only the truck's identifiers (the wrong-length ActuatorState); the truck sees all three.
    assert spin(ros_node, lambda: any("/can_bridge" in r and "('malformed CAN frame', '1')" in r for r in reports)
                and any("/plant" in r and "('malformed CAN frame', '3')" in r for r in reports), 10.0), reports[-5:]
    # The truck dropped the malformed valve frame: the swash plate did not move.
    assert spin(ros_node, lambda: len(betas) > count + 200, 10.0)
    assert max(betas[count:]) < before + 0.02
