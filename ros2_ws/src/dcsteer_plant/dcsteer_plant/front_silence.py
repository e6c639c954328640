"""Whether the CAN bridge may still drive the front axle's valve, from the fail-safe supervisor's word.

Once the supervisor says the front is lost (/failsafe/status at REAR_AXLE or
beyond, section 6.2), a half-dead front must not fight the fallback: the
bridge sends no more valve commands, and the truck's I/O module parks the
valve when its frames stop (its watchdog). The bridge lets the front drive
again only when the supervisor re-arms (NORMAL or DEGRADED).

A dead monitor must not take the steering away: the silence holds only while
the supervisor is heard. Its commands come every vehicle period; when the
newest of them is older than ``supervisor_timeout_s`` than the valve command
to be sent (both by their stamps, so lockstep and real time judge alike),
the supervisor counts as silent, the front drives again, and that is said.

This module does not import rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass

from dcsteer_common.spec import quantity

#: What :meth:`FrontSilence.allows` reports when the front's state changes.
SILENCED = "front silenced: the supervisor has the truck"
SUPERVISOR_SILENT = "supervisor silent while the front is lost: the front drives"
RESUMED = "front resumed: the supervisor re-armed"


@dataclass(frozen=True)
class FrontSilenceParameters:
    """When a lost front is silenced (prefix ``front_silence.``)."""

    supervisor_timeout_s: float = quantity(
        0.02, 10.0, "s", "the supervisor counts as silent when its newest command is this much older than "
        "the valve command (stamps); then a front it declared lost drives again")


class FrontSilence:
    """The supervisor's mode and liveness to "may the front's valve be driven".

    Parameters
    ----------
    params : FrontSilenceParameters
    lost_from_mode : int
        The first mode of /failsafe/status that means the front is lost (FailSafeStatus.REAR_AXLE).
    """

    def __init__(self, params: FrontSilenceParameters, lost_from_mode: int) -> None:
        self._timeout_ns = round(params.supervisor_timeout_s * 1e9)
        self._lost_from_mode = lost_from_mode
        self._front_lost = False
        self._supervisor_ns: int | None = None
        self._state: str | None = None  # the last event said

    def on_status(self, mode: int) -> None:
        """A /failsafe/status of mode ``mode`` came."""
        self._front_lost = mode >= self._lost_from_mode

    def on_supervisor_command(self, stamp_ns: int) -> None:
        """One of the supervisor's commands stamped ``stamp_ns`` came."""
        if self._supervisor_ns is None or stamp_ns > self._supervisor_ns:
            self._supervisor_ns = stamp_ns

    def allows(self, stamp_ns: int) -> tuple[bool, str | None]:
        """(whether a valve command stamped ``stamp_ns`` may go out, the change of state to report or None)."""
        heard = self._supervisor_ns is not None and stamp_ns - self._supervisor_ns <= self._timeout_ns
        state: str | None
        if self._front_lost and heard:
            state = SILENCED
        elif self._front_lost:
            state = SUPERVISOR_SILENT
        else:
            state = RESUMED if self._state is not None else None
        event = state if state != self._state else None
        self._state = state
        return state != SILENCED, event
