"""Parameter sets of the simulated truck, with units and ranges, no numbers.

The numbers live in ``config/fl60_truck.yaml`` (pump, circuit, swash plate,
vehicle, sensors, driver) and in one actuator file per configuration
(``config/actuator_single_rack.yaml``, ``config/actuator_linear.yaml``),
all under the node key ``plant``. :func:`load_truck_parameters` merges a
truck file and an actuator file into one :class:`TruckParameters`.

Pressures are absolute unless a name says ``above_tank``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from dcsteer_common.config import share_path
from dcsteer_common.node_launch import TRUCK_MODEL_FILES
from dcsteer_common.spec import build, choice, integer, quantity, read_parameter_file

NODE_KEY = "plant"
POSITION_SENSORS = ("tilt", "linear_transducer")
OUTPUTS = ("rotary", "linear")


@dataclass(frozen=True)
class PumpParameters:
    """DC pump (eqs. 4.1-4.6) and what drives it."""

    displacement_m3_rev: float = quantity(1e-6, 1e-3, "m^3/rev", "V_d, full displacement (table 7.3)")
    rated_speed_rpm: float = quantity(100.0, 10000.0, "rev/min", "speed that normalizes n in the loss tables")
    rated_pressure_pa: float = quantity(1e6, 1e8, "Pa", "pressure difference that normalizes dp in the loss tables")
    drive_ratio: float = quantity(0.1, 10.0, "1", "pump shaft speed per engine speed")
    engine_idle_speed_rpm: float = quantity(100.0, 2000.0, "rev/min", "lowest running engine speed")
    engine_max_speed_rpm: float = quantity(500.0, 10000.0, "rev/min", "governed engine speed")
    k_q_001: float = quantity(0.0, 0.2, "1", "K_Q(0,0,1): laminar leakage per dp, fraction of rated flow")
    k_q_011: float = quantity(0.0, 0.2, "1", "K_Q(0,1,1): speed-dependent leakage, fraction of rated flow")
    k_q_101: float = quantity(0.0, 0.2, "1", "K_Q(1,0,1): displacement-dependent leakage, fraction of rated flow")
    k_q_002: float = quantity(0.0, 0.2, "1", "K_Q(0,0,2): turbulent leakage, fraction of rated flow")
    k_t_000: float = quantity(0.0, 0.2, "1", "K_T(0,0,0): breakaway torque, fraction of rated torque")
    k_t_010: float = quantity(0.0, 0.2, "1", "K_T(0,1,0): viscous torque, fraction of rated torque")
    k_t_020: float = quantity(0.0, 0.2, "1", "K_T(0,2,0): churning torque, fraction of rated torque")
    k_t_001: float = quantity(0.0, 0.2, "1", "K_T(0,0,1): pressure friction, fraction of rated torque")
    k_t_101: float = quantity(0.0, 0.2, "1", "K_T(1,0,1): swash-plate pressure friction, fraction of rated torque")


@dataclass(frozen=True)
class ChargeParameters:
    """Charge pump, its relief valve and the check valves to the main lines."""

    displacement_m3_rev: float = quantity(1e-7, 1e-4, "m^3/rev", "charge pump displacement (section 7.1.6)")
    volumetric_efficiency: float = quantity(0.5, 1.0, "1", "eta_vol of the charge pump (A.2)")
    max_speed_rpm: float = quantity(100.0, 20000.0, "rev/min", "largest charge pump motor speed")
    relief_above_tank_pa: float = quantity(1e5, 1e7, "Pa", "charge relief cracking pressure above tank")
    relief_conductance_m3_s_pa: float = quantity(1e-12, 1e-6, "m^3/(s Pa)", "charge relief flow per Pa over cracking")
    check_cracking_pa: float = quantity(0.0, 1e6, "Pa", "check valve cracking pressure")
    check_conductance_m3_s_pa: float = quantity(1e-12, 1e-6, "m^3/(s Pa)", "check valve flow per Pa over cracking")
    line_volume_m3: float = quantity(1e-6, 1e-2, "m^3", "charge gallery, filter and hose volume")


@dataclass(frozen=True)
class CircuitParameters:
    """Fluid, tank and high-pressure relief valves of the closed circuit (eqs. 4.7-4.10)."""

    tank_pressure_pa: float = quantity(5e4, 5e5, "Pa", "reservoir pressure, absolute")
    bulk_modulus_pa: float = quantity(1e8, 3e9, "Pa", "K, effective bulk modulus of oil and hoses")
    relief_above_low_side_pa: float = quantity(1e6, 5e7, "Pa", "high-pressure relief cracking pressure over the "
                                               "low side (the charge gallery), into which it relieves")
    relief_conductance_m3_s_pa: float = quantity(1e-12, 1e-6, "m^3/(s Pa)", "relief flow per Pa over cracking")
    cavitation_conductance_m3_s_pa: float = quantity(1e-12, 1e-5, "m^3/(s Pa)", "refill from tank below tank pressure")
    hose_burst_conductance_m3_s_pa: float = quantity(1e-12, 1e-5, "m^3/(s Pa)", "flow per Pa out of a burst hose")
    clutch_bypass_conductance_m3_s_pa: float = quantity(
        0.0, 1e-5, "m^3/(s Pa)", "A-B bypass valve opened with the clutch, flow per Pa (section 6.1)"
    )


@dataclass(frozen=True)
class SwashPlateParameters:
    """Proportional valve (4.11, 4.12) and control cylinder (4.13)."""

    valve_gain_1_v: float = quantity(0.01, 1.0, "1/V", "D_sv, normalized spool position per volt")
    valve_natural_frequency_rad_s: float = quantity(10.0, 5000.0, "rad/s", "omega_sv")
    valve_damping_ratio: float = quantity(0.1, 2.0, "1", "zeta_sv")
    valve_flow_gain_m3_s: float = quantity(1e-6, 1e-2, "m^3/s", "C_Q, flow at full spool and nominal charge pressure")
    valve_overlap_fraction: float = quantity(0.0, 0.5, "1", "spool overlap: share of the spool travel without flow")
    valve_pressure_gain_m3_s_pa: float = quantity(0.0, 1e-9, "m^3/(s Pa)", "C_QP, flow lost per Pa of load pressure")
    control_bore_m: float = quantity(0.005, 0.1, "m", "control cylinder bore (appendix A)")
    control_stroke_m: float = quantity(0.005, 0.2, "m", "H_c, control cylinder stroke for beta -1 to 1 (appendix A)")
    spring_pressure_full_pa: float = quantity(0.0, 5e6, "Pa", "P_L that holds the swash plate at beta = 1")
    neutral_return_time_s: float = quantity(
        0.005, 5.0, "s", "time constant with which the truck's I/O module returns a parked valve's plate to "
        "neutral, through the valve, on its plate-angle sensor")


@dataclass(frozen=True)
class ActuatorParameters:
    """Steering cylinder (4.16) and its output (4.14, 4.15); one file per configuration."""

    output: str = choice(OUTPUTS, "rotary (single rack, sector shaft) or linear (cylinder on the tie rod)")
    bore_m: float = quantity(0.01, 0.3, "m", "piston diameter")
    rod_a_m: float = quantity(0.0, 0.2, "m", "rod diameter on side A (0: none)")
    rod_b_m: float = quantity(0.0, 0.2, "m", "rod diameter on side B (0: none)")
    stroke_m: float = quantity(0.01, 1.0, "m", "H, end stop to end stop")
    pitch_radius_m: float = quantity(0.005, 1.0, "m", "r: sector pitch radius, or steering arm for a linear cylinder")
    linkage_ratio: float = quantity(0.1, 10.0, "1", "R_link, output angle per road wheel angle (4.14)")
    moving_mass_kg: float = quantity(0.1, 1000.0, "kg", "piston, rack or rods and sector, at the piston")
    viscous_damping_n_s_m: float = quantity(0.0, 1e6, "N s/m", "b")
    coulomb_friction_n: float = quantity(0.0, 1e5, "N", "F_c, sliding friction")
    breakaway_friction_n: float = quantity(0.0, 1e5, "N", "static friction the piston must overcome to start")
    internal_leakage_m3_s_pa: float = quantity(0.0, 1e-9, "m^3/(s Pa)", "Q_s,i per Pa from A to B")
    dead_volume_m3: float = quantity(0.0, 1e-2, "m^3", "V_dead per chamber")
    line_volume_a_m3: float = quantity(0.0, 1e-2, "m^3", "V_L,A, hose between pump and chamber A")
    line_volume_b_m3: float = quantity(0.0, 1e-2, "m^3", "V_L,B, hose between pump and chamber B")
    end_stop_stiffness_n_m: float = quantity(1e5, 1e10, "N/m", "contact stiffness at the end stops")
    end_stop_damping_n_s_m: float = quantity(0.0, 1e7, "N s/m", "contact damping at the end stops")
    position_sensor: str = choice(POSITION_SENSORS, "tilt sensor on the Pitman arm or linear transducer")

    @property
    def area_a_m2(self) -> float:
        """A_A, piston area of side A."""
        return math.pi / 4.0 * (self.bore_m**2 - self.rod_a_m**2)

    @property
    def area_b_m2(self) -> float:
        """A_B, piston area of side B."""
        return math.pi / 4.0 * (self.bore_m**2 - self.rod_b_m**2)

    @property
    def piston_per_wheel_m_rad(self) -> float:
        """Piston travel per road wheel angle, r R_link (4.14)."""
        return self.pitch_radius_m * self.linkage_ratio


@dataclass(frozen=True)
class SteeringGeometryParameters:
    """Front axle geometry and tire scrub for the kingpin moments (4.17-4.22)."""

    kingpin_inclination_rad: float = quantity(0.0, 0.4, "rad", "lambda")
    caster_rad: float = quantity(-0.2, 0.4, "rad", "nu")
    kingpin_offset_m: float = quantity(0.0, 0.3, "m", "d, kingpin offset at the ground")
    tire_radius_m: float = quantity(0.2, 1.0, "m", "r_tire, effective tire radius (4.18)")
    pneumatic_trail_m: float = quantity(0.0, 0.2, "m", "l_pt at small slip; falls to 0 at saturation")
    front_track_m: float = quantity(1.0, 3.0, "m", "front track width (lateral load transfer)")
    cg_height_m: float = quantity(0.3, 3.0, "m", "centre of gravity height (lateral load transfer)")
    road_wheel_yaw_inertia_kg_m2: float = quantity(0.0, 200.0, "kg m^2", "both front wheels about their kingpins")
    scrub_friction_coefficient: float = quantity(0.0, 1.5, "1", "tire-road friction in the dry-park twist")
    scrub_lever_m: float = quantity(0.0, 0.5, "m", "effective lever of the contact patch friction in a twist")
    scrub_torsional_stiffness_nm_rad: float = quantity(1e3, 1e7, "N m/rad", "contact patch twist stiffness, axle")
    scrub_relaxation_length_m: float = quantity(0.05, 5.0, "m", "rolling distance that relaxes the twist")
    scrub_patch_rings: int = integer(1, 64, "1", "rings of the contact patch's brush model, each sliding at its own "
                                     "twist; 1: one elasto-plastic patch with a hard slide limit")


@dataclass(frozen=True)
class VehicleParameters:
    """Three-axle bicycle model (4.24-4.29) and its tires."""

    mass_kg: float = quantity(1000.0, 60000.0, "kg", "m_v")
    yaw_inertia_kg_m2: float = quantity(1000.0, 1e6, "kg m^2", "I_v")
    front_axle_x_m: float = quantity(0.5, 10.0, "m", "x_1, front axle ahead of the centre of gravity")
    drive_axle_x_m: float = quantity(-10.0, 0.0, "m", "x_2, signed (negative behind the centre of gravity)")
    rear_axle_x_m: float = quantity(-10.0, 0.0, "m", "x_3, steerable rear axle, signed")
    front_cornering_stiffness_n_rad: float = quantity(1e4, 5e6, "N/rad", "C_1")
    drive_cornering_stiffness_n_rad: float = quantity(1e4, 5e6, "N/rad", "C_2")
    rear_cornering_stiffness_n_rad: float = quantity(1e4, 5e6, "N/rad", "C_3")
    front_axle_load_n: float = quantity(1e3, 2e5, "N", "static front axle load; the rest shared by the tandem")
    road_friction_coefficient: float = quantity(0.1, 1.5, "1", "mu, where the lateral force saturates")
    low_speed_limit_m_s: float = quantity(0.01, 5.0, "m/s", "slip angles use max(v_x, this) as the speed")
    yaw_moment_max_nm: float = quantity(0.0, 1e6, "N m", "largest differential-braking yaw moment")
    deceleration_max_m_s2: float = quantity(0.0, 10.0, "m/s^2", "largest deceleration the service brakes take")


@dataclass(frozen=True)
class RearAxleParameters:
    """Rear-axle steering actuator: position servo with a rate limit (section 7.3.2)."""

    angle_max_rad: float = quantity(0.0, 0.6, "rad", "mechanical stop of the rear wheel angle")
    rate_max_rad_s: float = quantity(0.01, 5.0, "rad/s", "rate limit of the electric motor and gear")
    bandwidth_rad_s: float = quantity(0.1, 200.0, "rad/s", "proportional gain of the position servo")


@dataclass(frozen=True)
class SteeringGearParameters:
    """The mechanical steering gear of the clutch path (sections 6.1, 7.3.1)."""

    worm_lead_m_rev: float = quantity(1e-3, 0.1, "m/rev", "piston travel per handwheel turn (appendix A)")
    sector_pitch_radius_m: float = quantity(0.005, 0.5, "m", "sector shaft pitch radius of the gear")
    linkage_ratio: float = quantity(0.1, 10.0, "1", "Pitman arm angle per road wheel angle")
    clutch_stiffness_nm_rad: float = quantity(1e2, 1e7, "N m/rad", "engaged path stiffness at the kingpins")
    clutch_damping_nm_s_rad: float = quantity(0.0, 1e6, "N m s/rad", "engaged path damping at the kingpins")

    @property
    def ratio(self) -> float:
        """Handwheel angle per road wheel angle of the mechanical path."""
        return 2.0 * math.pi * self.sector_pitch_radius_m * self.linkage_ratio / self.worm_lead_m_rev


@dataclass(frozen=True)
class HandwheelParameters:
    """Handwheel with the tactile device (section 7.2.6) and the driver's hands."""

    inertia_kg_m2: float = quantity(1e-3, 1.0, "kg m^2", "rim, column and device rotor")
    damping_nm_s_rad: float = quantity(0.0, 10.0, "N m s/rad", "column bearing and device damping")
    device_torque_max_nm: float = quantity(0.1, 100.0, "N m", "largest torque the tactile device makes")
    hands_stiffness_nm_rad: float = quantity(0.1, 500.0, "N m/rad", "driver arms, torque per angle error")
    hands_damping_nm_s_rad: float = quantity(0.0, 50.0, "N m s/rad", "driver arms damping")
    hands_torque_max_nm: float = quantity(1.0, 200.0, "N m", "strongest driver torque at the rim")


@dataclass(frozen=True)
class DriverParameters:
    """Path-following driver (pure pursuit on the handwheel)."""

    steering_ratio: float = quantity(1.0, 50.0, "1", "handwheel per road wheel angle the driver expects")
    lookahead_min_m: float = quantity(0.5, 50.0, "m", "preview distance at standstill")
    lookahead_time_s: float = quantity(0.0, 5.0, "s", "preview time, added as speed x time")
    pull_over_start_s: float = quantity(0.0, 600.0, "s", "pull_over: travel at the start speed before the driver "
                                        "steers to the shoulder")
    pull_over_shift_s: float = quantity(0.5, 60.0, "s", "pull_over: travel at the start speed over which he moves "
                                        "onto the shoulder's centre line")
    pull_over_deceleration_m_s2: float = quantity(0.1, 10.0, "m/s^2", "pull_over: his braking once on it, to a stand")


@dataclass(frozen=True)
class ChannelParameters:
    """One sensor channel; the unit is the one its group name carries."""

    range_min: float = quantity(-1e9, 1e9, "channel unit", "lowest reading")
    range_max: float = quantity(-1e9, 1e9, "channel unit", "highest reading")
    resolution: float = quantity(0.0, 1e6, "channel unit", "quantization step (0: none)")
    linearity: float = quantity(0.0, 1e6, "channel unit", "largest deviation from the straight line")
    noise_std: float = quantity(0.0, 1e6, "channel unit", "white noise standard deviation")
    update_period_s: float = quantity(0.0, 10.0, "s", "time between new readings (0: every step)")
    settling_time_s: float = quantity(0.0, 60.0, "s", "90 % settling of the output filter (0: none)")


@dataclass(frozen=True)
class SensorParameters:
    """Sensor channels (tables 7.1, 7.2, section 7.1.6, the truck's CAN)."""

    piston_position_m: ChannelParameters
    pitman_arm_angle_rad: ChannelParameters
    beta: ChannelParameters
    pressure_pa: ChannelParameters
    pump_speed_rpm: ChannelParameters
    vehicle_speed_m_s: ChannelParameters
    yaw_rate_rad_s: ChannelParameters
    lateral_acceleration_m_s2: ChannelParameters
    rear_wheel_angle_rad: ChannelParameters
    handwheel_angle_rad: ChannelParameters
    handwheel_torque_nm: ChannelParameters


@dataclass(frozen=True)
class IntegratorParameters:
    """Fixed-step integration."""

    substeps: int = integer(1, 64, "1", "internal steps per call of step()")


@dataclass(frozen=True)
class TruckParameters:
    """Everything the simulated truck needs."""

    pump: PumpParameters
    charge: ChargeParameters
    circuit: CircuitParameters
    swash_plate: SwashPlateParameters
    actuator: ActuatorParameters
    steering_geometry: SteeringGeometryParameters
    vehicle: VehicleParameters
    rear_axle: RearAxleParameters
    steering_gear: SteeringGearParameters
    handwheel: HandwheelParameters
    driver: DriverParameters
    sensors: SensorParameters
    integrator: IntegratorParameters

    @property
    def equivalent_mass_kg(self) -> float:
        """m_eq at the piston (4.16): the moving mass and the road wheels' yaw inertia over (r R_link)^2."""
        lever_m = self.actuator.piston_per_wheel_m_rad
        return self.actuator.moving_mass_kg + self.steering_geometry.road_wheel_yaw_inertia_kg_m2 / lever_m**2


def load_truck_parameters(*paths: Path | str) -> TruckParameters:
    """Merge ROS 2 parameter files (key ``plant``) into one checked :class:`TruckParameters`.

    Later files override earlier ones; a missing, unknown or out-of-range
    parameter raises :class:`dcsteer_common.spec.ParameterError`.
    """
    values: dict[str, object] = {}
    for path in paths:
        values.update(read_parameter_file(path, NODE_KEY))
    return build(TruckParameters, values)


def fl60_parameters(actuator: str) -> TruckParameters:
    """The FL60 with the given actuator configuration, from the installed parameter files."""
    return load_truck_parameters(*(share_path(f.package, "config") / name for f in TRUCK_MODEL_FILES
                                   if (name := f.resolve("", actuator)) is not None))
