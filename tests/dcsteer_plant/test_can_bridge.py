"""The CAN bridge against the simulated truck on its bus: topics both ways, bad frames counted, watchdog,
a bus that goes and comes back, lockstep commands filed under the step they answer."""

from __future__ import annotations

import math
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import can
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray

from dcsteer_bringup.profile import package_prefix
from dcsteer_common.config import share_path
from dcsteer_common.limits import limits_file
from dcsteer_common.qos import COMMAND_QOS, DIAGNOSTICS_QOS, SENSOR_QOS
from dcsteer_msgs.msg import ChargePumpCommand, PumpState, ValveCommand, VehicleState
from dcsteer_plant.can_bus import free_port
from dcsteer_plant.can_codec import CanCodec, default_dbc_path

pytestmark = pytest.mark.graph


CONFIG = share_path("dcsteer_plant", "config")


def _node(tmp_path: Path, executable: str, files: list[Path], parameters: dict[str, Any],
          mode: str = "realtime") -> subprocess.Popen[str]:
    node_name = "can_bridge" if executable == "can_bridge" else "plant"
    run_file = tmp_path / f"{executable}-{len(list(tmp_path.glob(f'{executable}-*.yaml')))}.yaml"
    run_file.write_text(yaml.safe_dump({node_name: {"ros__parameters": parameters}}))
    command = [str(package_prefix("dcsteer_plant") / f"lib/dcsteer_plant/{executable}"), "--ros-args"]
    for path in [share_path("dcsteer_common", f"config/graph_{mode}.yaml"), *files, run_file]:
        command += ["--params-file", str(path)]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


#: The simulated truck, standing still with the handwheel at rest.
TRUCK_FILES = [CONFIG / "fl60_truck.yaml", CONFIG / "actuator_single_rack.yaml", CONFIG / "simulation.yaml"]
STANDING = {"duration_s": 60.0, "wait_for_subscribers_s": 0.0, "lockstep_inputs": "", "scenario": "sinusoid",
            "speed_m_s": 0.0, "amplitude_rad": 0.0}


def _truck(tmp_path: Path, port: int, mode: str = "realtime", **sim: Any) -> subprocess.Popen[str]:
    """The simulated truck on its bus."""
    return _node(tmp_path, "truck_can_sim", [*TRUCK_FILES, CONFIG / "can_truck.yaml"],
                 {"sim": {**STANDING, **sim}, "can_server": {"port": port}}, mode)


def _bridge(tmp_path: Path, port: int, **can_parameters: Any) -> subprocess.Popen[str]:
    return _node(tmp_path, "can_bridge", [limits_file("single_rack"), CONFIG / "can_bridge.yaml",
                                          CONFIG / "front_silence.yaml"],
                 {"can": {"interface": "remote", "channel": f"ws://127.0.0.1:{port}/", **can_parameters}})


def _end(*processes: subprocess.Popen[str]) -> None:
    """SIGTERM each; every one must end cleanly (code 0)."""
    for process in processes:
        process.terminate()
    for process in processes:
        output = process.communicate(timeout=20)[0]
        assert process.returncode == 0, output[-3000:]


def _diagnostics(ros_node: Any) -> list[str]:
    reports: list[str] = []

    def on_diagnostics(msg: DiagnosticArray) -> None:
        reports.extend(f"{s.name}: {s.message} {[(v.key, v.value) for v in s.values]}" for s in msg.status)

    ros_node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, DIAGNOSTICS_QOS)
    return reports


def _values(reports: list[str], node: str, key: str) -> list[int]:
    """The value of ``key`` in each of ``node``'s reports that has it."""
    marker = f"('{key}', '"
    return [int(r.split(marker)[1].split("'")[0]) for r in reports if r.startswith(node) and marker in r]


def _now(ros_node: Any, msg: Any) -> Any:
    """``msg`` stamped now: a command answers the sensor data of now (the bridge drops a stale one)."""
    msg.header.stamp = ros_node.get_clock().now().to_msg()
    return msg


@pytest.fixture
def truck_and_bridge(tmp_path: Path) -> Iterator[str]:
    """The truck serving its bus on a free port and the bridge on it; yields the bus's URL."""
    port = free_port()
    truck = _truck(tmp_path, port)
    bridge = _bridge(tmp_path, port)
    try:
        yield f"ws://127.0.0.1:{port}/"
    finally:
        _end(bridge, truck)


def test_the_bridge_carries_the_truck_both_ways_and_counts_bad_frames(
        truck_and_bridge: str, ros_node: Any, spin: Any) -> None:
    reports = _diagnostics(ros_node)
    betas: list[float] = []
    speeds: list[float] = []
    ros_node.create_subscription(PumpState, "/pump/state", lambda m: betas.append(m.beta), SENSOR_QOS)
    ros_node.create_subscription(VehicleState, "/vehicle/state", lambda m: speeds.append(m.speed_m_s), SENSOR_QOS)
    valve = ros_node.create_publisher(ValveCommand, "/pump/valve_command", COMMAND_QOS)
    charge_pump = ros_node.create_publisher(ChargePumpCommand, "/pump/charge_pump_command", COMMAND_QOS)
    assert spin(ros_node, lambda: len(betas) > 100 and sum(map(math.isfinite, speeds)) > 10
                and valve.get_subscription_count() > 0, 30.0), reports[-5:]
    # Frames to topics: the truck stands (speed 0 m/s) with the swash plate centred. The speed (CCVS1, 100 ms)
    # is NaN before its first frame came, and afterwards only while a stalled truck let it go stale (counted).
    first = next(i for i, s in enumerate(speeds) if math.isfinite(s))
    assert all(abs(s) < 0.2 for s in speeds[first:] if math.isfinite(s)), speeds[first:][:20]
    if not all(map(math.isfinite, speeds[first:])):
        assert spin(ros_node, lambda: any("stale CCVS1 in /vehicle/state" in r for r in reports), 5.0), reports[-5:]
    assert abs(betas[-1]) < 0.05

    # Topics to frames: a valve voltage strokes the swash plate over the bus; 1 kHz keeps the watchdog fed.
    def command() -> None:
        valve.publish(_now(ros_node, ValveCommand(voltage_v=4.0)))
        # Appendix A.5: the charge flow moves the plate.
        charge_pump.publish(_now(ros_node, ChargePumpCommand(speed_rpm=4562.0)))

    timer = ros_node.create_timer(0.001, command)
    assert spin(ros_node, lambda: betas[-1] > 0.5, 30.0), betas[-5:]
    timer.cancel()
    ros_node.destroy_timer(timer)
    seen = len(reports)
    stopped = "command frames stopped (valve); safe value applied"
    stops_before = max(_values(reports, "/plant", stopped), default=0)
    # The valve's frames stop, the charge pump's go on: the watchdog parks the valve and the I/O module takes
    # the plate back to neutral, where the last 4 V held would have driven it to its stop.
    # A loaded bridge's backlog of 4 V commands is stale by then, and dropped, so it cannot restart the stroke.
    ros_node.create_timer(0.001, lambda: charge_pump.publish(_now(ros_node, ChargePumpCommand(speed_rpm=4562.0))))
    assert spin(ros_node, lambda: max(_values(reports[seen:], "/plant", stopped), default=0) > stops_before,
                60.0), reports[-5:]
    # At rest (200 samples within 1 %), then held there.
    assert spin(ros_node, lambda: len(betas) > 200 and max(betas[-200:]) - min(betas[-200:]) < 0.01, 20.0), \
        betas[-5:]
    held = betas[-1]
    count = len(betas)
    assert spin(ros_node, lambda: len(betas) > count + 500, 10.0)
    assert abs(held) < 0.05 and max(map(abs, betas[count:])) < 0.05, (held, max(betas[count:]))

    # Out of range on the topic: the bridge refuses it by name and sends nothing. Sent until one is handled
    # while fresh: a loaded bridge counts a late one as stale before it looks at its value.
    out_of_range = ros_node.create_timer(0.01, lambda: valve.publish(_now(ros_node, ValveCommand(voltage_v=55.0))))
    assert spin(ros_node, lambda: any("refused /pump/valve_command: CAN frame ValveCommand: voltage_v = 55.0 "
                                      "refused, allowed -10..10" in r for r in reports), 10.0), reports[-5:]
    out_of_range.cancel()
    ros_node.destroy_timer(out_of_range)
    # Stale: 4 V that answers sensor data of 100 s ago is dropped and counted by topic, no valve frame goes out,
    # and the plate does not move.
    def stale() -> None:
        late = _now(ros_node, ValveCommand(voltage_v=4.0))
        late.header.stamp.sec -= 100
        valve.publish(late)

    def dropped() -> int:
        return max(_values(reports, "/can_bridge", "stale /pump/valve_command dropped"), default=0)

    def valve_frames() -> list[int]:
        return _values(reports, "/can_bridge", "frames sent (ValveCommand)")

    # The baseline: two reports alike, so no frame of before is still on its way.
    assert spin(ros_node, lambda: len(valve_frames()) >= 2 and valve_frames()[-1] == valve_frames()[-2], 20.0)
    sent_before = valve_frames()[-1]
    stale_timer = ros_node.create_timer(0.001, stale)
    before, count, dropped_before = betas[-1], len(betas), dropped()
    assert spin(ros_node, lambda: len(betas) > count + 500 and dropped() > dropped_before + 100, 20.0), \
        [r for r in reports if r.startswith("/can_bridge")][-3:]
    stale_timer.cancel()
    assert valve_frames()[-1] == sent_before
    assert max(betas[count:]) < before + 0.02, (before, max(betas[count:]))

    # Malformed frames from a third node on the bus: both ends count them and keep going.
    injector = can.Bus(interface="remote", channel=truck_and_bridge)
    try:
        injector.send(can.Message(arbitration_id=0x7FF, is_extended_id=False, data=b"\x01\x02"))
        injector.send(can.Message(arbitration_id=0x100, is_extended_id=False, is_fd=True, data=b"\x00" * 8))
        # 5 V for the valve in 3 bytes instead of 5: with the charge pump running it would stroke the plate.
        injector.send(can.Message(arbitration_id=0x80, is_extended_id=False, is_fd=True, data=b"\x88\x13\x00"))
        # 5 V in a whole frame whose E2E CRC is wrong: the truck's I/O module must not act on it either.
        forged = bytearray(CanCodec(default_dbc_path()).encode("ValveCommand", {"voltage_v": 5.0}).data)
        forged[2] ^= 0xFF
        injector.send(can.Message(arbitration_id=0x80, is_extended_id=False, is_fd=True, data=bytes(forged)))
    finally:
        injector.shutdown()
    before = betas[-1]
    count = len(betas)
    # The bridge reads only the truck's identifiers (the wrong-length ActuatorState); the truck sees all three.
    assert spin(ros_node, lambda: any("/can_bridge" in r and "('malformed CAN frame', '1')" in r for r in reports)
                and any("/plant" in r and "('malformed CAN frame', '3')" in r for r in reports)
                and any("/plant" in r and "('E2E wrong CRC (ValveCommand)', '1')" in r for r in reports), 10.0), \
        reports[-5:]
    # The truck dropped the malformed and the forged valve frames: the swash plate did not move.
    assert spin(ros_node, lambda: len(betas) > count + 200, 10.0)
    assert max(betas[count:]) < before + 0.02


def test_a_j1939_group_passes_the_bus_filter_from_any_address_and_pinned_addresses_refuse_the_others(
        tmp_path: Path, ros_node: Any, spin: Any) -> None:
    """CCVS1 pinned to the engine's address 0x00: the same PGN from 0x03 at priority 3 reaches the bridge (its bus
    filter is by PGN) and is counted by group and address; the truck's own CCVS1 goes on to /vehicle/state."""
    port = free_port()
    truck = _truck(tmp_path, port)
    bridge = _bridge(tmp_path, port, accepted_sources="CCVS1:0x00")
    reports = _diagnostics(ros_node)
    speeds: list[float] = []
    ros_node.create_subscription(VehicleState, "/vehicle/state", lambda m: speeds.append(m.speed_m_s), SENSOR_QOS)
    try:
        assert spin(ros_node, lambda: len(speeds) > 10, 30.0), reports[-5:]
        injector = can.Bus(interface="remote", channel=f"ws://127.0.0.1:{port}/")
        try:
            for _ in range(3):
                injector.send(can.Message(arbitration_id=0x0CFEF103, is_extended_id=True, data=b"\xff" * 8))
        finally:
            injector.shutdown()
        key = "source address not accepted (CCVS1 from 0x03)"
        assert spin(ros_node, lambda: any(r.startswith("/can_bridge") and f"('{key}', '3')" in r for r in reports),
                    10.0), [r for r in reports if r.startswith("/can_bridge")][-3:]
        count = len(speeds)
        assert spin(ros_node, lambda: len(speeds) > count + 10, 10.0)
        # NaN only while a stalled truck let its 100 ms CCVS1 go stale, and then counted.
        later = speeds[count:]
        assert all(abs(s) < 0.2 for s in later if math.isfinite(s)) and any(map(math.isfinite, later)), later[:20]
        if not all(map(math.isfinite, later)):
            assert spin(ros_node, lambda: any("stale CCVS1 in /vehicle/state" in r for r in reports), 5.0), \
                reports[-5:]
    finally:
        _end(bridge, truck)


def test_a_bus_that_never_opens_ends_the_bridge_with_the_reason_and_its_node_runs_meanwhile(
        tmp_path: Path, ros_node: Any, spin: Any) -> None:
    """The bus is opened by the receive thread: the node reports while it waits, then ends with code 2."""
    reports = _diagnostics(ros_node)
    port = free_port()  # nothing serves it
    bridge = _bridge(tmp_path, port, open_timeout_s=4.0, wait_for_subscribers_s=0.0)
    try:
        assert spin(ros_node, lambda: any(r.startswith("/can_bridge") and "frames received" in r for r in reports),
                    30.0), reports[-5:]
        output = bridge.communicate(timeout=30)[0]
    finally:
        if bridge.poll() is None:
            bridge.kill()
    assert bridge.returncode == 2, output[-3000:]
    assert f"refused to start: parameters 'can.*': cannot open CAN bus remote:ws://127.0.0.1:{port}/" in output


@pytest.fixture
def plant_on_topics(tmp_path: Path) -> Iterator[str]:
    """The simulated plant on the graph's topics, which stands for the bridge and the truck in one."""
    plant = _node(tmp_path, "truck_sim", [*TRUCK_FILES, CONFIG / "front_silence.yaml"], {"sim": STANDING})
    try:
        yield "topics"
    finally:
        _end(plant)


@pytest.mark.parametrize(("plant", "silencer"), [("truck_and_bridge", "/can_bridge"), ("plant_on_topics", "/plant")])
def test_a_front_the_supervisor_declared_lost_is_parked_while_the_supervisor_is_heard(
        plant: str, silencer: str, request: Any, ros_node: Any, spin: Any) -> None:
    """The supervisor steering by the rear axle (REAR_AXLE): the valve is parked and the plate held at neutral
    under 4 V commands (behind the bridge: no valve frame goes out, the truck's watchdog parks it); once the
    supervisor's commands stop, the front drives again and the silencer says why. The same on either plant."""
    request.getfixturevalue(plant)
    from dcsteer_msgs.msg import RearAxleCommand

    reports = _diagnostics(ros_node)
    betas: list[float] = []
    ros_node.create_subscription(PumpState, "/pump/state", lambda m: betas.append(m.beta), SENSOR_QOS)
    valve = ros_node.create_publisher(ValveCommand, "/pump/valve_command", COMMAND_QOS)
    charge_pump = ros_node.create_publisher(ChargePumpCommand, "/pump/charge_pump_command", COMMAND_QOS)
    rear_axle = ros_node.create_publisher(RearAxleCommand, "/rear_axle/command", COMMAND_QOS)
    assert spin(ros_node, lambda: len(betas) > 100 and valve.get_subscription_count() > 0
                and rear_axle.get_subscription_count() > 0, 30.0), reports[-5:]
    heartbeat = ros_node.create_timer(0.01, lambda: rear_axle.publish(_now(ros_node, RearAxleCommand(active=True))))

    def command() -> None:
        valve.publish(_now(ros_node, ValveCommand(voltage_v=4.0)))
        charge_pump.publish(_now(ros_node, ChargePumpCommand(speed_rpm=4562.0)))

    ros_node.create_timer(0.001, command)

    def silenced() -> int:
        return max(_values(reports, silencer, "front valve commands silenced"), default=0)

    assert spin(ros_node, lambda: silenced() > 500, 30.0), [r for r in reports if r.startswith(silencer)][-3:]
    assert any("front silenced: the supervisor has the truck" in r for r in reports)
    count = len(betas)
    assert spin(ros_node, lambda: len(betas) > count + 500, 10.0)
    assert max(abs(b) for b in betas[count:]) < 0.05, max(betas[count:])  # 4 V never reached the valve
    heartbeat.cancel()  # a dead supervisor: the front must not stay silenced
    assert spin(ros_node, lambda: any("supervisor silent while the front is lost: the front drives" in r
                                      for r in reports), 10.0), reports[-5:]
    assert spin(ros_node, lambda: betas[-1] > 0.3, 30.0), betas[-5:]


def test_the_bridge_reopens_a_bus_that_went_away(tmp_path: Path, ros_node: Any, spin: Any) -> None:
    port = free_port()
    reports = _diagnostics(ros_node)
    betas: list[float] = []
    ros_node.create_subscription(PumpState, "/pump/state", lambda m: betas.append(m.beta), SENSOR_QOS)
    first = _truck(tmp_path, port)
    bridge = _bridge(tmp_path, port)
    second = None
    try:
        assert spin(ros_node, lambda: len(betas) > 100, 30.0), reports[-5:]
        _end(first)  # the bus's server goes with the truck
        assert spin(ros_node, lambda: any("/can_bridge" in r and "CAN bus lost" in r for r in reports), 10.0)
        count = len(betas)
        second = _truck(tmp_path, port)
        assert spin(ros_node, lambda: any("('CAN bus reopened', '1')" in r for r in reports), 30.0), reports[-5:]
        assert spin(ros_node, lambda: len(betas) > count + 100, 10.0)
        # Commands reach the new truck too: the valve and the charge pump stroke its swash plate.
        valve = ros_node.create_publisher(ValveCommand, "/pump/valve_command", COMMAND_QOS)
        charge_pump = ros_node.create_publisher(ChargePumpCommand, "/pump/charge_pump_command", COMMAND_QOS)

        def command() -> None:
            valve.publish(_now(ros_node, ValveCommand(voltage_v=4.0)))
            charge_pump.publish(_now(ros_node, ChargePumpCommand(speed_rpm=4562.0)))

        ros_node.create_timer(0.001, command)
        assert spin(ros_node, lambda: betas[-1] > 0.3, 10.0), betas[-5:]
    finally:
        _end(*(p for p in (bridge, second) if p is not None))


def test_lockstep_commands_count_for_the_step_the_bridge_names(tmp_path: Path, ros_node: Any, spin: Any) -> None:
    """A command tagged with another step does not answer the truck's step 0; one tagged 0 does."""
    from rosgraph_msgs.msg import Clock

    from dcsteer_common.qos import CLOCK_QOS
    from dcsteer_plant.can_bus import to_message
    from dcsteer_plant.can_codec import SIMULATION_COMMAND_STEP

    port = free_port()
    clock_ns: list[int] = []
    ros_node.create_subscription(Clock, "/clock", lambda m: clock_ns.append(
        m.clock.sec * 1_000_000_000 + m.clock.nanosec), CLOCK_QOS)
    truck = _truck(tmp_path, port, "lockstep", lockstep_inputs="valve", startup_timeout_s=60.0)
    codec = CanCodec(default_dbc_path())
    try:
        assert spin(ros_node, lambda: len(clock_ns) > 0, 30.0)  # step 0, said again while nobody answers
        injector = can.Bus(interface="remote", channel=f"ws://127.0.0.1:{port}/")
        try:
            def answer(step: int) -> None:
                for name, fields in ((SIMULATION_COMMAND_STEP, {"step": float(step)}), ("ValveCommand",
                                                                                      {"voltage_v": 0.0})):
                    injector.send(to_message(codec.encode(name, fields)))

            answer(5)
            assert not spin(ros_node, lambda: max(clock_ns) > 0, 1.5)  # still waiting for step 0's valve
            answer(0)
            assert spin(ros_node, lambda: max(clock_ns) >= 1_000_000, 5.0)  # step 0 answered: on to step 1
        finally:
            injector.shutdown()
    finally:
        _end(truck)
