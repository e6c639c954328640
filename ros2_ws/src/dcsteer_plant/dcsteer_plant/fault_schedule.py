"""Fault schedules as users write them: ``KIND[:TARGET[:MAGNITUDE]]@SECONDS``.

``pump_loss@5`` switches the pump off at 5 s; ``sensor_drift:piston_position:0.001@3``
drifts the position sensor by 0.001 of its unit a second from 3 s (1 mm/s on the linear cylinder,
1 mrad/s of the Pitman arm on the single rack: :data:`dcsteer_plant.faults.SENSOR_UNITS`); several
are separated by ``;``.
A ``-`` before the kind clears the fault at that time (``-sensor_stuck:beta@9``).
"""

from __future__ import annotations

import math

from dcsteer_plant.faults import KINDS, SENSOR_DRIFT, SENSOR_NOISE, SENSOR_UNITS, Fault

#: The kinds that do nothing without a magnitude, and what it is (in the unit of a sensor's reading).
MAGNITUDE_MEANS = {
    SENSOR_DRIFT: "the drift rate, per second, in the unit of the sensor's reading",
    SENSOR_NOISE: "the extra noise's standard deviation in the unit of the sensor's reading",
}


def magnitude_meaning(kind: str, target: str) -> str:
    """What the magnitude of ``kind`` on ``target`` is, with the target's unit where it has one."""
    unit = SENSOR_UNITS.get(target)
    return MAGNITUDE_MEANS[kind] + (f" ({target}: {unit})" if unit else "")


def parse_fault(spec: str) -> Fault:
    """One scheduled fault; ValueError names what is wrong and what is allowed."""
    text = spec.strip()
    what, at, when = text.partition("@")
    if not at:
        raise ValueError(f"fault {spec!r} has no time: write KIND[:TARGET[:MAGNITUDE]]@SECONDS")
    try:
        time_s = float(when)
    except ValueError:
        raise ValueError(f"fault {spec!r}: time {when!r} is not a number of seconds") from None
    if not (math.isfinite(time_s) and time_s >= 0.0):
        raise ValueError(f"fault {spec!r}: time {when!r} must be >= 0 s")
    active = not what.startswith("-")
    kind, _, rest = what.lstrip("-").partition(":")
    target, _, magnitude_text = rest.partition(":")
    if kind not in KINDS:
        raise ValueError(f"fault {spec!r}: kind {kind!r} is not one of {', '.join(KINDS)}")
    if active and kind in MAGNITUDE_MEANS and not magnitude_text:
        raise ValueError(f"fault {spec!r}: {kind} needs a magnitude, {magnitude_meaning(kind, target)}: write "
                         f"{kind}:{target or 'TARGET'}:MAGNITUDE@{when}")
    try:
        magnitude = float(magnitude_text) if magnitude_text else 0.0
    except ValueError:
        raise ValueError(f"fault {spec!r}: magnitude {magnitude_text!r} is not a number") from None
    fault = Fault(kind=kind, target=target, magnitude=magnitude, active=active, time_s=time_s)
    try:
        fault.check()
    except ValueError as exc:
        raise ValueError(f"fault {spec!r}: {exc}") from None
    return fault


def parse_schedule(text: str) -> list[Fault]:
    """Every fault of a ``;``-separated schedule (empty text: none)."""
    return [parse_fault(part) for part in text.split(";") if part.strip()]
