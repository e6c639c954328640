"""The base of every node of the steering graph: timing, limits, diagnostics, inputs."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from dcsteer_common.composition import ComposableNode
from dcsteer_common.diagnostics import ERROR, WARN, Diagnostics
from dcsteer_common.graph import GRAPH_PREFIX, GraphTiming
from dcsteer_common.limits import LIMITS_PREFIX, SteeringLimits
from dcsteer_common.parameters import declare
from dcsteer_common.step_inputs import InputStream, StepInputs, to_time_msg


class GraphNode(ComposableNode):
    """A node that reads ``graph.*`` and ``limits.*`` and computes once per step."""

    def __init__(self, name: str, **node_options: Any) -> None:
        super().__init__(name, **node_options)
        self.timing = declare(self, GraphTiming, GRAPH_PREFIX)
        self.limits = declare(self, SteeringLimits, LIMITS_PREFIX)
        self.diagnostics = Diagnostics(self)
        self.diagnostics.set_value("mode", self.timing.mode)
        self._inputs: StepInputs | None = None

    def subscribe_steps(self, streams: list[InputStream], on_step: Callable[[int, Mapping[str, Any]], None]) -> None:
        """Call ``on_step(stamp_ns, messages)`` once per step (see StepInputs)."""
        self._inputs = StepInputs(
            self, streams, on_step, mode=self.timing.mode, step_ns=self.timing.step_ns,
            max_age_s=self.limits.input_timeout_s, diagnostics=self.diagnostics,
        )

    def input_age_s(self, messages: Mapping[str, Any]) -> float:
        """Age of the oldest input beyond its own period (StepInputs.age_beyond_period_s); 0 in lockstep,
        where all are of the step; inf if one is missing."""
        if any(m is None for m in messages.values()):
            return math.inf
        if self.timing.mode == "lockstep":
            return 0.0
        if self._inputs is None:
            raise RuntimeError("input_age_s before subscribe_steps")
        return self._inputs.age_beyond_period_s(self.get_clock().now().nanoseconds, messages)

    def fresh_inputs(self) -> dict[str, Any]:
        """Real time: the latest message of each input now, None where it never came or is stale."""
        if self._inputs is None:
            raise RuntimeError("fresh_inputs before subscribe_steps")
        return self._inputs.fresh_messages(self.get_clock().now().nanoseconds)

    def report_held(self, fault: str, held_count: int) -> None:
        """Count a step whose inputs were refused and the last safe output held."""
        self.diagnostics.count(f"held: {fault}", level=ERROR if fault == "output_not_finite" else WARN)
        self.diagnostics.set_value("held steps", held_count)

    @staticmethod
    def stamped(msg: Any, stamp: int) -> Any:
        """``msg`` with its header stamped ``stamp`` (the step it was computed from)."""
        msg.header.stamp = to_time_msg(stamp)
        return msg
