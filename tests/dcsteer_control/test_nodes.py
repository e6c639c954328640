"""The control nodes as processes: NaN inputs never reach the pump, outputs keep the step's stamp."""

from __future__ import annotations

import math
import subprocess
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Clock

from dcsteer_bringup.profile import package_prefix
from dcsteer_common.config import share_path
from dcsteer_common.qos import CLOCK_QOS, COMMAND_QOS, DIAGNOSTICS_QOS, SENSOR_QOS
from dcsteer_msgs.msg import ActuatorState, PumpState, SteeringSetpoint, SwashPlateCommand, ValveCommand

pytestmark = pytest.mark.graph


def _node(executable: str, config: str, mode: str) -> subprocess.Popen[str]:
    files = [share_path("dcsteer_common", f"config/graph_{mode}.yaml"),
             share_path("dcsteer_common", "config/limits_single_rack.yaml"),
             share_path("dcsteer_control", f"config/{config}")]
    command = [str(package_prefix("dcsteer_control") / "lib/dcsteer_control" / executable), "--ros-args"]
    for path in files:
        command += ["--params-file", str(path)]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _stamped(msg: Any, step: int) -> Any:
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(step * 1_000_000, 1_000_000_000)
    return msg


def _said_until_answered(ros_node: Any, spin: Any, send: Any, answered: Any) -> bool:
    """Send a step's inputs, and again every 0.5 s (at most 30 s) until ``answered()``, as the plant says a
    step again: the node's output may not have matched the test's subscription when it first answers."""
    for _ in range(60):
        send()
        if spin(ros_node, answered, 0.5):
            return True
    return False


def test_steering_controller_holds_the_piston_on_nan_and_reports_it(ros_node: Any, spin: Any) -> None:
    node = _node("steering_controller", "arc_controller.yaml", "lockstep")
    betas: dict[int, float] = {}
    reports: list[str] = []
    ros_node.create_subscription(
        SwashPlateCommand, "/pump/swash_plate_command",
        lambda m: betas.__setitem__(m.header.stamp.sec * 1000 + m.header.stamp.nanosec // 1_000_000, m.beta),
        COMMAND_QOS)
    ros_node.create_subscription(DiagnosticArray, "/diagnostics",
                                 lambda m: reports.extend(s.message for s in m.status), DIAGNOSTICS_QOS)
    setpoint = ros_node.create_publisher(SteeringSetpoint, "/steering/setpoint", COMMAND_QOS)
    actuator = ros_node.create_publisher(ActuatorState, "/actuator/state", SENSOR_QOS)
    pump = ros_node.create_publisher(PumpState, "/pump/state", SENSOR_QOS)
    clock = ros_node.create_publisher(Clock, "/clock", CLOCK_QOS)  # lockstep: the node's timers run on it
    try:
        assert spin(ros_node, lambda: all(p.get_subscription_count() for p in (setpoint, actuator, pump))
                    and ros_node.count_publishers("/pump/swash_plate_command") > 0, 30.0)
        for step in range(200):
            position = math.nan if 100 <= step < 110 else 0.0

            def send(step: int = step, position: float = position) -> None:
                clock.publish(Clock(clock=_stamped(SteeringSetpoint(), step).header.stamp))
                setpoint.publish(_stamped(SteeringSetpoint(position_m=0.002), step))
                actuator.publish(_stamped(ActuatorState(position_m=position), step))
                pump.publish(_stamped(PumpState(beta=0.0, shaft_speed_rpm=1400.0), step))

            assert _said_until_answered(ros_node, spin, send, lambda s=step: s in betas), step
        for step in range(200, 1300, 50):  # on to the next 1 Hz diagnostics tick of sim time
            clock.publish(Clock(clock=_stamped(SteeringSetpoint(), step).header.stamp))
            spin(ros_node, lambda: False, 0.02)
        assert spin(ros_node, lambda: any(r.startswith("held: not_finite") for r in reports), 5.0), reports
    finally:
        node.terminate()
        node.communicate(timeout=20)
    assert all(math.isfinite(b) for b in betas.values())
    assert betas[99] != 0.0
    assert all(betas[s] == 0.0 for s in range(100, 110))  # no flow: the piston held where it is
    assert betas[110] != 0.0


def test_swash_plate_controller_answers_each_step_with_its_stamp(ros_node: Any, spin: Any) -> None:
    node = _node("swash_plate_controller", "swash_plate_controller.yaml", "lockstep")
    stamps: list[int] = []
    ros_node.create_subscription(
        ValveCommand, "/pump/valve_command",
        lambda m: stamps.append(m.header.stamp.sec * 1000 + m.header.stamp.nanosec // 1_000_000), COMMAND_QOS)
    command = ros_node.create_publisher(SwashPlateCommand, "/pump/swash_plate_command", COMMAND_QOS)
    pump = ros_node.create_publisher(PumpState, "/pump/state", SENSOR_QOS)
    try:
        assert spin(ros_node, lambda: command.get_subscription_count() and pump.get_subscription_count()
                    and ros_node.count_publishers("/pump/valve_command") > 0, 30.0)
        for step in (0, 1, 2, 3):
            def send(step: int = step) -> None:
                pump.publish(_stamped(PumpState(beta=0.1), step))  # arrival order must not matter
                command.publish(_stamped(SwashPlateCommand(beta=0.5), step))

            assert _said_until_answered(ros_node, spin, send, lambda s=step: s in stamps), stamps
    finally:
        node.terminate()
        node.communicate(timeout=20)
    # Each step answered with its own stamp, in order (a repeat of a step is answered again, not recomputed).
    assert sorted(set(stamps)) == [0, 1, 2, 3] and stamps == sorted(stamps)
