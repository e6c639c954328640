"""The limits that the controllers enforce and the fail-safe supervisor checks.

One file per actuator configuration (``share/dcsteer_common/config/
limits_<actuator>.yaml``, under the parameter prefix ``limits.``) is given
to every node of the graph, so the setpoint generator, the ARC, the
swash-plate controller and the supervisor can never disagree on them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from dcsteer_common.config import share_path
from dcsteer_common.spec import load_yaml, quantity

ACTUATORS = ("single_rack", "linear")
#: Where SteeringLimits' parameters live: limits_<actuator>.yaml gives them to every node under ``/**``.
LIMITS_PREFIX = "limits."


@dataclass(frozen=True)
class SteeringLimits:
    """Limits shared by every node, units in the names."""

    piston_position_max_m: float = quantity(0.005, 0.5, "m", "largest commanded piston travel from mid-stroke")
    piston_velocity_max_m_s: float = quantity(0.001, 1.0, "m/s", "largest commanded piston speed (appendix A)")
    road_wheel_angle_max_rad: float = quantity(0.05, 1.0, "rad", "largest front road wheel angle")
    beta_max: float = quantity(0.1, 1.0, "1", "largest commanded normalized swash-plate angle")
    valve_voltage_max_v: float = quantity(1.0, 10.0, "V", "largest proportional valve voltage (eq. 4.11)")
    rear_wheel_angle_max_rad: float = quantity(0.0, 0.5, "rad", "largest rear-axle wheel angle")
    rear_wheel_rate_max_rad_s: float = quantity(0.01, 2.0, "rad/s", "largest rear-axle steering rate")
    yaw_moment_max_nm: float = quantity(0.0, 1e5, "N m", "largest differential-braking yaw moment requested")
    deceleration_max_m_s2: float = quantity(0.0, 10.0, "m/s^2", "largest deceleration asked of the service brakes")
    handwheel_torque_max_nm: float = quantity(0.5, 50.0, "N m", "largest feel torque of the tactile device")
    input_timeout_s: float = quantity(0.001, 1.0, "s", "age after which an input counts as missing")


def limits_file(actuator: str) -> Path:
    """The installed limits file of an actuator configuration."""
    if actuator not in ACTUATORS:
        raise ValueError(f"actuator {actuator!r} is not one of {', '.join(ACTUATORS)}")
    return share_path("dcsteer_common", f"config/limits_{actuator}.yaml")


def load_limits(actuator: str) -> SteeringLimits:
    """Read the limits of ``actuator`` for a ROS-free run."""
    return load_yaml(SteeringLimits, limits_file(actuator), "/**", prefix=LIMITS_PREFIX)
