"""ROS-free closed loop: the truck with a plain position servo, for benchmarks and tests.

The servo is a stand-in for dcsteer_control (the ARC and the swash-plate
controller), just enough to close the loop: the handwheel angle over the
steering ratio is the road wheel setpoint, a proportional law on the
measured piston position asks for a swash-plate angle, and a proportional
law on the measured swash-plate angle gives the valve voltage.
"""

from __future__ import annotations

from dataclasses import dataclass

from dcsteer_plant.truck import Measurements, Truck, TruckCommands


@dataclass(frozen=True)
class ServoGains:
    """Gains of the stand-in servo."""

    position_gain_1_m: float
    beta_gain_v: float
    charge_pump_speed_rpm: float


class PositionServo:
    """Handwheel to piston position to swash plate to valve voltage, proportional."""

    def __init__(self, truck: Truck, gains: ServoGains) -> None:
        self.gains = gains
        self.ratio = truck.params.driver.steering_ratio
        self.lever_m = truck.params.actuator.piston_per_wheel_m_rad
        self.stop_m = 0.45 * truck.params.actuator.stroke_m

    def commands(self, reading: Measurements) -> TruckCommands:
        """Commands for the next control period."""
        g = self.gains
        setpoint = reading.handwheel_angle_rad / self.ratio * self.lever_m
        setpoint = max(-self.stop_m, min(self.stop_m, setpoint))
        beta_command = max(-1.0, min(1.0, g.position_gain_1_m * (setpoint - reading.piston_position_m)))
        voltage = max(-10.0, min(10.0, g.beta_gain_v * (beta_command - reading.beta)))
        return TruckCommands(
            valve_voltage_v=voltage,
            charge_pump_speed_rpm=g.charge_pump_speed_rpm,
            rear_wheel_angle_command_rad=0.0,
            rear_axle_active=False,
            clutch_engaged=False,
            yaw_moment_request_nm=0.0,
            handwheel_torque_command_nm=0.0,
        )


# Appendix A.2.1 charge pump speed; gains that hold the single rack within a millimetre.
DEFAULT_GAINS = ServoGains(position_gain_1_m=200.0, beta_gain_v=40.0, charge_pump_speed_rpm=4562.0)


def run(truck: Truck, servo: PositionServo, duration_s: float, dt_s: float) -> None:
    """Drive ``truck`` for ``duration_s`` in lockstep with ``servo`` at the control period ``dt_s``."""
    steps = round(duration_s / dt_s)
    for _ in range(steps):
        truck.step(servo.commands(truck.measure()), dt_s)
