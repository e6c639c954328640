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


class SteeringControllerNode(GraphNode):
    """/steering/setpoint, /actuator/state, /pump/state to /pump/swash_plate_command and the ARC's internals."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__("steering_controller", **node_options)
        self.parameters = declare(self, SteeringControllerParameters)
        self.core = SteeringController(self.parameters, self.limits)
        self.diagnostics.set_value("controller", self.parameters.controller)
        self.graph_publishers()
        self.subscribe_steps(self.on_step)

    def on_step(self, stamp: int, messages: Mapping[str, Any]) -> None:
        """One step: beta and the controller state."""
        inputs = SteeringInputs.from_messages(messages, self.input_age_s(messages))
        out = self.core.update(inputs, self.timing.control_period_s)
        if not out.inputs_valid:
            self.report_held(out.fault.value, out.held_count)
        if out.setpoint_limited:
            self.diagnostics.count("setpoint beyond stroke", level=WARN)
        self.publish_messages(stamp, self.core.output_messages(inputs, out))


#: The class a process that hosts several nodes builds (dcsteer_bringup.container).
NODE_CLASS = SteeringControllerNode


def main(args: list[str] | None = None) -> int:
    """Entry point of ``steering_controller``."""
    return run(SteeringControllerNode, args)
