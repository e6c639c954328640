"""Input checks, saturation and the last-safe-output hold shared by every control core.

A control core never lets a non-finite or stale input reach its output: it
repeats the last output it computed from good inputs (or a safe fallback if
there is none yet) and says so in the output (``fault``, ``held_count``),
which the node forwards to /diagnostics for the fail-safe supervisor.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Collection
from typing import Any, Generic, Protocol, TypeVar


class InputFault(enum.Enum):
    """Why a step's inputs were not used (``NONE``: they were)."""

    NONE = "none"
    NOT_FINITE = "not_finite"
    STALE = "stale"
    PUMP_SPEED_LOW = "pump_speed_low"
    OUTPUT_NOT_FINITE = "output_not_finite"
    BAD_TIME_STEP = "bad_time_step"


def input_fault(inputs: Any, timeout_s: float, dt_s: float, optional: Collection[str] = ()) -> InputFault:
    """Check a frozen input dataclass: every float finite but the ``optional`` fields (the core copes without
    them), ``input_age_s`` within ``timeout_s``, ``dt_s > 0``.

    The age is the age of the oldest message the inputs were taken from; an
    input older than the deadline counts as missing.
    """
    values = [getattr(inputs, f.name) for f in dataclasses.fields(inputs) if f.name not in optional]
    if not all(math.isfinite(v) for v in values if isinstance(v, float | int)):
        return InputFault.NOT_FINITE
    if inputs.input_age_s > timeout_s or inputs.input_age_s < 0.0:
        return InputFault.STALE
    if not (math.isfinite(dt_s) and dt_s > 0.0):
        return InputFault.BAD_TIME_STEP
    return InputFault.NONE


def all_finite(output: object) -> bool:
    """True if every number of an output dataclass is finite (huge finite inputs can still make inf - inf)."""
    values = [getattr(output, f.name) for f in dataclasses.fields(output)]  # type: ignore[arg-type]
    return all(math.isfinite(v) for v in values if isinstance(v, float | int) and not isinstance(v, bool))


def saturate(value: float, limit: float) -> tuple[float, bool]:
    """``value`` limited to ``[-limit, limit]`` and whether the limit was hit."""
    if value > limit:
        return limit, True
    if value < -limit:
        return -limit, True
    return value, False


class HoldableOutput(Protocol):
    """An output dataclass that can say it was held."""

    @property
    def inputs_valid(self) -> bool: ...

    @property
    def fault(self) -> InputFault: ...

    @property
    def held_count(self) -> int: ...


OutputT = TypeVar("OutputT", bound=HoldableOutput)


class LastSafeOutput(Generic[OutputT]):
    """The output a core repeats while its inputs are bad.

    Parameters
    ----------
    fallback : output dataclass
        What to repeat before any good step (beta 0, zero voltage, ...).
    """

    def __init__(self, fallback: OutputT) -> None:
        self._fallback = fallback
        self._last = fallback
        self.held_count = 0

    def reset(self) -> None:
        """Forget the last output and the count."""
        self._last = self._fallback
        self.held_count = 0

    def remember(self, output: OutputT) -> None:
        """Store the form of a good output that is safe to repeat."""
        self._last = output

    def hold(self, fault: InputFault) -> OutputT:
        """Count one held step and return the stored output marked with ``fault``."""
        self.held_count += 1
        held: OutputT = dataclasses.replace(
            self._last,  # type: ignore[type-var]
            inputs_valid=False,
            fault=fault,
            held_count=self.held_count,
        )
        return held
