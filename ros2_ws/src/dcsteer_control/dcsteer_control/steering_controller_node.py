"""The ARC steering controller node (thin wrapper of steering).

Its output is stamped with the step of its inputs, so the plant in lockstep
knows which step it answers.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from dcsteer_common.diagnostics import WARN
from dcsteer_common.graph_node import GraphNode
from dcsteer_common.node_main import run
from dcsteer_common.parameters import declare
from dcsteer_control.steering import SteeringController, SteeringControllerParameters, SteeringInputs
from dcsteer_msgs.msg import (
    ControllerState,
    SwashPlateCommand,
)


class SteeringControllerNode(GraphNode):
    """/steering/setpoint, /actuator/state, /pump/state to /pump/swash_plate_command and the ARC's internals."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__("steering_controller", **node_options)
        self.parameters = declare(self, SteeringControllerParameters)
        self.core = SteeringController(self.parameters, self.limits)
        self.diagnostics.set_value("controller", self.parameters.controller)
        publishers = self.graph_publishers()
        self.beta_pub = publishers["pump/swash_plate_command"]
        self.state_pub = publishers["steering/controller_state"]
        self.subscribe_steps(self.on_step)

    def on_step(self, stamp: int, messages: Mapping[str, Any]) -> None:
        """One step: beta and the controller state."""
        sp, act, pump = messages["setpoint"], messages["actuator"], messages["pump"]
        inputs = SteeringInputs.from_messages(sp, act, pump, self.input_age_s(messages))
        out = self.core.update(inputs, self.timing.control_period_s)
        if not out.inputs_valid:
            self.report_held(out.fault.value, out.held_count)
        if out.setpoint_limited:
            self.diagnostics.count("setpoint beyond stroke", level=WARN)
        self.beta_pub.publish(self.stamped(SwashPlateCommand(beta=out.beta_command), stamp))
        names = sorted(out.parameter_estimates)
        self.state_pub.publish(self.stamped(ControllerState(
            controller=self.parameters.controller,
            position_desired_m=out.position_desired_m,
            position_measured_m=inputs.position_measured_m,
            tracking_error_m=out.tracking_error_m,
            beta_feedforward=out.beta_feedforward,
            beta_feedback=out.beta_feedback,
            beta_command=out.beta_command,
            parameter_names=names,
            parameter_estimates=[out.parameter_estimates[n] for n in names],
            saturated=out.saturated,
            inputs_valid=out.inputs_valid,
        ), stamp))


#: The class a process that hosts several nodes builds (dcsteer_tools.container).
NODE_CLASS = SteeringControllerNode


def main(args: list[str] | None = None) -> int:
    """Entry point of ``steering_controller``."""
    return run(SteeringControllerNode, args)
