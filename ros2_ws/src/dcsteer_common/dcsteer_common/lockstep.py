"""Lockstep: which inputs of which step a node computes from (no rclpy).

In lockstep the plant owns time: step k has the stamp ``k * step_ns`` and
every node computes its output of step k from inputs stamped for step k,
stamping the output k. A stream that runs slower than the control rate
(every ``period_steps`` steps, e.g. the 100 Hz vehicle state) contributes
its message of step ``k - k % period_steps``. Because a node waits for
exactly those stamps rather than taking "the latest", the arrival order of
messages across topics never changes a result: runs are reproducible bit
for bit however loaded the machine is.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Generic, TypeVar

T = TypeVar("T")


@dataclass(frozen=True)
class StepInput:
    """An input stream of a lockstep node and how often it carries a message."""

    name: str
    period_steps: int = 1

    def __post_init__(self) -> None:
        if self.period_steps < 1:
            raise ValueError(f"input {self.name!r}: period_steps = {self.period_steps} must be >= 1")

    def step_for(self, step: int) -> int:
        """The step whose message of this stream belongs to ``step``."""
        return step - step % self.period_steps


class StepAligner(Generic[T]):
    """Collects stamped inputs and hands out complete steps in order.

    ``offer()`` each message with its stamp; ``pop_ready()`` returns the next
    step all of whose inputs are in (and the values), or None. Messages for
    steps already handed out are duplicates (a resent step) and are dropped;
    a stamp that is no whole step is refused.
    """

    def __init__(self, step_ns: int, inputs: list[StepInput]) -> None:
        if step_ns <= 0:
            raise ValueError(f"step_ns = {step_ns} must be > 0")
        names = [i.name for i in inputs]
        if len(set(names)) != len(names) or not inputs:
            raise ValueError(f"inputs {names} must be a non-empty list of distinct names")
        self.step_ns = step_ns
        self.inputs = {i.name: i for i in inputs}
        self._trigger = min(inputs, key=lambda i: i.period_steps)
        self._buffers: dict[str, dict[int, T]] = {i.name: {} for i in inputs}
        self._last_step: int | None = None
        self.duplicates = 0
        self.skipped = 0

    @property
    def last_step(self) -> int | None:
        """The last step handed out."""
        return self._last_step

    def step_of(self, stamp_ns: int) -> int:
        """The step a stamp names; ValueError if it is between steps."""
        step, remainder = divmod(stamp_ns, self.step_ns)
        if remainder:
            raise ValueError(f"stamp {stamp_ns} ns is not a multiple of the step {self.step_ns} ns")
        return step

    def offer(self, name: str, stamp_ns: int, value: T) -> None:
        """Keep ``value`` of input ``name`` for the step its stamp names."""
        step = self.step_of(stamp_ns)
        last = self._last_step
        if last is not None and step <= last and step != self.inputs[name].step_for(last):
            self.duplicates += 1
            return
        self._buffers[name][step] = value

    def pop_ready(self) -> tuple[int, Mapping[str, T]] | None:
        """The oldest complete step and its inputs, or None if none is complete.

        An incomplete step older than a complete one can never be completed
        (the plant has moved on, so a message of it was lost): it is skipped
        and counted in ``skipped``.
        """
        candidates = sorted(s for s in self._buffers[self._trigger.name]
                            if self._last_step is None or s > self._last_step)
        for index, step in enumerate(candidates):
            wanted = {name: spec.step_for(step) for name, spec in self.inputs.items()}
            if all(wanted[name] in self._buffers[name] for name in self.inputs):
                values = {name: self._buffers[name][wanted[name]] for name in self.inputs}
                self.skipped += index
                self._last_step = step
                self._prune(step)
                return step, values
        return None

    def _prune(self, step: int) -> None:
        for name, spec in self.inputs.items():
            keep_from = spec.step_for(step)
            buffer = self._buffers[name]
            for old in [s for s in buffer if s < keep_from]:
                del buffer[old]
