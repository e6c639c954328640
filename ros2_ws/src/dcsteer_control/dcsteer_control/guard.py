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
    for name in _field_names(type(inputs)):
        value = getattr(inputs, name)
        if isinstance(value, float) and not math.isfinite(value) and name not in optional:
            return InputFault.NOT_FINITE
    if inputs.input_age_s > timeout_s or inputs.input_age_s < 0.0:
        return InputFault.STALE
    if not (math.isfinite(dt_s) and dt_s > 0.0):
        return InputFault.BAD_TIME_STEP
    return InputFault.NONE


def all_finite(output: object) -> bool:
    """True if every number of an output dataclass is finite (huge finite inputs can still make inf - inf)."""
    return all(math.isfinite(value) for name in _field_names(type(output))
               if isinstance(value := getattr(output, name), float))


_FIELD_NAMES: dict[type, tuple[str, ...]] = {}


def _field_names(cls: type) -> tuple[str, ...]:
    """The field names of a dataclass type, looked up once (``dataclasses.fields`` builds a tuple each call)."""
    names = _FIELD_NAMES.get(cls)
    if names is None:
        names = _FIELD_NAMES[cls] = tuple(f.name for f in dataclasses.fields(cls))
    return names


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
        self._safe: dict[str, Any] = {}
        self.held_count = 0

    def reset(self) -> None:
        """Forget the last output and the count."""
        self._last = self._fallback
        self._safe = {}
        self.held_count = 0

    def remember(self, output: OutputT, **safe: Any) -> None:
        """Store a good output and what makes it safe to repeat (``safe``: fields to set, e.g. a rate to 0),
        applied only when it is repeated: every good step stores one."""
        if safe.keys() != self._safe.keys():  # checked when the set of fields changes, not every step
            wrong = set(safe) - set(_field_names(type(output))) | set(safe) & {"inputs_valid", "fault", "held_count"}
            if wrong:
                raise TypeError(f"{type(output).__name__}: cannot hold with {', '.join(sorted(wrong))} set")
        self._last = output
        self._safe = safe

    def hold(self, fault: InputFault) -> OutputT:
        """Count one held step and return the stored output in its safe form, marked with ``fault``."""
        self.held_count += 1
        held: OutputT = dataclasses.replace(
            self._last,  # type: ignore[type-var]
            **self._safe,
            inputs_valid=False,
            fault=fault,
            held_count=self.held_count,
        )
        return held
