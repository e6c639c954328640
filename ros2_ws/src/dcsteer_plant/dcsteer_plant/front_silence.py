"""Whether the truck may still act on the front axle's valve command, from the fail-safe supervisor's commands.

Once the supervisor has the front (REAR_AXLE or beyond, section 6.2), it
commands a fallback: the rear axle active, the clutch engaged, differential
braking or the stop (:data:`ENGAGES_FALLBACK`). A half-dead front must not
fight it: a controller steering on a stuck or drifting position sensor
would stroke the front away from where the rear axle's filter (6.16) takes
it to be locked. The valve is parked instead
(:data:`dcsteer_plant.truck_io.PARKED_VALVE`): the truck's I/O module holds
the swash plate at neutral, so the front stays where it was, as after a
lost pump. Behind the CAN bridge the bridge sends no more valve frames and
the I/O module parks the valve when they stop (its watchdog); the simulated
plant on topics and the ROS-free loop park it themselves. The front drives
again once the supervisor commands no fallback (it re-armed).

The commands are read, not /failsafe/status: they are what the fallback
does, every plant takes them anyway, and the status stays a topic that
only the recorder reads (the supervisor's first answer waits for it,
``GraphNode.first_answer_waits_for_readers``). A command acts as the truck
applies it, a vehicle period late (``Stream.applied_late_steps``): one of
the vehicle period that ends at step :math:`V` (the first period boundary
at or after its stamp) governs the valve commands from step
:math:`V + N + 1` on. In lockstep the plant or the bridge receives the
valve command of a step only after the supervisor's commands of the period
before last, so each run parks its front at the same step.

A dead monitor must not take the steering away: the silence holds only while
the supervisor is heard. Its commands come every vehicle period; when the
newest of them is older than ``supervisor_timeout_s`` than the valve command
to be sent (both by their stamps, so lockstep and real time judge alike),
the supervisor counts as silent, the front drives again, and that is said.

This module does not import rclpy.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from dcsteer_common.graph import GraphTiming
from dcsteer_common.spec import quantity
from dcsteer_common.streams import STREAMS

#: What :meth:`FrontSilence.allows` reports when the front's state changes.
SILENCED = "front silenced: the supervisor has the truck"
SUPERVISOR_SILENT = "supervisor silent while the front is lost: the front drives"
RESUMED = "front resumed: the supervisor re-armed"
#: The count in /diagnostics of the valve commands replaced or withheld.
SILENCED_COUNT = "front valve commands silenced"
#: Whether each of the supervisor's commands engages a fallback (the supervisor then has the front).
ENGAGES_FALLBACK: dict[str, Callable[[Any], bool]] = {
    "rear_axle/command": lambda m: bool(m.active),
    "clutch/command": lambda m: bool(m.engaged),
    "brake/yaw_request": lambda m: bool(m.active) or m.deceleration_m_s2 > 0.0,
}


@dataclass(frozen=True)
class FrontSilenceParameters:
    """When a lost front is silenced (prefix ``front_silence.``)."""

    supervisor_timeout_s: float = quantity(
        0.02, 10.0, "s", "the supervisor counts as silent when its newest command is this much older than "
        "the valve command (stamps); then a front it declared lost drives again")


class FrontSilence:
    """The supervisor's commands and liveness to "may the front's valve be driven".

    Parameters
    ----------
    params : FrontSilenceParameters
    vehicle_period_ns : int
        The supervisor's command period, by which a command comes into force, ns (positive).
    step_ns : int
        The control step, ns (positive).
    """

    def __init__(self, params: FrontSilenceParameters, vehicle_period_ns: int, step_ns: int) -> None:
        for name, value in (("vehicle_period_ns", vehicle_period_ns), ("step_ns", step_ns)):
            if value <= 0:
                raise ValueError(f"{name} is {value}; allowed: 1 or more")
        self._timeout_ns = round(params.supervisor_timeout_s * 1e9)
        self._period_ns = vehicle_period_ns
        self._step_ns = step_ns
        self._engaged: dict[str, bool] = {}  # by command topic, as in force
        self._pending: deque[tuple[int, str, bool]] = deque()  # (in force from, topic, engages) not yet in force
        self._newest_ns: dict[str, int] = {}  # the newest stamp of each command topic
        self._supervisor_ns: int | None = None
        self._state: str | None = None  # the last event said

    def on_supervisor_command(self, topic: str, stamp_ns: int, msg: Any) -> None:
        """The supervisor's command ``msg`` on ``topic`` (one of ENGAGES_FALLBACK) stamped ``stamp_ns`` came; one
        older than the topic's newest is ignored."""
        if stamp_ns < self._newest_ns.get(topic, stamp_ns):
            return
        self._newest_ns[topic] = stamp_ns
        if self._supervisor_ns is None or stamp_ns > self._supervisor_ns:
            self._supervisor_ns = stamp_ns
        in_force_ns = -(-stamp_ns // self._period_ns) * self._period_ns + self._period_ns + self._step_ns
        self._pending.append((in_force_ns, topic, ENGAGES_FALLBACK[topic](msg)))

    def allows(self, stamp_ns: int) -> tuple[bool, str | None]:
        """(whether a valve command stamped ``stamp_ns`` may go out, the change of state to report or None)."""
        while self._pending and self._pending[0][0] <= stamp_ns:
            _, topic, engages = self._pending.popleft()
            self._engaged[topic] = engages
        front_lost = any(self._engaged.values())
        heard = self._supervisor_ns is not None and stamp_ns - self._supervisor_ns <= self._timeout_ns
        state: str | None
        if front_lost and heard:
            state = SILENCED
        elif front_lost:
            state = SUPERVISOR_SILENT
        else:
            state = RESUMED if self._state is not None else None
        event = state if state != self._state else None
        self._state = state
        return state != SILENCED, event


def graph_front_silence(params: FrontSilenceParameters, timing: GraphTiming) -> FrontSilence:
    """The graph's silence: the supervisor's commands in force as the truck applies them."""
    (period_steps,) = {STREAMS[t].applied_late_steps(timing.vehicle_period_steps) for t in ENGAGES_FALLBACK}
    return FrontSilence(params, period_steps * timing.step_ns, timing.step_ns)


def report_silence(diagnostics: Any, logger: Any, level: int, allowed: bool, event: str | None) -> None:
    """Say a change of the front's state (logged, counted at ``level``) and count a silenced valve command:
    ``diagnostics`` a :class:`dcsteer_common.diagnostics.Diagnostics`, ``logger`` the node's logger."""
    if event is not None:
        logger.warning(event)
        diagnostics.count(event, level=level)
    if not allowed:
        diagnostics.count(SILENCED_COUNT, level=level)
