"""The inputs of a node, delivered per step in lockstep or as they come in real time.

A node names its input streams once; this class subscribes to them and
calls ``on_step(stamp_ns, values)``:

* lockstep: once per plant step, when every input of that step is in
  (:class:`dcsteer_common.lockstep.StepAligner`), with the stamp of the step;
* real time: on every message of the trigger stream (an input of every
  step, the one a step produces last: :func:`dcsteer_common.streams.pacing_input`),
  with the latest message of each other input, or None for an input that
  never came or is older than ``max_age_s`` plus its period less one step.
  Each input keeps only its newest message (:func:`dcsteer_common.qos.latest_only`),
  so a node that fell behind answers the present, not a backlog.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from builtin_interfaces.msg import Time as TimeMsg
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile

from dcsteer_common.diagnostics import Diagnostics
from dcsteer_common.lockstep import StepAligner, StepInput
from dcsteer_common.qos import latest_only

MODES = ("lockstep", "realtime")


@dataclass(frozen=True)
class InputStream:
    """One input: its name for the node, message type, topic, QoS and rate."""

    name: str
    msg_type: Any
    topic: str
    qos: QoSProfile
    period_steps: int = 1


def stamp_ns(msg: Any) -> int:
    """A message header's stamp in nanoseconds."""
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


class StepInputs:
    """Subscribes to a node's inputs and calls ``on_step`` per step."""

    def __init__(
        self,
        node: Node,
        streams: list[InputStream],
        on_step: Callable[[int, Mapping[str, Any]], None],
        *,
        trigger: str,
        mode: str,
        step_ns: int,
        max_age_s: float,
        diagnostics: Diagnostics,
        on_repeat: Callable[[], None] | None = None,
        lost_input_timeout_s: float | None = None,
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"mode {mode!r} is not one of {', '.join(MODES)}")
        self._node = node
        self._on_step = on_step
        self._on_repeat = on_repeat
        self._mode = mode
        # A slow stream is missing only once its own period has passed too.
        self._max_age_s = max_age_s
        self._max_age_ns = {s.name: int(max_age_s * 1e9) + (s.period_steps - 1) * step_ns for s in streams}
        self._diagnostics = diagnostics
        fastest = min(s.period_steps for s in streams)
        if trigger not in {s.name for s in streams if s.period_steps == fastest}:
            raise ValueError(f"trigger {trigger!r} is not one of the fastest inputs "
                             f"({', '.join(s.name for s in streams if s.period_steps == fastest)})")
        self._trigger = trigger
        self._latest: dict[str, tuple[int, Any]] = {}
        self.aligner: StepAligner[Any] = StepAligner(step_ns, [StepInput(s.name, s.period_steps) for s in streams])
        # Real time: each input's newest message only, so a node that fell behind skips to the present.
        self._subscriptions = [
            node.create_subscription(s.msg_type, s.topic, self._receiver(s.name),
                                     s.qos if mode == "lockstep" else latest_only(s.qos)) for s in streams
        ]
        self._lost_input_timeout_s = lost_input_timeout_s
        self._pending_since: tuple[int, float] | None = None  # (step, wall time) of the step waited for
        if mode == "lockstep" and lost_input_timeout_s is not None:
            node.create_timer(min(0.05, lost_input_timeout_s / 5), self._watch_lost_inputs,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _receiver(self, name: str) -> Callable[[Any], None]:
        def receive(msg: Any) -> None:
            stamp = stamp_ns(msg)
            if self._mode == "lockstep":
                # The last step said again on the trigger stream: an answer of ours may have been lost on a
                # subscription still matching; say it again (it is not computed twice).
                if name == self._trigger and self._on_repeat is not None and self.aligner.last_step is not None \
                        and stamp == self.aligner.last_step * self.aligner.step_ns:
                    self._on_repeat()
                try:
                    self.aligner.offer(name, stamp, msg)
                except ValueError as exc:
                    self._diagnostics.count(f"off-step stamp on {name}", message=str(exc))
                    return
                self._step_while_ready()
                return
            self._latest[name] = (stamp, msg)
            if name == self._trigger:
                self._on_step(stamp, self.fresh_messages(self._node.get_clock().now().nanoseconds))

        return receive

    def _step_while_ready(self) -> None:
        while (ready := self.aligner.pop_ready()) is not None:
            step, values = ready
            self._on_step(step * self.aligner.step_ns, values)
        self._diagnostics.set_value("lockstep skipped steps", self.aligner.skipped)

    def _watch_lost_inputs(self) -> None:
        """Lockstep: a step that lacks inputs for ``lost_input_timeout_s`` of wall time is computed without
        them, and they are not waited for until they speak again (the plant holds a silent command so too)."""
        pending = self.aligner.pending()
        if pending is None or not pending[1]:
            self._pending_since = None
            return
        step, lacking = pending
        now = time.monotonic()
        if self._pending_since is None or self._pending_since[0] != step:
            self._pending_since = (step, now)
            return
        if self._lost_input_timeout_s is None or now - self._pending_since[1] < self._lost_input_timeout_s:
            return
        self.aligner.lose(lacking)
        self._diagnostics.count(f"input lost ({', '.join(lacking)}): stepping without it until it comes again")
        self._pending_since = None
        self._step_while_ready()

    def age_beyond_period_s(self, now_ns: int, messages: Mapping[str, Any]) -> float:
        """Age of the oldest of ``messages`` less its stream's period and one step, s (inf if one is None).

        A 10 ms stream's message 9 ms after its stamp is as fresh as a 1 ms stream's at once.
        """
        if any(m is None for m in messages.values()):
            return float("inf")
        beyond_ns = max(now_ns - stamp_ns(m) - self._max_age_ns[n] for n, m in messages.items())
        return max(0.0, beyond_ns * 1e-9 + self._max_age_s)

    def heard_any(self) -> bool:
        """Real time: whether any input has come yet."""
        return bool(self._latest)

    def fresh_messages(self, now_ns: int) -> dict[str, Any]:
        """Real time: the latest message of each input, None where it never came or is stale at ``now_ns``."""
        return {n: self._fresh(n, now_ns) for n in self.aligner.inputs}

    def _fresh(self, name: str, now_ns: int) -> Any:
        entry = self._latest.get(name)
        if entry is None:
            return None
        if now_ns - entry[0] > self._max_age_ns[name]:
            self._diagnostics.count(f"stale input {name}")
            return None
        return entry[1]


def to_time_msg(stamp: int) -> Any:
    """A builtin_interfaces/Time for a stamp in nanoseconds."""
    sec, nanosec = divmod(stamp, 1_000_000_000)  # as rclpy's Time.to_msg, without its C clock object
    return TimeMsg(sec=sec, nanosec=nanosec)
