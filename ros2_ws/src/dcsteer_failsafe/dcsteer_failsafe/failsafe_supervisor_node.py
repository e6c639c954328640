"""The rear-axle fail-safe supervisor node (thin wrapper of supervisor).

It watches every control step and sends its commands at the vehicle rate
(every ``graph.vehicle_period_steps`` steps, the rate of /vehicle/state),
stamped with the step of its inputs, so the plant in lockstep knows which
step they answer. /failsafe/status (transient local) is sent at the step the
mode, the faults or the reason change, and every ``STATUS_EVERY`` sends
besides.
The node computes a step once the front's last output of it, the valve
command, is in (:func:`dcsteer_common.streams.pacing_input`). In real time
a watchdog decides from what is still coming in when the front stops, or
has not come once the truck's own inputs have: a front that never starts
is reported too (the core keeps it DEGRADED, "not armed yet", as it never
armed).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

from dcsteer_common.diagnostics import ERROR, WARN
from dcsteer_common.graph_node import GraphNode
from dcsteer_common.node_main import run
from dcsteer_common.parameters import declare
from dcsteer_failsafe.supervisor import (
    FailSafeSupervisor,
    Mode,
    SupervisorInputs,
    SupervisorOutput,
    SupervisorParameters,
)

#: Sends between two unchanged /failsafe/status messages (10 Hz at the 100 Hz vehicle rate).
STATUS_EVERY = 10


class FailSafeSupervisorNode(GraphNode):
    """Front health, /vehicle/state and /rear_axle/state to the fail-safe mode and the rear, clutch, brake commands."""

    #: Its status is read by the recorder alone: its first commands wait until the recorder has found it.
    first_answer_waits_for_readers = True
    steps_without_lost_inputs = True

    def __init__(self, **node_options: Any) -> None:
        super().__init__("failsafe_supervisor", **node_options)
        self.core = FailSafeSupervisor(declare(self, SupervisorParameters), self.limits)
        self.graph_publishers()
        self._calls = 0
        self._sends = 0
        self._last_step_ns: int | None = None  # steady clock; the watchdog waits for the first input
        self._last_stamp_ns: int | None = None  # lockstep: the stamp of the last step computed
        self._silent = False
        self._last_status: tuple[Mode, tuple[str, ...], str] | None = None
        self._mode = Mode.NORMAL
        self._armed = False
        self.diagnostics.set_value("failsafe mode", self._mode.name)
        self.diagnostics.set_value("armed", self._armed)
        self.subscribe_steps(self.on_step)
        self._watchdog_period_s = self.timing.control_period_s * self.timing.vehicle_period_steps
        if self.timing.mode == "realtime":
            self.create_timer(self._watchdog_period_s, self._watchdog)

    def on_step(self, stamp: int, messages: Mapping[str, Any]) -> None:
        """A control step: the core; the commands on the vehicle-rate steps, the status when it changes."""
        now = time.monotonic_ns()
        dt_s = self.timing.control_period_s
        if self.timing.mode == "realtime" and self._last_step_ns is not None:
            dt_s = self._elapsed_s(now, self._last_step_ns)
        elif self.timing.mode == "lockstep" and self._last_stamp_ns is not None:
            # Simulated time since the last step computed: steps skipped (never complete) count too.
            dt_s = (stamp - self._last_stamp_ns) * 1e-9
        self._last_step_ns = now
        self._last_stamp_ns = stamp
        self._silent = False
        inputs = SupervisorInputs.from_messages(messages)
        out = self.core.update(inputs, dt_s)
        self._calls += 1
        period = self.timing.vehicle_period_steps
        if self.timing.mode == "lockstep":
            sends = (stamp // self.timing.step_ns) % period == 0
        else:
            sends = self._calls % period == 1 or period == 1
        self._report(inputs, out, stamp, sends)

    def _watchdog(self) -> None:
        """Real time: no valve command for a vehicle period and the timeout; decide from what is left."""
        now = time.monotonic_ns()
        if self._last_step_ns is None:
            if self.heard_inputs():  # the truck speaks: from now on a silent front is reported
                self._last_step_ns = now
            return
        silent_s = (now - self._last_step_ns) * 1e-9
        # Once silent, every tick decides until the front speaks again.
        if not self._silent and silent_s < self._watchdog_period_s + self.limits.input_timeout_s:
            return
        self._silent = True
        self.diagnostics.count("front silent: the watchdog decides")
        dt_s = self._elapsed_s(now, self._last_step_ns)
        self._last_step_ns = now
        inputs = SupervisorInputs.from_messages(self.fresh_inputs())
        out = self.core.update(inputs, dt_s)
        self._report(inputs, out, self.get_clock().now().nanoseconds, sends=True)

    def _elapsed_s(self, now_ns: int, last_ns: int) -> float:
        """Real time: the steady time since the last update, at most a watchdog period.

        A pause longer than that (a graph still starting, a stalled machine) counts as one period, so
        one late call never confirms a fault on its own; the watchdog's ticks count the rest.
        """
        return min(max((now_ns - last_ns) * 1e-9, 1e-6), self._watchdog_period_s)

    def _report(self, inputs: SupervisorInputs, out: SupervisorOutput, stamp: int, sends: bool) -> None:
        """A changed mode logged and counted, a changed status sent, at any step; the commands if ``sends``."""
        if out.mode is not self._mode:
            level = ERROR if out.mode >= Mode.REAR_AXLE else WARN
            self.diagnostics.count(f"mode {out.mode.name}", level=level, message=out.reason)
            self.get_logger().warning(f"fail-safe mode {self._mode.name} -> {out.mode.name}: {out.reason}")
            self._mode = out.mode
            self.diagnostics.set_value("failsafe mode", out.mode.name)
        if self.core.armed is not self._armed:
            self._armed = self.core.armed
            self.diagnostics.set_value("armed", self._armed)
        commands = self.core.output_messages(inputs, out)
        status_fields = commands.pop("failsafe/status")
        status = (out.mode, out.active_faults, out.reason)
        if status != self._last_status or (sends and self._sends % STATUS_EVERY == 0):
            if out.mode is not Mode.NORMAL:
                self.diagnostics.raise_level(ERROR if out.mode >= Mode.REAR_AXLE else WARN, out.reason)
            self.publish_messages(stamp, {"failsafe/status": status_fields})
            self._last_status = status
        if not sends:
            return
        self.publish_messages(stamp, commands)
        self._sends += 1


#: The class a process that hosts several nodes builds (dcsteer_bringup.container).
NODE_CLASS = FailSafeSupervisorNode


def main(args: list[str] | None = None) -> int:
    """Entry point of ``failsafe_supervisor``."""
    return run(FailSafeSupervisorNode, args)
