"""Lockstep: the supervisor holds its first answer until each of its outputs has a reader (the recorder)."""

from __future__ import annotations

import subprocess
import time
from typing import Any

import pytest

from dcsteer_common.config import share_path
from dcsteer_common.graph_node import FIRST_ANSWER_HOLD_MAX_S
from dcsteer_common.qos import COMMAND_QOS, SENSOR_QOS, STATUS_QOS
from dcsteer_msgs.msg import (
    ClutchCommand,
    ControllerState,
    FailSafeStatus,
    PumpState,
    RearAxleCommand,
    RearAxleState,
    SteeringSetpoint,
    VehicleState,
    YawMomentRequest,
)
from dcsteer_tools.profile import package_prefix

pytestmark = pytest.mark.graph


def test_the_first_answer_waits_for_a_reader_of_every_output_and_then_comes(ros_node: Any, spin: Any) -> None:
    files = [share_path("dcsteer_common", "config/graph_lockstep.yaml"),
             share_path("dcsteer_common", "config/limits_single_rack.yaml"),
             share_path("dcsteer_failsafe", "config/failsafe_supervisor.yaml")]
    command = [str(package_prefix("dcsteer_failsafe") / "lib/dcsteer_failsafe/failsafe_supervisor"), "--ros-args"]
    for path in files:
        command += ["--params-file", str(path)]
    node = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rear: list[RearAxleCommand] = []
    ros_node.create_subscription(RearAxleCommand, "/rear_axle/command", rear.append, COMMAND_QOS)
    ros_node.create_subscription(ClutchCommand, "/clutch/command", lambda _m: None, COMMAND_QOS)
    ros_node.create_subscription(YawMomentRequest, "/brake/yaw_request", lambda _m: None, COMMAND_QOS)
    publishers = {
        "state": (ros_node.create_publisher(ControllerState, "/steering/controller_state", SENSOR_QOS),
                  ControllerState(inputs_valid=True)),
        "pump": (ros_node.create_publisher(PumpState, "/pump/state", SENSOR_QOS),
                 PumpState(shaft_speed_rpm=1400.0, charge_pressure_pa=2.1e6)),
        "setpoint": (ros_node.create_publisher(SteeringSetpoint, "/steering/setpoint", COMMAND_QOS),
                     SteeringSetpoint()),
        "vehicle": (ros_node.create_publisher(VehicleState, "/vehicle/state", SENSOR_QOS),
                    VehicleState(speed_m_s=20.0)),
        "rear": (ros_node.create_publisher(RearAxleState, "/rear_axle/state", SENSOR_QOS),
                 RearAxleState(available=True)),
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
