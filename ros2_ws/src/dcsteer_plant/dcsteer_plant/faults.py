"""Faults the simulated truck can be given, each switched on or off at a time.

The kinds are the constants of dcsteer_msgs/FaultInjection. Sensor faults
name their channel in ``target`` (:data:`SENSOR_TARGETS`); a hose burst names
``"a"``, ``"b"`` or ``"ab"`` (both lines open: the front axle casters).
"""

from __future__ import annotations

from dataclasses import dataclass

PUMP_LOSS = "pump_loss"
SWASH_PLATE_STUCK = "swash_plate_stuck"
VALVE_STUCK = "valve_stuck"
HOSE_BURST = "hose_burst"
SENSOR_STUCK = "sensor_stuck"
SENSOR_DRIFT = "sensor_drift"
SENSOR_NOISE = "sensor_noise"
SENSOR_DROPOUT = "sensor_dropout"
REAR_ACTUATOR_UNAVAILABLE = "rear_actuator_unavailable"

KINDS = (
    PUMP_LOSS,
    SWASH_PLATE_STUCK,
    VALVE_STUCK,
    HOSE_BURST,
    SENSOR_STUCK,
    SENSOR_DRIFT,
    SENSOR_NOISE,
    SENSOR_DROPOUT,
    REAR_ACTUATOR_UNAVAILABLE,
)
SENSOR_KINDS = (SENSOR_STUCK, SENSOR_DRIFT, SENSOR_NOISE, SENSOR_DROPOUT)
#: Each sensor a fault can target, and the unit of its reading: a sensor fault's magnitude is in it (a drift's
#: per second). The position sensor is the Pitman arm's tilt sensor on the single rack (section 7.1.4), the
#: cylinder's position sensor on the linear actuator.
SENSOR_UNITS = {
    "piston_position": "rad on the single rack (the Pitman arm's tilt sensor), m on the linear cylinder",
    "beta": "1 (the normalized swash-plate angle)",
    "pressure_a": "Pa",
    "pressure_b": "Pa",
    "charge_pressure": "Pa",
    "pump_speed": "rev/min",
    "vehicle_speed": "m/s",
    "yaw_rate": "rad/s",
    "lateral_acceleration": "m/s^2",
    "rear_wheel_angle": "rad",
    "handwheel_angle": "rad",
    "handwheel_torque": "N m",
}
SENSOR_TARGETS = tuple(SENSOR_UNITS)
HOSE_TARGETS = ("a", "b", "ab")


@dataclass(frozen=True)
class Fault:
    """Switch fault ``kind`` on ``target`` on (``active``) or off at ``time_s``.

    ``magnitude`` is the drift rate (sensor unit per second) or the extra noise
    standard deviation (sensor unit); 0 for the other kinds.
    """

    kind: str
    target: str
    magnitude: float
    active: bool
    time_s: float

    def check(self) -> None:
        """Raise ValueError if the fault names an unknown kind or target."""
        if self.kind not in KINDS:
            raise ValueError(f"fault kind {self.kind!r} is not one of {', '.join(KINDS)}")
        if self.kind in SENSOR_KINDS and self.target not in SENSOR_TARGETS:
            raise ValueError(f"sensor fault target {self.target!r} is not one of {', '.join(SENSOR_TARGETS)}")
        if self.kind == HOSE_BURST and self.target not in HOSE_TARGETS:
            raise ValueError(f"hose burst target {self.target!r} is not one of {', '.join(HOSE_TARGETS)}")
        if not (self.magnitude == self.magnitude and abs(self.magnitude) < float("inf")):
            raise ValueError(f"fault magnitude {self.magnitude!r} is not finite")
