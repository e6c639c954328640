"""The handwheel feedback node: setpoint and synthetic feel (thin wrapper of handwheel_feedback).

Its output is stamped with the step of its inputs, so the plant in lockstep
knows which step it answers.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from dcsteer_common.graph_node import GraphNode
from dcsteer_common.node_main import run
from dcsteer_common.parameters import declare
from dcsteer_control.handwheel_feedback import HandwheelFeedback, HandwheelFeedbackParameters, HandwheelInputs
from dcsteer_msgs.msg import (
    HandwheelTorqueCommand,
    SteeringSetpoint,
)


class HandwheelFeedbackNode(GraphNode):
    """/handwheel/state, /vehicle/state, /actuator/state to /steering/setpoint and the feel torque."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__("handwheel_feedback", **node_options)
        self.core = HandwheelFeedback(declare(self, HandwheelFeedbackParameters), self.limits)
        publishers = self.graph_publishers()
        self.setpoint_pub = publishers["steering/setpoint"]
        self.torque_pub = publishers["handwheel/torque_command"]
        self.subscribe_steps(self.on_step)

    def on_step(self, stamp: int, messages: Mapping[str, Any]) -> None:
        """One step: setpoint and feel torque."""
        hw, act, veh = messages["handwheel"], messages["actuator"], messages["vehicle"]
        inputs = HandwheelInputs.from_messages(hw, act, veh, self.input_age_s(messages))
        out = self.core.update(inputs, self.timing.control_period_s)
        if not out.inputs_valid:
            self.report_held(out.fault.value, out.held_count)
        if out.limited:
            self.diagnostics.count("setpoint limited", level=0)
        self.setpoint_pub.publish(self.stamped(SteeringSetpoint(
            position_m=out.position_m, velocity_m_s=out.velocity_m_s, output_angle_rad=out.output_angle_rad,
            road_wheel_angle_rad=out.road_wheel_angle_rad, steering_ratio=out.steering_ratio, limited=out.limited,
        ), stamp))
        self.torque_pub.publish(self.stamped(
            HandwheelTorqueCommand(torque_nm=out.feel_torque_nm, saturated=out.torque_saturated), stamp
        ))


#: The class a process that hosts several nodes builds (dcsteer_tools.container).
NODE_CLASS = HandwheelFeedbackNode


def main(args: list[str] | None = None) -> int:
    """Entry point of ``handwheel_feedback``."""
    return run(HandwheelFeedbackNode, args)
