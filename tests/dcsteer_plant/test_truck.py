"""The composed truck: scenarios, determinism, bad commands, faults, energy, step accuracy."""

from __future__ import annotations

import math
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pytest

from dcsteer_bench.ros_free_loop import controller_parameters, run_closed_loop
from dcsteer_common.spec import ParameterError
from dcsteer_plant import faults
from dcsteer_plant.driver import Scenario
from dcsteer_plant.truck import IDLE_COMMANDS, Truck, TruckCommands, TruckState
from dcsteer_plant.truck_parameters import TruckParameters, load_truck_parameters

CONFIG = Path(__file__).resolve().parents[2] / "ros2_ws/src/dcsteer_plant/config"
DT_S = 1e-3
DLC = Scenario(
    "double_lane_change", speed_m_s=15.0, engine_speed_rpm=2500.0, path_size_m=3.5, amplitude_rad=0.0, frequency_hz=0.0
)
DRY_PARK = Scenario(
    "dry_park", speed_m_s=0.0, engine_speed_rpm=2500.0, path_size_m=0.0, amplitude_rad=6.0, frequency_hz=0.25
)
SINE = Scenario(
    "sinusoid", speed_m_s=20.0, engine_speed_rpm=2500.0, path_size_m=0.0, amplitude_rad=1.0, frequency_hz=1.0
)


def parameters(actuator: str) -> TruckParameters:
    return load_truck_parameters(CONFIG / "fl60_truck.yaml", CONFIG / f"actuator_{actuator}.yaml")


def finite(state: TruckState) -> bool:
    return all(math.isfinite(v) for v in vars_of(state) if isinstance(v, float))


def vars_of(state: TruckState) -> list[object]:
    return [getattr(state, f.name) for f in fields(state)]


def wobble(k: int) -> TruckCommands:
    """Open-loop commands of step k: a 1 Hz, 1 V valve cosine, half of it past the 0.5 V overlap."""
    voltage = math.cos(2.0 * math.pi * k * DT_S)
    return replace(IDLE_COMMANDS, valve_voltage_v=voltage, charge_pump_speed_rpm=4562.0)


def drive(truck: Truck, steps: int) -> None:
    """Step ``truck`` open loop with :func:`wobble`, measuring every step as the plant node does."""
    for k in range(steps):
        truck.measure()
        truck.step(wobble(k), DT_S)


@pytest.mark.parametrize("actuator", ["single_rack", "linear"])
def test_both_configurations_drive_the_double_lane_change(actuator: str) -> None:
    """Closed loop with the real controllers (dcsteer_bench.ros_free_loop): the truck changes lane and back."""
    run = run_closed_loop(parameters(actuator), DLC, controller_parameters(actuator, "arc2"), 12.0, seed=3)
    assert 3.0 < np.max(run.lateral_position_m) < 5.0
    assert abs(run.lateral_position_m[-1]) < 0.5
    assert np.max(np.abs(run.error_true_m)) < 0.002


def run_readings(seed: int) -> list[tuple[float, ...]]:
    truck = Truck(parameters("single_rack"), SINE, seed=seed)
    out = []
    for k in range(1500):
        reading = truck.measure()
        truck.step(wobble(k), DT_S)
        out.append((reading.piston_position_m, reading.beta, reading.pressure_a_pa, truck.true_state().yaw_rate_rad_s))
    return out


def test_same_seed_same_run_other_seed_other_noise() -> None:
    first, again, other = run_readings(7), run_readings(7), run_readings(8)
    assert first == again
    assert first != other


def test_reset_repeats_the_run() -> None:
    truck = Truck(parameters("linear"), SINE, seed=1)
    drive(truck, 500)
    before = truck.true_state()
    truck.reset()
    drive(truck, 500)
    assert truck.true_state() == before


@pytest.mark.parametrize(
    "bad",
    [
        {"valve_voltage_v": math.nan},
        {"valve_voltage_v": math.inf},
        {"valve_voltage_v": 10.5},
        {"charge_pump_speed_rpm": -1.0},
        {"rear_wheel_angle_command_rad": 1.0},
        {"yaw_moment_request_nm": math.nan},
        {"handwheel_torque_command_nm": 1e3},
        {"deceleration_request_m_s2": -1.0},
        {"deceleration_request_m_s2": 9.0},
    ],
)
def test_bad_commands_are_refused_held_and_counted(bad: dict[str, float]) -> None:
    truck = Truck(parameters("single_rack"), SINE, seed=1)
    good = replace(IDLE_COMMANDS, valve_voltage_v=2.0, charge_pump_speed_rpm=4562.0)
    truck.step(good, DT_S)
    for _ in range(200):
        truck.step(replace(good, **bad), DT_S)
    (name, value), = bad.items()
    # The refused command keeps its last valid value, but a refused valve voltage parks the valve.
    parked = replace(good, valve_voltage_v=0.0, valve_parked=True)
    assert truck.commands == (parked if name == "valve_voltage_v" else good)
    assert truck.last_refusal is not None and truck.last_refusal.name == name
    assert str(value) in str(truck.last_refusal) and "allowed" in str(truck.last_refusal)
    state = truck.true_state()
    assert state.rejected_commands == 200
    assert finite(state)


def test_the_brakes_slow_the_truck_at_the_requested_rate_to_a_stand_and_hold_it() -> None:
    params = parameters("single_rack")
    truck = Truck(params, SINE, seed=1)  # at 20 m/s
    braking = replace(IDLE_COMMANDS, charge_pump_speed_rpm=4562.0, deceleration_request_m_s2=2.0)
    for _ in range(1000):
        truck.step(braking, DT_S)
    assert truck.true_state().speed_m_s == pytest.approx(SINE.speed_m_s - 2.0, abs=1e-9)
    assert not truck.stands_braked
    for _ in range(9500):
        truck.step(braking, DT_S)
    assert truck.true_state().speed_m_s == 0.0 and truck.stands_braked  # stands; never rolls back
    assert truck.measure().vehicle_speed_m_s == pytest.approx(0.0, abs=0.05)
    truck.step(replace(braking, deceleration_request_m_s2=0.0), DT_S)
    assert not truck.stands_braked, "standing without a stop request is no braked stand"


@pytest.mark.parametrize("fault", [None, faults.VALVE_STUCK])
def test_a_parked_valve_takes_the_plate_back_to_neutral_where_0_v_leaves_it_to_the_springs(fault: str | None) -> None:
    params = parameters("single_rack")
    tau_s = params.swash_plate.neutral_return_time_s
    ends = {}
    for parked in (False, True):
        truck = Truck(params, SINE, seed=1)
        stroke = replace(IDLE_COMMANDS, valve_voltage_v=10.0, charge_pump_speed_rpm=4562.0)
        while truck.true_state().beta < 0.5:
            truck.step(stroke, DT_S)
        if fault is not None:
            truck.inject(faults.Fault(fault, "", 0.0, True, truck.time_s))
        start = truck.true_state().beta
        for _ in range(round(5 * tau_s / DT_S)):
            truck.step(replace(stroke, valve_voltage_v=0.0, valve_parked=parked), DT_S)
        ends[parked] = truck.true_state().beta
    if fault is None:
        # Five time constants: e^-5 of the start and the valve's lag, within the nominal valve's overlap inverse.
        assert abs(ends[True]) < 0.02 * start, ends
        assert ends[False] > 0.8 * start, ends  # the springs through C_QP take seconds
    else:
        assert ends[True] > 0.8 * start, ends  # a stuck spool defeats the I/O module as it does the controller


def test_one_bad_command_does_not_freeze_the_others() -> None:
    truck = Truck(parameters("single_rack"), SINE, seed=1)
    truck.step(replace(IDLE_COMMANDS, valve_voltage_v=2.0, charge_pump_speed_rpm=4562.0), DT_S)
    truck.step(replace(IDLE_COMMANDS, valve_voltage_v=-3.0, charge_pump_speed_rpm=4000.0,
                       handwheel_torque_command_nm=math.nan), DT_S)
    assert truck.commands.valve_voltage_v == -3.0
    assert truck.commands.charge_pump_speed_rpm == 4000.0
    assert truck.commands.handwheel_torque_command_nm == 0.0  # its last valid value


def test_a_refused_parameter_names_itself(tmp_path: Path) -> None:
    text = (CONFIG / "actuator_linear.yaml").read_text().replace("stroke_m: 0.25", "stroke_m: 7.0")
    broken = tmp_path / "actuator.yaml"
    broken.write_text(text)
    with pytest.raises(ParameterError, match=r"actuator\.stroke_m.*7"):
        load_truck_parameters(CONFIG / "fl60_truck.yaml", broken)


@pytest.mark.parametrize("actuator", ["single_rack", "linear"])
def test_no_nan_over_speeds_and_inputs_to_the_stops(actuator: str) -> None:
    params = parameters(actuator)
    for speed in (0.0, 0.3, 5.0, 15.0, 25.0, 35.0):
        scenario = Scenario("sinusoid", speed, 3600.0, 0.0, 8.0, 0.5)
        truck = Truck(params, scenario, seed=2)
        for k in range(1500):
            voltage = 10.0 if (k // 500) % 2 == 0 else -10.0
            commands = replace(
                IDLE_COMMANDS,
                valve_voltage_v=voltage,
                charge_pump_speed_rpm=params.charge.max_speed_rpm,
                rear_wheel_angle_command_rad=math.copysign(params.rear_axle.angle_max_rad, voltage),
                rear_axle_active=True,
                yaw_moment_request_nm=math.copysign(params.vehicle.yaw_moment_max_nm, voltage),
                handwheel_torque_command_nm=params.handwheel.device_torque_max_nm,
            )
            truck.step(commands, DT_S)
        state = truck.true_state()
        assert finite(state), f"{speed} m/s"
        # Driven to the stop: the piston rests near it, inside the end-stop contact.
        assert abs(state.piston_position_m) <= 0.5 * params.actuator.stroke_m * 1.01
        assert state.pressure_a_pa >= params.circuit.tank_pressure_pa


@pytest.mark.parametrize("actuator", ["single_rack", "linear"])
def test_energy_is_never_created(actuator: str) -> None:
    truck = Truck(parameters(actuator), DRY_PARK, seed=4)
    for k in range(6000):
        truck.step(wobble(k), DT_S)
        if k % 100 == 99:
            s = truck.true_state()
            assert s.pump_shaft_energy_j >= s.pump_hydraulic_energy_j
            delivered = s.pump_hydraulic_energy_j + s.charge_hydraulic_energy_j - s.stored_energy_j
            assert delivered >= s.piston_work_j - 1e-3 * abs(delivered) - 1.0
    assert truck.true_state().piston_work_j > 100.0


def test_dry_park_at_standstill_reaches_the_scrub_moment() -> None:
    params = parameters("single_rack")
    truck = Truck(params, DRY_PARK, seed=5)
    largest = 0.0
    for k in range(4000):
        truck.step(wobble(k), DT_S)
        largest = max(largest, abs(truck.true_state().kingpin_moment_nm))
    geometry = params.steering_geometry
    scrub = geometry.scrub_friction_coefficient * params.vehicle.front_axle_load_n * geometry.scrub_lever_m
    assert largest >= scrub
    assert abs(truck.true_state().x_m) == 0.0


def sine_run(substeps: int) -> np.ndarray:
    base = parameters("single_rack")
    params = replace(base, integrator=replace(base.integrator, substeps=substeps))
    truck = Truck(params, SINE, seed=1)
    positions = []
    for k in range(2000):
        truck.step(wobble(k), DT_S)
        state = truck.true_state()
        positions.append((state.piston_position_m, state.pressure_b_pa - state.pressure_a_pa))
    return np.array(positions)


def test_the_1_ms_step_against_a_ten_times_smaller_step() -> None:
    """Piston position within 2 %, pressure difference within 5 % of its peak (BDF2 damps the ~20 Hz mode)."""
    coarse, fine = sine_run(1), sine_run(10)
    for column, tolerance in ((0, 0.02), (1, 0.05)):
        amplitude = np.max(np.abs(fine[:, column]))
        assert amplitude > 0.0
        assert np.max(np.abs(coarse[:, column] - fine[:, column])) < tolerance * amplitude


def test_pump_loss_locks_the_axle_but_it_leaks() -> None:
    params = parameters("linear")
    truck = Truck(params, SINE, seed=1)
    drive(truck, 500)
    truck.inject(faults.Fault(faults.PUMP_LOSS, "", 0.0, True, truck.time_s))
    truck.step(replace(IDLE_COMMANDS, charge_pump_speed_rpm=4562.0), DT_S)
    held = truck.true_state().piston_position_m
    for _ in range(2000):
        truck.step(replace(IDLE_COMMANDS, charge_pump_speed_rpm=4562.0), DT_S)
    state = truck.true_state()
    assert state.pump_speed_rpm == 0.0 and "pump_loss" in state.active_faults
    # Locked: it creeps (pump and piston leakage) but far slower than steering.
    assert 0.0 < abs(state.piston_position_m - held) < 0.01


def test_both_hoses_burst_the_front_wheels_caster() -> None:
    truck = Truck(parameters("single_rack"), SINE, seed=1)
    truck.inject(faults.Fault(faults.HOSE_BURST, "ab", 0.0, True, 0.0))
    for _ in range(3000):
        truck.step(IDLE_COMMANDS, DT_S)
    state = truck.true_state()
    assert state.pressure_a_pa < 1.1 * truck.params.circuit.tank_pressure_pa + 1e5
    # Free to caster, the wheels follow the slip: little side force at the front.
    assert abs(state.front_lateral_force_n) < 0.05 * truck.params.vehicle.front_axle_load_n


def test_sensor_faults_stuck_drift_noise_dropout() -> None:
    truck = Truck(parameters("linear"), SINE, seed=1)
    commands = replace(IDLE_COMMANDS, valve_voltage_v=1.0, charge_pump_speed_rpm=4562.0)
    truck.step(commands, DT_S)
    truck.inject(faults.Fault(faults.SENSOR_STUCK, "piston_position", 0.0, True, truck.time_s))
    truck.inject(faults.Fault(faults.SENSOR_DRIFT, "beta", 0.5, True, truck.time_s))
    truck.inject(faults.Fault(faults.SENSOR_DROPOUT, "yaw_rate", 0.0, True, truck.time_s))
    truck.step(commands, DT_S)
    stuck = truck.measure().piston_position_m
    for _ in range(400):
        truck.step(commands, DT_S)
    reading, state = truck.measure(), truck.true_state()
    assert reading.piston_position_m == stuck != pytest.approx(state.piston_position_m, abs=1e-4)
    assert reading.beta - state.beta == pytest.approx(0.5 * 0.4, abs=0.02)
    assert math.isnan(reading.yaw_rate_rad_s)
    truck.inject(faults.Fault(faults.SENSOR_STUCK, "piston_position", 0.0, False, truck.time_s))
    truck.inject(faults.Fault(faults.SENSOR_NOISE, "piston_position", 0.01, True, truck.time_s))
    truck.step(commands, DT_S)
    spread = np.std([truck.measure().piston_position_m - truck.true_state().piston_position_m for _ in range(200)])
    assert 0.005 < spread < 0.02


def test_rear_actuator_unavailable_holds_its_angle() -> None:
    truck = Truck(parameters("linear"), SINE, seed=1)
    steer = replace(IDLE_COMMANDS, rear_wheel_angle_command_rad=0.1, rear_axle_active=True)
    for _ in range(200):
        truck.step(steer, DT_S)
    truck.inject(faults.Fault(faults.REAR_ACTUATOR_UNAVAILABLE, "", 0.0, True, truck.time_s))
    truck.step(steer, DT_S)
    held = truck.true_state().rear_wheel_angle_rad
    for _ in range(500):
        truck.step(steer, DT_S)
    assert truck.true_state().rear_wheel_angle_rad == held
    assert not truck.measure().rear_axle_available


def test_clutch_engaged_the_handwheel_steers_the_wheels() -> None:
    params = parameters("single_rack")
    truck = Truck(params, SINE, seed=1)
    clutch = replace(IDLE_COMMANDS, clutch_engaged=True)
    truck.inject(faults.Fault(faults.PUMP_LOSS, "", 0.0, True, 0.0))
    truck.inject(faults.Fault(faults.HOSE_BURST, "ab", 0.0, True, 0.0))
    for _ in range(2500):
        truck.step(clutch, DT_S)
    state = truck.true_state()
    mechanical = state.handwheel_angle_rad / params.steering_gear.ratio
    assert abs(state.handwheel_angle_rad) > 0.1
    assert state.front_wheel_angle_rad == pytest.approx(mechanical, abs=0.02)


def _clutch_steering(params: TruckParameters) -> tuple[float, float]:
    """Largest mechanical and true front wheel angle, pump lost, clutch engaged, a slow handwheel sine at 5 m/s."""
    truck = Truck(params, Scenario("sinusoid", 5.0, 1400.0, 0.0, 2.0, 0.5), seed=1)
    truck.inject(faults.Fault(faults.PUMP_LOSS, "", 0.0, True, 0.0))
    mechanical, wheel = 0.0, 0.0
    for _ in range(4000):
        truck.step(replace(IDLE_COMMANDS, clutch_engaged=True), DT_S)
        state = truck.true_state()
        mechanical = max(mechanical, abs(state.handwheel_angle_rad) / params.steering_gear.ratio)
        wheel = max(wheel, abs(state.front_wheel_angle_rad))
    return mechanical, wheel


def test_the_clutch_bypass_frees_the_cylinder_a_stopped_dc_pump_locks() -> None:
    """Section 6.1 in a closed DC circuit: the stopped pump traps the oil unless the clutch opens the bypass."""
    params = parameters("single_rack")
    mechanical_open, wheel_open = _clutch_steering(params)
    closed = replace(params, circuit=replace(params.circuit, clutch_bypass_conductance_m3_s_pa=0.0))
    mechanical_closed, wheel_closed = _clutch_steering(closed)
    assert wheel_open > 0.5 * mechanical_open > 0.01  # the wheels follow the gear, less its compliance
    assert wheel_closed < 0.35 * mechanical_closed  # trapped oil: the driver twists the column
    assert wheel_open > 2.5 * wheel_closed
