"""The handwheel feedback node: setpoint and synthetic feel (thin wrapper of handwheel_feedback).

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
from dcsteer_control.handwheel_feedback import (
    REQUIRED_STREAMS,
    HandwheelFeedback,
    HandwheelFeedbackParameters,
    HandwheelInputs,
)


class HandwheelFeedbackNode(GraphNode):
    """/handwheel/state, /vehicle/state, /actuator/state to /steering/setpoint and the feel torque."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__("handwheel_feedback", **node_options)
        self.core = HandwheelFeedback(declare(self, HandwheelFeedbackParameters), self.limits)
        self.graph_publishers()
        self.subscribe_steps(self.on_step)

    def on_step(self, stamp: int, messages: Mapping[str, Any]) -> None:
        """One step: setpoint and feel torque."""
        required = {name: messages[name] for name in REQUIRED_STREAMS}
        inputs = HandwheelInputs.from_messages(messages, self.input_age_s(required))
        out = self.core.update(inputs, self.timing.control_period_s)
        if not out.inputs_valid:
            self.report_held(out.fault.value, out.held_count)
        elif out.speed_missing:
            self.diagnostics.count("vehicle speed missing: the ratio schedule holds the last speed", level=WARN)
        if out.limited:
            self.diagnostics.count("setpoint limited", level=0)
        self.publish_messages(stamp, self.core.output_messages(inputs, out))


#: The class a process that hosts several nodes builds (dcsteer_bringup.container).
NODE_CLASS = HandwheelFeedbackNode


def main(args: list[str] | None = None) -> int:
    """Entry point of ``handwheel_feedback``."""
    return run(HandwheelFeedbackNode, args)
