"""How the graph keeps time: one parameter set every node reads (prefix ``graph.``)."""

from __future__ import annotations

from dataclasses import dataclass

from dcsteer_common.config import share_path
from dcsteer_common.spec import choice, integer, load_yaml, quantity
from dcsteer_common.step_inputs import MODES

#: Where GraphTiming's parameters live: graph_<mode>.yaml gives them to every node under ``/**``.
GRAPH_PREFIX = "graph."


@dataclass(frozen=True)
class GraphTiming:
    """Lockstep or real time, the control step and the slow streams' period."""

    mode: str = choice(MODES, "lockstep: the plant owns time and waits for commands; realtime: wall clock")
    control_period_s: float = quantity(1e-4, 0.1, "s", "the control step; sensors and commands come once a step")
    vehicle_period_steps: int = integer(1, 1000, "steps", "steps between two vehicle-level messages (CAN rate)")
    command_timeout_s: float = quantity(0.001, 30.0, "s", "wall time the lockstep plant waits for a step's commands")

    @property
    def step_ns(self) -> int:
        """The control step in nanoseconds."""
        return round(self.control_period_s * 1e9)


def lockstep_timing() -> GraphTiming:
    """The graph's lockstep timing (control period, vehicle-state period) from ``graph_lockstep.yaml``."""
    return load_yaml(GraphTiming, share_path("dcsteer_common", "config") / "graph_lockstep.yaml", "/**",
                     prefix=GRAPH_PREFIX)
