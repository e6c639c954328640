"""The truck's side of the graph (no rclpy): what it says on each sensor topic, and what each command sets.

The simulated plant publishes these fields, the CAN-wired truck encodes
them into its frames, and the ROS-free loop (``dcsteer_bench.ros_free_loop``)
hands them to the controllers' cores: a new field of a reading or a command
is one edit here. Topics and command names are those of
:data:`dcsteer_common.streams.TRUCK_SENSORS` and ``TRUCK_COMMANDS``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any

from dcsteer_common.streams import STREAMS, TRUCK_SENSORS
from dcsteer_plant.truck import Measurements, TruckCommands

#: Each sensor topic's fields from one reading and the piston travel per road wheel radian (m/rad, 4.14).
READINGS: dict[str, Callable[[Measurements, float], dict[str, Any]]] = {
    "actuator/state": lambda m, lever: m.actuator_fields(lever),
    "pump/state": lambda m, lever: m.pump_fields(),
    "handwheel/state": lambda m, lever: m.handwheel_fields(),
    "vehicle/state": lambda m, lever: m.vehicle_fields(lever),
    "rear_axle/state": lambda m, lever: {"angle_rad": m.rear_wheel_angle_rad, "available": m.rear_axle_available},
}



@dataclass(frozen=True)
class ParkedValve:
    """The valve command of a front silenced by the supervisor's word, or whose frames stopped: the truck's
    I/O module holds the plate at neutral itself (``TruckCommands.valve_parked``, ``SwashPlate``)."""

    voltage_v: float = 0.0


PARKED_VALVE = ParkedValve()

#: What each command the truck takes (by its name in TRUCK_COMMANDS) sets of its commands.
APPLY: dict[str, Callable[[Any], dict[str, Any]]] = {
    "valve": lambda m: {"valve_voltage_v": m.voltage_v, "valve_parked": isinstance(m, ParkedValve)},
    "charge_pump": lambda m: {"charge_pump_speed_rpm": m.speed_rpm},
    "handwheel_torque": lambda m: {"handwheel_torque_command_nm": m.torque_nm},
    "rear_axle": lambda m: {"rear_wheel_angle_command_rad": m.angle_rad, "rear_axle_active": m.active},
    "clutch": lambda m: {"clutch_engaged": m.engaged},
    "yaw_request": lambda m: {"yaw_moment_request_nm": m.yaw_moment_nm if m.active else 0.0,
                              "deceleration_request_m_s2": m.deceleration_m_s2},
}


def sensor_topics_at(step: int, vehicle_period_steps: int) -> tuple[str, ...]:
    """The sensor topics that carry a reading of ``step`` (the vehicle's every ``vehicle_period_steps``)."""
    return tuple(t for t in TRUCK_SENSORS if STREAMS[t].due_at(step, vehicle_period_steps))


def readings(m: Measurements, piston_per_wheel_m_rad: float, topics: tuple[str, ...]) -> dict[str, dict[str, Any]]:
    """The fields of each of ``topics`` from reading ``m``."""
    return {topic: READINGS[topic](m, piston_per_wheel_m_rad) for topic in topics}


def apply_commands(commands: TruckCommands, received: Mapping[str, Any]) -> TruckCommands:
    """``commands`` set by each received command message, by command name (None: not received, held)."""
    changes: dict[str, Any] = {}
    for name, msg in received.items():
        if msg is not None:
            changes.update(APPLY[name](msg))
    return replace(commands, **changes) if changes else commands
