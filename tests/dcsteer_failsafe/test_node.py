"""The supervisor node as a process: in real time it decides by its watchdog when the steering controller stops;
in lockstep its first answer waits for a reader of each of its outputs."""

from __future__ import annotations

import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray

from dcsteer_bringup.profile import package_prefix
from dcsteer_common.config import share_path
from dcsteer_common.graph_node import FIRST_ANSWER_HOLD_MAX_S
from dcsteer_common.qos import COMMAND_QOS, DIAGNOSTICS_QOS, SENSOR_QOS, STATUS_QOS
from dcsteer_msgs.msg import (
    ActuatorState,
    ClutchCommand,
    ControllerState,
    FailSafeStatus,
    PumpState,
    RearAxleCommand,
    RearAxleState,
    SteeringSetpoint,
    ValveCommand,
    VehicleState,
    YawMomentRequest,
)

pytestmark = pytest.mark.graph


def _supervisor(mode: str, *extra_files: Path) -> subprocess.Popen[str]:
    files = [share_path("dcsteer_common", f"config/graph_{mode}.yaml"),
             share_path("dcsteer_common", "config/limits_single_rack.yaml"),
             share_path("dcsteer_failsafe", "config/failsafe_supervisor.yaml"), *extra_files]
    command = [str(package_prefix("dcsteer_failsafe") / "lib/dcsteer_failsafe/failsafe_supervisor"), "--ros-args"]
    for path in files:
        command += ["--params-file", str(path)]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


@dataclass
class _WatchedSupervisor:
    """What a real-time supervisor said (its status, rear-axle commands, /diagnostics keys) while the test sent
    it a moving truck's inputs at 100 Hz, the front's (controller state, valve command) only while ``front``."""

    statuses: list[FailSafeStatus] = field(default_factory=list)
    rear: list[RearAxleCommand] = field(default_factory=list)
    reports: list[str] = field(default_factory=list)
    front: bool = True


@contextmanager
def _supervisor_fed_a_moving_truck(ros_node: Any, spin: Any, tmp_path: Path,
                                   front: bool) -> Iterator[_WatchedSupervisor]:
    # The test's timer stalls on a loaded machine: inputs count as fresh for 0.5 s, not 5 ms.
    slack = tmp_path / "slack.yaml"
    slack.write_text("/**:\n  ros__parameters:\n    limits:\n      input_timeout_s: 0.5\n")
    node = _supervisor("realtime", slack)
    watched = _WatchedSupervisor(front=front)
    ros_node.create_subscription(FailSafeStatus, "/failsafe/status", watched.statuses.append, STATUS_QOS)
    ros_node.create_subscription(RearAxleCommand, "/rear_axle/command", watched.rear.append, COMMAND_QOS)
    ros_node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: watched.reports.extend(
        v.key for s in m.status for v in s.values), DIAGNOSTICS_QOS)
    publishers = {
        "state": ros_node.create_publisher(ControllerState, "/steering/controller_state", SENSOR_QOS),
        "valve": ros_node.create_publisher(ValveCommand, "/pump/valve_command", COMMAND_QOS),
        "pump": ros_node.create_publisher(PumpState, "/pump/state", SENSOR_QOS),
        "setpoint": ros_node.create_publisher(SteeringSetpoint, "/steering/setpoint", COMMAND_QOS),
        "vehicle": ros_node.create_publisher(VehicleState, "/vehicle/state", SENSOR_QOS),
        "rear": ros_node.create_publisher(RearAxleState, "/rear_axle/state", SENSOR_QOS),
        "actuator": ros_node.create_publisher(ActuatorState, "/actuator/state", SENSOR_QOS),
    }

    def publish() -> None:
        stamp = ros_node.get_clock().now().to_msg()
        messages: dict[str, Any] = {
            "pump": PumpState(beta=0.0, shaft_speed_rpm=1400.0, charge_pressure_pa=2.1e6),
            "setpoint": SteeringSetpoint(road_wheel_angle_rad=0.02),
            "vehicle": VehicleState(speed_m_s=20.0),
            "rear": RearAxleState(available=True),
            "actuator": ActuatorState(pressure_a_pa=2.1e6, pressure_b_pa=2.1e6),
        }
        if watched.front:
            messages["state"] = ControllerState(inputs_valid=True)
            messages["valve"] = ValveCommand(voltage_v=0.5)
        for name, msg in messages.items():
            msg.header.stamp = stamp
            publishers[name].publish(msg)

    try:
        assert spin(ros_node, lambda: all(p.get_subscription_count() for p in publishers.values())
                    and ros_node.count_publishers("/failsafe/status") > 0, 30.0)
        ros_node.create_timer(0.01, publish)
        yield watched
    finally:
        node.terminate()
        node.communicate(timeout=20)


def test_a_silent_steering_controller_hands_over_by_the_watchdog(ros_node: Any, spin: Any, tmp_path: Path) -> None:
    with _supervisor_fed_a_moving_truck(ros_node, spin, tmp_path, front=True) as said:
        # 30 rear-axle commands: the supervisor has decided 300 times on the front's outputs.
        assert spin(ros_node, lambda: len(said.rear) >= 30, 60.0), [s.reason for s in said.statuses]
        # A message late past the timeout is DEGRADED for a moment; the front is lost only after 0.1 s of it.
        assert said.statuses and all(s.mode <= FailSafeStatus.DEGRADED for s in said.statuses), \
            [s.reason for s in said.statuses]
        assert any(s.mode_name == "NORMAL" for s in said.statuses)
        said.front = False
        # Decided by the watchdog, and a rear-axle command sent since the mode changed.
        assert spin(ros_node, lambda: "front silent: the watchdog decides" in said.reports
                    and "front lost" in said.statuses[-1].reason
                    and said.rear[-1].active == (said.statuses[-1].mode_name == "REAR_AXLE"), 60.0), \
            (said.reports[-3:], said.statuses[-1].reason, said.rear[-1].active)
    last = said.statuses[-1]
    # REAR_AXLE; on a machine too loaded to send the rear axle's state in time, CLUTCH ("rear axle failed").
    assert last.mode_name in ("REAR_AXLE", "CLUTCH"), [s.reason for s in said.statuses[-3:]]
    assert "front lost" in last.reason and ("front_silent" in last.reason or "controller_holding" in last.reason)
    assert said.rear[-1].active == (last.mode_name == "REAR_AXLE")


def test_a_front_that_never_starts_is_reported_by_the_watchdog_and_never_taken_for_lost(
        ros_node: Any, spin: Any, tmp_path: Path) -> None:
    """Real time: the truck's inputs come and the controller's never do. The watchdog decides from the truck's
    inputs, so the status and the rear axle's commands flow: DEGRADED, as a front that never armed is no lost
    front (a graph that starts, a key-on)."""
    with _supervisor_fed_a_moving_truck(ros_node, spin, tmp_path, front=False) as said:
        assert spin(ros_node, lambda: len(said.rear) >= 30 and said.statuses
                    and "front silent: the watchdog decides" in said.reports, 60.0), \
            ([s.reason for s in said.statuses], said.reports[-3:])
    assert all(s.mode_name == "DEGRADED" for s in said.statuses), [(s.mode_name, s.reason) for s in said.statuses]
    last = said.statuses[-1].reason
    assert "front_silent" in last and "not armed yet" in last, last
    assert not any(r.active for r in said.rear)


def test_the_first_answer_waits_for_a_reader_of_every_output_and_then_comes(ros_node: Any, spin: Any) -> None:
    node = _supervisor("lockstep")
    rear: list[RearAxleCommand] = []
    ros_node.create_subscription(RearAxleCommand, "/rear_axle/command", rear.append, COMMAND_QOS)
    ros_node.create_subscription(ClutchCommand, "/clutch/command", lambda _m: None, COMMAND_QOS)
    ros_node.create_subscription(YawMomentRequest, "/brake/yaw_request", lambda _m: None, COMMAND_QOS)
    publishers = {
        "state": (ros_node.create_publisher(ControllerState, "/steering/controller_state", SENSOR_QOS),
                  ControllerState(inputs_valid=True)),
        "valve": (ros_node.create_publisher(ValveCommand, "/pump/valve_command", COMMAND_QOS), ValveCommand()),
        "pump": (ros_node.create_publisher(PumpState, "/pump/state", SENSOR_QOS),
                 PumpState(shaft_speed_rpm=1400.0, charge_pressure_pa=2.1e6)),
        "setpoint": (ros_node.create_publisher(SteeringSetpoint, "/steering/setpoint", COMMAND_QOS),
                     SteeringSetpoint()),
        "vehicle": (ros_node.create_publisher(VehicleState, "/vehicle/state", SENSOR_QOS),
                    VehicleState(speed_m_s=20.0)),
        "rear": (ros_node.create_publisher(RearAxleState, "/rear_axle/state", SENSOR_QOS),
                 RearAxleState(available=True)),
        "actuator": (ros_node.create_publisher(ActuatorState, "/actuator/state", SENSOR_QOS),
                     ActuatorState(pressure_a_pa=2.1e6, pressure_b_pa=2.1e6)),
    }

    def step_zero() -> None:  # as the plant says step 0 until it is answered
        for publisher, msg in publishers.values():
            publisher.publish(msg)  # stamped 0: step 0

    timer = ros_node.create_timer(0.2, step_zero)
    try:
        assert spin(ros_node, lambda: all(p.get_subscription_count() for p, _ in publishers.values()), 30.0)
        first_step_s = time.monotonic()
        spin(ros_node, lambda: bool(rear), 2.0)  # ten repeats of step 0
        assert rear == [], "answered while /failsafe/status had no reader"
        ros_node.create_subscription(FailSafeStatus, "/failsafe/status", lambda _m: None, STATUS_QOS)
        assert spin(ros_node, lambda: bool(rear), 30.0)
        assert rear[0].header.stamp.sec == 0 and rear[0].header.stamp.nanosec == 0
        # Said because the status got its reader, not because the hold ran out.
        assert time.monotonic() - first_step_s < FIRST_ANSWER_HOLD_MAX_S
    finally:
        ros_node.destroy_timer(timer)
        node.terminate()
        node.communicate(timeout=30)
