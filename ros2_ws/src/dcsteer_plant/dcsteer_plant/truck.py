"""The simulated truck: the whole chapter 4 model in lockstep with the controllers.

:class:`Truck` composes the pump (4.1-4.6), the swash plate (4.11-4.13), the
closed circuit and actuator (4.7-4.10, 4.16), the linkage (4.14-4.15), the
kingpin load (4.17-4.22), the vehicle (4.24-4.29), the rear axle, the
handwheel with the clutch path, the driver, the sensors and the faults. A
ROS node calls, every control period,

    ``truck.step(commands, dt_s)``, then ``truck.measure()`` and ``truck.true_state()``.

Commands are checked first: a NaN, an inf or a value outside its physical
range is refused, the last valid commands are held and the refusal counted
(:attr:`TruckState.rejected_commands`), so the plant never integrates a NaN.
The same seed and the same commands give the same run, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

from dcsteer_plant import faults
from dcsteer_plant.cylinder import SteeringCylinder
from dcsteer_plant.driver import Driver, Scenario
from dcsteer_plant.load import KingpinLoad
from dcsteer_plant.pump import Pump, charge_flow_m3_s
from dcsteer_plant.sensors import Channel, NoiseSource
from dcsteer_plant.swash_plate import VALVE_VOLTAGE_MAX_V, SwashPlate
from dcsteer_plant.truck_parameters import TruckParameters
from dcsteer_plant.vehicle import RearAxle, Vehicle


@dataclass(frozen=True, slots=True)
class TruckCommands:
    """What the controllers and the supervisor command in one control period."""

    valve_voltage_v: float
    charge_pump_speed_rpm: float
    rear_wheel_angle_command_rad: float
    rear_axle_active: bool
    clutch_engaged: bool
    yaw_moment_request_nm: float
    handwheel_torque_command_nm: float
    deceleration_request_m_s2: float = 0.0  # the service brakes' (the supervisor's SAFE_STOP); 0: none
    valve_parked: bool = False  # the I/O module holds the plate at neutral; valve_voltage_v is not applied


IDLE_COMMANDS = TruckCommands(
    valve_voltage_v=0.0,
    charge_pump_speed_rpm=0.0,
    rear_wheel_angle_command_rad=0.0,
    rear_axle_active=False,
    clutch_engaged=False,
    yaw_moment_request_nm=0.0,
    handwheel_torque_command_nm=0.0,
)




@dataclass(frozen=True, slots=True)
class CommandRefusal:
    """A command the truck refused: its name, the value and the allowed range."""

    name: str
    value: Any  # what came: any type (mypyc cannot resolve a field annotated ``object``)
    low: float
    high: float

    def __str__(self) -> str:
        return f"{self.name} = {self.value!r} refused, allowed {self.low:g}..{self.high:g}"


@dataclass(frozen=True, slots=True)
class TruckState:
    """The true state (ground truth), SI units, angles positive left."""

    time_s: float
    piston_position_m: float
    piston_velocity_m_s: float
    piston_stuck: bool
    pressure_a_pa: float
    pressure_b_pa: float
    charge_pressure_pa: float
    beta: float
    valve_spool: float
    pump_speed_rpm: float
    pump_flow_m3_s: float
    pump_torque_nm: float
    load_force_n: float
    kingpin_moment_nm: float
    front_wheel_angle_rad: float
    rear_wheel_angle_rad: float
    speed_m_s: float
    lateral_velocity_m_s: float
    yaw_rate_rad_s: float
    lateral_acceleration_m_s2: float
    heading_rad: float
    x_m: float
    y_m: float
    front_lateral_force_n: float
    handwheel_angle_rad: float
    handwheel_rate_rad_s: float
    driver_torque_nm: float
    clutch_engaged: bool
    rear_axle_available: bool
    pump_shaft_energy_j: float
    pump_hydraulic_energy_j: float
    charge_hydraulic_energy_j: float
    piston_work_j: float
    stored_energy_j: float
    rejected_commands: int
    active_faults: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class Measurements:
    """Sensor readings; NaN for a dropped channel (the node publishes nothing for it)."""

    time_s: float
    piston_position_m: float
    piston_velocity_m_s: float
    output_angle_rad: float
    beta: float
    pressure_a_pa: float
    pressure_b_pa: float
    charge_pressure_pa: float
    pump_speed_rpm: float
    vehicle_speed_m_s: float
    yaw_rate_rad_s: float
    lateral_acceleration_m_s2: float
    rear_wheel_angle_rad: float
    rear_axle_available: bool
    handwheel_angle_rad: float
    handwheel_rate_rad_s: float
    handwheel_torque_nm: float

    # What the plant node publishes of a reading, field by field; the batch loop takes the same.
    def actuator_fields(self, piston_per_wheel_m_rad: float) -> dict[str, float]:
        """/actuator/state: the road wheel angle is the piston over r R_link (4.14)."""
        return {
            "position_m": self.piston_position_m,
            "velocity_m_s": self.piston_velocity_m_s,
            "output_angle_rad": self.output_angle_rad,
            "road_wheel_angle_rad": self.piston_position_m / piston_per_wheel_m_rad,
            "pressure_a_pa": self.pressure_a_pa,
            "pressure_b_pa": self.pressure_b_pa,
        }

    def pump_fields(self) -> dict[str, float]:
        """/pump/state."""
        return {
            "beta": self.beta,
            "shaft_speed_rpm": self.pump_speed_rpm,
            "charge_pressure_pa": self.charge_pressure_pa,
        }

    def handwheel_fields(self) -> dict[str, float]:
        """/handwheel/state."""
        return {
            "angle_rad": self.handwheel_angle_rad,
            "rate_rad_s": self.handwheel_rate_rad_s,
            "torque_nm": self.handwheel_torque_nm,
        }

    def vehicle_fields(self, piston_per_wheel_m_rad: float) -> dict[str, float]:
        """/vehicle/state (every ``graph.vehicle_period_steps``)."""
        return {
            "speed_m_s": self.vehicle_speed_m_s,
            "yaw_rate_rad_s": self.yaw_rate_rad_s,
            "lateral_accel_m_s2": self.lateral_acceleration_m_s2,
            "front_wheel_angle_rad": self.piston_position_m / piston_per_wheel_m_rad,
            "rear_wheel_angle_rad": self.rear_wheel_angle_rad,
        }


class Truck:
    """The simulated FL60 with its DC steer-by-wire system.

    Parameters
    ----------
    params : TruckParameters
        From :func:`dcsteer_plant.truck_parameters.load_truck_parameters`.
    scenario : Scenario
        The driver's task, the speed and the engine speed.
    seed : int
        Seed of the sensor noise.
    """

    def __init__(self, params: TruckParameters, scenario: Scenario, seed: int) -> None:
        self.params = params
        self.scenario = scenario
        self.seed = seed
        act = params.actuator
        self._lever_m = act.piston_per_wheel_m_rad
        self.pump = Pump(params.pump)
        self.swash_plate = SwashPlate(params.swash_plate)
        self.cylinder = SteeringCylinder(act, params.circuit, params.charge, params.equivalent_mass_kg)
        self.load = KingpinLoad(params.steering_geometry, params.vehicle.front_axle_load_n, params.vehicle.mass_kg)
        self.vehicle = Vehicle(params.vehicle)
        self.rear_axle = RearAxle(params.rear_axle)
        self.driver = Driver(scenario, params.driver, params.vehicle)
        self._front_share = params.vehicle.front_axle_load_n / (params.vehicle.mass_kg * 9.80665)
        self._lever_squared_m2 = self._lever_m**2
        self._tilt_sensor = act.position_sensor == "tilt"
        self.reset()

    def reset(self) -> None:
        """Back to t = 0: straight ahead, at rest hydraulically, the noise generator reseeded."""
        s = self.params.sensors
        self._noise = NoiseSource(self.seed)
        position_channel = (
            s.pitman_arm_angle_rad if self.params.actuator.position_sensor == "tilt" else s.piston_position_m
        )
        self.channels: dict[str, Channel] = {
            "piston_position": Channel(position_channel, self._noise),
            "beta": Channel(s.beta, self._noise),
            "pressure_a": Channel(s.pressure_pa, self._noise),
            "pressure_b": Channel(s.pressure_pa, self._noise),
            "charge_pressure": Channel(s.pressure_pa, self._noise),
            "pump_speed": Channel(s.pump_speed_rpm, self._noise),
            "vehicle_speed": Channel(s.vehicle_speed_m_s, self._noise),
            "yaw_rate": Channel(s.yaw_rate_rad_s, self._noise),
            "lateral_acceleration": Channel(s.lateral_acceleration_m_s2, self._noise),
            "rear_wheel_angle": Channel(s.rear_wheel_angle_rad, self._noise),
            "handwheel_angle": Channel(s.handwheel_angle_rad, self._noise),
            "handwheel_torque": Channel(s.handwheel_torque_nm, self._noise),
        }
        self._filtered_channels = [c for c in self.channels.values() if c.filtered]
        self.time_s = 0.0
        self.swash_plate.reset()
        self.cylinder.reset(0.0)
        self.load.reset()
        self.vehicle.reset(0.0, 0.0, 0.0)
        self.speed_m_s = self.scenario.speed_m_s
        self.rear_axle.angle_rad = 0.0
        self.driver.reset()
        self.handwheel_angle_rad = 0.0
        self.handwheel_rate_rad_s = 0.0
        self.driver_torque_nm = 0.0
        self.commands = IDLE_COMMANDS
        self._last_position_reading = (0.0, 0.0)
        self.rejected_commands = 0
        self.last_refusal: CommandRefusal | None = None
        self._pending: list[faults.Fault] = []
        self.active_faults: dict[tuple[str, str], faults.Fault] = {}
        self._refresh_fault_flags()
        self.pump_speed_rev_s = 0.0
        self.pump_torque_nm = 0.0
        self.load_force_n = 0.0
        self.energy_j = {"pump_shaft": 0.0, "pump_hydraulic": 0.0, "charge_hydraulic": 0.0, "piston_work": 0.0}
        self._initial_stored_j = self.stored_energy_j()

    # ---------------------------------------------------------------- inputs

    def inject(self, fault: faults.Fault) -> None:
        """Switch ``fault`` on or off at ``fault.time_s`` (now, if that has passed)."""
        fault.check()
        self._pending.append(fault)
        self._pending.sort(key=lambda f: f.time_s)

    def refusals(self, commands: TruckCommands) -> list[CommandRefusal]:
        """The commands that are not finite or outside their physical range, each with its range."""
        p = self.params
        ranges = (
            ("valve_voltage_v", -VALVE_VOLTAGE_MAX_V, VALVE_VOLTAGE_MAX_V),
            ("charge_pump_speed_rpm", 0.0, p.charge.max_speed_rpm),
            ("rear_wheel_angle_command_rad", -p.rear_axle.angle_max_rad, p.rear_axle.angle_max_rad),
            ("yaw_moment_request_nm", -p.vehicle.yaw_moment_max_nm, p.vehicle.yaw_moment_max_nm),
            ("deceleration_request_m_s2", 0.0, p.vehicle.deceleration_max_m_s2),
            ("handwheel_torque_command_nm", -p.handwheel.device_torque_max_nm, p.handwheel.device_torque_max_nm),
        )
        refused = [
            CommandRefusal(name, value, low, high)
            for name, low, high in ranges
            if not isinstance(value := getattr(commands, name), (int, float)) or not low <= value <= high
        ]
        refused += [CommandRefusal(name, getattr(commands, name), 0.0, 1.0)
                    for name in ("rear_axle_active", "clutch_engaged")
                    if not isinstance(getattr(commands, name), bool)]
        return refused

    def validate(self, commands: TruckCommands) -> bool:
        """True if every command is finite and inside its physical range."""
        return not self.refusals(commands)

    def change_hydraulics(self, params: TruckParameters) -> None:
        """Go on with the pump (its losses, 4.4) and the oil's bulk modulus of ``params`` from now, the state
        kept: a pump that wears, oil that warms. ValueError names any other parameter that differs, since
        nothing else of a truck changes while it drives."""
        differing = [f.name for f in fields(TruckParameters) if f.name not in ("pump", "circuit")
                     and getattr(params, f.name) != getattr(self.params, f.name)]
        differing += [f"circuit.{f.name}" for f in fields(params.circuit) if f.name != "bulk_modulus_pa"
                      and getattr(params.circuit, f.name) != getattr(self.params.circuit, f.name)]
        if differing:
            raise ValueError(f"only the pump and circuit.bulk_modulus_pa change while the truck drives, "
                             f"not {', '.join(differing)}")
        self.params = params
        self.pump = Pump(params.pump)
        self.cylinder.change_bulk_modulus(params.circuit.bulk_modulus_pa)

    # ------------------------------------------------------------- stepping

    def step(self, commands: TruckCommands, dt_s: float) -> None:
        """Advance by ``dt_s`` with ``commands`` held (the last valid ones if these are refused)."""
        if not (dt_s > 0.0 and math.isfinite(dt_s)):
            raise ValueError(f"step dt_s = {dt_s!r} must be a positive finite number")
        refused = self.refusals(commands)
        if refused:
            # Each refused command keeps its last valid value, but the valve is parked: a held voltage
            # would drive the swash plate to its stop, the I/O module holds it at neutral.
            held = {r.name: getattr(self.commands, r.name) for r in refused}
            if "valve_voltage_v" in held:
                held.update(valve_voltage_v=0.0, valve_parked=True)
            commands = replace(commands, **held)
            self.rejected_commands += 1
            self.last_refusal = refused[0]
        self.commands = commands
        substeps = self.params.integrator.substeps
        h = dt_s / substeps
        for _ in range(substeps):
            self._apply_due_faults()
            self._advance(h)

    @property
    def stands_braked(self) -> bool:
        """True when the truck stands with the service brakes asked to stop it (the supervisor's SAFE_STOP)."""
        return self.speed_m_s == 0.0 and self.commands.deceleration_request_m_s2 > 0.0

    def _apply_due_faults(self) -> None:
        while self._pending and self._pending[0].time_s <= self.time_s + 1e-12:
            fault = self._pending.pop(0)
            key = (fault.kind, fault.target)
            if fault.active:
                self.active_faults[key] = fault
            else:
                self.active_faults.pop(key, None)
            if fault.kind in faults.SENSOR_KINDS:
                self._apply_sensor_fault(fault)
            self._refresh_fault_flags()

    def _refresh_fault_flags(self) -> None:
        """The faults the model asks about every step, looked up once per change rather than per step."""
        self._pump_lost = self._has(faults.PUMP_LOSS)
        self._valve_stuck = self._has(faults.VALVE_STUCK)
        self._plate_stuck = self._has(faults.SWASH_PLATE_STUCK)
        burst_ab = self._has(faults.HOSE_BURST, "ab")
        self._burst_a = burst_ab or self._has(faults.HOSE_BURST, "a")
        self._burst_b = burst_ab or self._has(faults.HOSE_BURST, "b")
        self._rear_axle_available = not self._has(faults.REAR_ACTUATOR_UNAVAILABLE)

    def _apply_sensor_fault(self, fault: faults.Fault) -> None:
        channel = self.channels[fault.target]
        if fault.kind == faults.SENSOR_STUCK:
            channel.stuck = fault.active
        elif fault.kind == faults.SENSOR_DROPOUT:
            channel.dropped = fault.active
        elif fault.kind == faults.SENSOR_NOISE:
            channel.extra_noise_std = abs(fault.magnitude) if fault.active else 0.0
        else:
            channel.drift_rate = fault.magnitude if fault.active else 0.0
            channel.drift_start_s = self.time_s

    def _has(self, kind: str, target: str = "") -> bool:
        return (kind, target) in self.active_faults

    def _advance(self, h: float) -> None:
        p = self.params
        cmd = self.commands
        cyl = self.cylinder
        lever = self._lever_m
        scenario = self.scenario
        veh = self.vehicle

        engine_rpm = min(p.pump.engine_max_speed_rpm, scenario.engine_speed_at(self.time_s))
        self.pump_speed_rev_s = 0.0 if self._pump_lost else engine_rpm * p.pump.drive_ratio / 60.0
        charge_above_tank = cyl.pressure_charge_pa - p.circuit.tank_pressure_pa
        supply = min(1.0, max(0.0, charge_above_tank / p.charge.relief_above_tank_pa))
        plate = self.swash_plate
        voltage_v = plate.neutral_voltage_v() if cmd.valve_parked else cmd.valve_voltage_v
        plate.step(h, voltage_v, supply, self._valve_stuck, self._plate_stuck)
        dp = cyl.pressure_b_pa - cyl.pressure_a_pa
        pump_flow, pump_conductance = self.pump.flow(plate.beta, self.pump_speed_rev_s, dp)
        charge_flow = charge_flow_m3_s(p.charge, cmd.charge_pump_speed_rpm)

        # Kingpin load (4.15, 4.22): moment at the kingpins to force at the piston through r R_link.
        wheel_angle = cyl.position_m / lever
        traction_difference = 2.0 * cmd.yaw_moment_request_nm / p.steering_geometry.front_track_m * self._front_share
        moment, stiffness = self.load.moment(
            wheel_angle,
            lateral_force_n=veh.front_force_n,
            lateral_force_slope_n_rad=veh.front_force_slope_n_rad,
            force_limit_n=veh.force_limits_n[0],
            lateral_acceleration_m_s2=veh.lateral_acceleration_m_s2,
            traction_difference_n=traction_difference,
        )
        force = moment / lever
        stiffness_x = stiffness / self._lever_squared_m2
        damping_x = 0.0
        gear = p.steering_gear
        if cmd.clutch_engaged:
            ratio = gear.ratio
            mechanical_angle = self.handwheel_angle_rad / ratio
            force += (
                gear.clutch_stiffness_nm_rad * (mechanical_angle - wheel_angle)
                + gear.clutch_damping_nm_s_rad * self.handwheel_rate_rad_s / ratio
            ) / lever
            stiffness_x += gear.clutch_stiffness_nm_rad / self._lever_squared_m2
            damping_x += gear.clutch_damping_nm_s_rad / self._lever_squared_m2
        self.load_force_n = force
        cyl.step(
            h,
            pump_flow_m3_s=pump_flow,
            pump_conductance_m3_s_pa=pump_conductance,
            charge_flow_m3_s=charge_flow,
            control_flow_m3_s=plate.control_flow_m3_s,
            external_force_n=force,
            external_stiffness_n_m=stiffness_x,
            external_damping_n_s_m=damping_x,
            burst_a=self._burst_a,
            burst_b=self._burst_b,
            bypass_conductance_m3_s_pa=p.circuit.clutch_bypass_conductance_m3_s_pa if cmd.clutch_engaged else 0.0,
        )
        new_wheel_angle = cyl.position_m / lever
        self.load.update_twist(new_wheel_angle - wheel_angle, self.speed_m_s, h)

        self._advance_handwheel(h, new_wheel_angle, cyl.velocity_m_s / lever)
        self.rear_axle.step(
            h,
            cmd.rear_wheel_angle_command_rad,
            cmd.rear_axle_active,
            self._rear_axle_available,
        )
        yaw_moment = cmd.yaw_moment_request_nm
        veh.step(h, new_wheel_angle, self.rear_axle.angle_rad, yaw_moment, self.speed_m_s)
        # The service brakes slow the truck at the rate asked by the supervisor or the driver's foot, whichever
        # is more, down to a stand (no rolling back).
        deceleration = max(cmd.deceleration_request_m_s2, self.driver.deceleration_m_s2(veh.x_m))
        self.speed_m_s = max(0.0, self.speed_m_s - deceleration * h)

        # Energy bookkeeping for the power balance check.
        dp_new = cyl.pressure_b_pa - cyl.pressure_a_pa
        self.pump_torque_nm = self.pump.shaft_torque_nm(plate.beta, self.pump_speed_rev_s, dp_new)
        energy = self.energy_j
        energy["pump_shaft"] += self.pump_torque_nm * 2.0 * math.pi * self.pump_speed_rev_s * h
        energy["pump_hydraulic"] += cyl.pump_flow_m3_s * dp_new * h
        energy["charge_hydraulic"] += charge_flow * (cyl.pressure_charge_pa - p.circuit.tank_pressure_pa) * h
        energy["piston_work"] += (
            (cyl.area_b_m2 * cyl.pressure_b_pa - cyl.area_a_m2 * cyl.pressure_a_pa) * cyl.velocity_m_s * h
        )
        if self._filtered_channels:
            position_value = self._position_sensor_value()
            for channel in self._filtered_channels:
                channel.track(position_value, h)
        self.time_s += h

    def _advance_handwheel(self, h: float, wheel_angle: float, wheel_rate: float) -> None:
        """Rim inertia with the device torque, the driver's hands and (clutch) the gear's reaction."""
        p = self.params
        hw = p.handwheel
        v = self.vehicle
        target = self.driver.handwheel_target_rad(self.time_s, v.x_m, v.y_m, v.heading_rad, self.speed_m_s)
        hands = (
            hw.hands_stiffness_nm_rad * (target - self.handwheel_angle_rad)
            - hw.hands_damping_nm_s_rad * self.handwheel_rate_rad_s
        )
        self.driver_torque_nm = max(-hw.hands_torque_max_nm, min(hw.hands_torque_max_nm, hands))
        torque = self.driver_torque_nm + self.commands.handwheel_torque_command_nm
        if self.commands.clutch_engaged:
            gear = p.steering_gear
            ratio = gear.ratio
            reaction = gear.clutch_stiffness_nm_rad * (
                self.handwheel_angle_rad / ratio - wheel_angle
            ) + gear.clutch_damping_nm_s_rad * (self.handwheel_rate_rad_s / ratio - wheel_rate)
            torque -= reaction / ratio
        # Damping implicit, so a stiff column damper cannot destabilize the step.
        rate = (self.handwheel_rate_rad_s + h * torque / hw.inertia_kg_m2) / (
            1.0 + h * hw.damping_nm_s_rad / hw.inertia_kg_m2
        )
        self.handwheel_rate_rad_s = rate
        self.handwheel_angle_rad += h * rate

    def _position_sensor_value(self) -> float:
        """What the position sensor sees: Pitman arm angle (tilt) or piston position."""
        if self._tilt_sensor:
            return self.cylinder.position_m / self.params.actuator.pitch_radius_m
        return self.cylinder.position_m

    # --------------------------------------------------------------- outputs

    def stored_energy_j(self) -> float:
        """Compression energy of the oil above tank pressure, :math:`\\sum C_H p^2 / 2`."""
        cyl = self.cylinder
        cap_a, cap_b = cyl.capacitances(cyl.position_m)
        tank = self.params.circuit.tank_pressure_pa
        return 0.5 * (
            cap_a * (cyl.pressure_a_pa - tank) ** 2
            + cap_b * (cyl.pressure_b_pa - tank) ** 2
            + cyl.charge_capacitance_m3_pa * (cyl.pressure_charge_pa - tank) ** 2
        )

    def true_state(self) -> TruckState:
        """The ground truth now."""
        cyl, veh = self.cylinder, self.vehicle
        energy = self.energy_j
        return TruckState(
            time_s=self.time_s,
            piston_position_m=cyl.position_m,
            piston_velocity_m_s=cyl.velocity_m_s,
            piston_stuck=cyl.stuck,
            pressure_a_pa=cyl.pressure_a_pa,
            pressure_b_pa=cyl.pressure_b_pa,
            charge_pressure_pa=cyl.pressure_charge_pa,
            beta=self.swash_plate.beta,
            valve_spool=self.swash_plate.spool,
            pump_speed_rpm=self.pump_speed_rev_s * 60.0,
            pump_flow_m3_s=cyl.pump_flow_m3_s,
            pump_torque_nm=self.pump_torque_nm,
            load_force_n=self.load_force_n,
            kingpin_moment_nm=self.load.moment_nm,
            front_wheel_angle_rad=cyl.position_m / self._lever_m,
            rear_wheel_angle_rad=self.rear_axle.angle_rad,
            speed_m_s=self.speed_m_s,
            lateral_velocity_m_s=veh.lateral_velocity_m_s,
            yaw_rate_rad_s=veh.yaw_rate_rad_s,
            lateral_acceleration_m_s2=veh.lateral_acceleration_m_s2,
            heading_rad=veh.heading_rad,
            x_m=veh.x_m,
            y_m=veh.y_m,
            front_lateral_force_n=veh.front_force_n,
            handwheel_angle_rad=self.handwheel_angle_rad,
            handwheel_rate_rad_s=self.handwheel_rate_rad_s,
            driver_torque_nm=self.driver_torque_nm,
            clutch_engaged=self.commands.clutch_engaged,
            rear_axle_available=self._rear_axle_available,
            pump_shaft_energy_j=energy["pump_shaft"],
            pump_hydraulic_energy_j=energy["pump_hydraulic"],
            charge_hydraulic_energy_j=energy["charge_hydraulic"],
            piston_work_j=energy["piston_work"],
            stored_energy_j=self.stored_energy_j() - self._initial_stored_j,
            rejected_commands=self.rejected_commands,
            active_faults=tuple(sorted(f"{kind}:{target}" if target else kind for kind, target in self.active_faults)),
        )

    def measure(self) -> Measurements:
        """The sensor readings now (each channel at its own update rate)."""
        t = self.time_s
        ch = self.channels
        cyl, veh = self.cylinder, self.vehicle
        position_reading = ch["piston_position"].read(self._position_sensor_value(), t)
        if self._tilt_sensor:
            output_angle = position_reading
            position = position_reading * self.params.actuator.pitch_radius_m
        else:
            output_angle = 0.0
            position = position_reading
        # The ECU differentiates the position reading (no velocity sensor on the rig or truck).
        last_time, last_position = self._last_position_reading
        velocity = (position - last_position) / (t - last_time) if t > last_time else 0.0
        self._last_position_reading = (t, position)
        return Measurements(
            time_s=t,
            piston_position_m=position,
            piston_velocity_m_s=velocity,
            output_angle_rad=output_angle,
            beta=ch["beta"].read(self.swash_plate.beta, t),
            pressure_a_pa=ch["pressure_a"].read(cyl.pressure_a_pa, t),
            pressure_b_pa=ch["pressure_b"].read(cyl.pressure_b_pa, t),
            charge_pressure_pa=ch["charge_pressure"].read(cyl.pressure_charge_pa, t),
            pump_speed_rpm=ch["pump_speed"].read(self.pump_speed_rev_s * 60.0, t),
            vehicle_speed_m_s=ch["vehicle_speed"].read(self.speed_m_s, t),
            yaw_rate_rad_s=ch["yaw_rate"].read(veh.yaw_rate_rad_s, t),
            lateral_acceleration_m_s2=ch["lateral_acceleration"].read(veh.lateral_acceleration_m_s2, t),
            rear_wheel_angle_rad=ch["rear_wheel_angle"].read(self.rear_axle.angle_rad, t),
            rear_axle_available=self._rear_axle_available,
            handwheel_angle_rad=ch["handwheel_angle"].read(self.handwheel_angle_rad, t),
            handwheel_rate_rad_s=self.handwheel_rate_rad_s,
            handwheel_torque_nm=ch["handwheel_torque"].read(self.driver_torque_nm, t),
        )
