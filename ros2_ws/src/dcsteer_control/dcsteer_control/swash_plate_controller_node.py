"""The swash-plate controller node (thin wrapper of swash_plate).

Its output is stamped with the step of its inputs, so the plant in lockstep
knows which step it answers.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from dcsteer_common.graph_node import GraphNode
from dcsteer_common.node_main import run
from dcsteer_common.parameters import declare
from dcsteer_control.swash_plate_control import SwashPlateController, SwashPlateInputs, SwashPlateParameters


class SwashPlateControllerNode(GraphNode):
    """/pump/swash_plate_command, /pump/state to /pump/valve_command and /pump/charge_pump_command."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__("swash_plate_controller", **node_options)
        self.core = SwashPlateController(declare(self, SwashPlateParameters), self.limits)
        self.graph_publishers()
        self.subscribe_steps(self.on_step)

    def on_step(self, stamp: int, messages: Mapping[str, Any]) -> None:
        """One step: valve voltage and charge pump speed."""
        inputs = SwashPlateInputs.from_messages(messages, self.input_age_s(messages))
        out = self.core.update(inputs, self.timing.control_period_s)
        if not out.inputs_valid:
            self.report_held(out.fault.value, out.held_count)
        self.publish_messages(stamp, self.core.output_messages(inputs, out))


#: The class a process that hosts several nodes builds (dcsteer_bringup.container).
NODE_CLASS = SwashPlateControllerNode


def main(args: list[str] | None = None) -> int:
    """Entry point of ``swash_plate_controller``."""
    return run(SwashPlateControllerNode, args)
