"""Closed circuit and actuator: pressure build-up, relief, friction, the simplest model (5.58)."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from dcsteer_plant.cylinder import SteeringCylinder
from dcsteer_plant.pump import charge_flow_m3_s
from dcsteer_plant.swash_plate import SwashPlate
from dcsteer_plant.truck_parameters import TruckParameters, load_truck_parameters

CONFIG = Path(__file__).resolve().parents[2] / "ros2_ws/src/dcsteer_plant/config"
DT_S = 1e-3
APPENDIX_FLOW_M3_S = 8.79e-3 / 60.0


def parameters(actuator: str) -> TruckParameters:
    return load_truck_parameters(CONFIG / "fl60_truck.yaml", CONFIG / f"actuator_{actuator}.yaml")


def cylinder(params: TruckParameters, with_wheels: bool) -> SteeringCylinder:
    act = params.actuator
    wheels = (
        params.steering_geometry.road_wheel_yaw_inertia_kg_m2 / act.piston_per_wheel_m_rad**2 if with_wheels else 0.0
    )
    return SteeringCylinder(act, params.circuit, params.charge, act.moving_mass_kg + wheels)


def step(cyl: SteeringCylinder, flow: float, charge: float, force: float = 0.0) -> None:
    cyl.step(
        DT_S,
        pump_flow_m3_s=flow,
        pump_conductance_m3_s_pa=0.0,
        charge_flow_m3_s=charge,
        control_flow_m3_s=0.0,
        external_force_n=force,
        external_stiffness_n_m=0.0,
        external_damping_n_s_m=0.0,
        burst_a=False,
        burst_b=False,
        bypass_conductance_m3_s_pa=0.0,
    )


def blocked(params: TruckParameters) -> SteeringCylinder:
    held = replace(params.actuator, coulomb_friction_n=1e7, breakaway_friction_n=1e7)
    return cylinder(replace(params, actuator=held), with_wheels=True)


def test_blocked_cylinder_builds_pressure_at_q_over_c() -> None:
    params = parameters("single_rack")
    cyl = blocked(params)
    charge = charge_flow_m3_s(params.charge, 4562.0)
    _, cap_b = cyl.capacitances(0.0)
    start = cyl.pressure_b_pa
    steps = 40
    for _ in range(steps):
        step(cyl, APPENDIX_FLOW_M3_S, charge)
    assert cyl.velocity_m_s == 0.0
    built = cyl.pressure_b_pa - start
    assert built == pytest.approx(APPENDIX_FLOW_M3_S * steps * DT_S / cap_b, rel=0.01)


def test_relief_valves_cap_the_pressure_and_relieve_into_the_low_side() -> None:
    """The high side stops at the relief setting over the charge gallery, and what the relief passes stays
    in the circuit: the pump's full flow against a blocked piston leaves the charge pressure at its relief."""
    params = parameters("single_rack")
    cyl = blocked(params)
    charge = charge_flow_m3_s(params.charge, 4562.0)
    charge_relief = params.circuit.tank_pressure_pa + params.charge.relief_above_tank_pa
    override = APPENDIX_FLOW_M3_S / params.circuit.relief_conductance_m3_s_pa
    highest = 0.0
    for _ in range(1000):
        step(cyl, APPENDIX_FLOW_M3_S, charge)
        highest = max(highest, cyl.pressure_b_pa - cyl.pressure_charge_pa)
    relief = params.circuit.relief_above_low_side_pa
    assert relief < highest <= relief + override * 1.01
    assert cyl.pressure_b_pa - cyl.pressure_charge_pa == pytest.approx(relief + override, rel=0.01)
    # At steady state B passes on what the pump and the internal leakage bring it.
    assert cyl.relief_flow_m3_s == pytest.approx(cyl.pump_flow_m3_s + cyl.leakage_flow_m3_s, rel=1e-3)
    assert cyl.pressure_charge_pa >= charge_relief
    assert cyl.pressure_a_pa >= params.circuit.tank_pressure_pa


@pytest.mark.parametrize("actuator", ["single_rack", "linear"])
def test_friction_holds_below_breakaway_and_yields_above(actuator: str) -> None:
    params = parameters(actuator)
    breakaway = params.actuator.breakaway_friction_n
    cyl = cylinder(params, with_wheels=True)
    for _ in range(500):
        step(cyl, 0.0, 0.0, force=0.95 * breakaway)
        assert cyl.velocity_m_s == 0.0 and cyl.position_m == 0.0 and cyl.stuck
    moved = 0.0
    for _ in range(500):
        step(cyl, 0.0, 0.0, force=3.0 * breakaway)
        moved = max(moved, cyl.position_m)
    assert moved > 0.0
    # Locked chambers take the load: the piston only compresses the oil (at most twice the
    # static compression, with the overshoot), then sticks again.
    cap_a, cap_b = cyl.capacitances(0.0)
    oil_stiffness = cyl.area_a_m2**2 / cap_a + cyl.area_b_m2**2 / cap_b
    assert moved < 2.0 * 3.0 * breakaway / oil_stiffness
    assert cyl.stuck


def test_pressure_never_below_tank_when_the_load_pulls() -> None:
    params = parameters("linear")
    cyl = cylinder(params, with_wheels=True)
    tank = params.circuit.tank_pressure_pa
    for _ in range(2000):
        step(cyl, 0.0, 0.0, force=2e4)
        assert min(cyl.pressure_a_pa, cyl.pressure_b_pa, cyl.pressure_charge_pa) >= tank


def simplest_model_gain(params: TruckParameters) -> float:
    """Eq. 5.58: x = (1 + alpha) / ((1 + alpha^2) A_A s) Q_e; the factor in front of Q_e / s."""
    alpha = params.actuator.area_b_m2 / params.actuator.area_a_m2
    return (1.0 + alpha) / ((1.0 + alpha * alpha) * params.actuator.area_a_m2)


def response_to_flow(params: TruckParameters, with_wheels: bool, frequency_hz: float) -> complex:
    """Position per flow at ``frequency_hz`` of the full model, around a steady motion (no reversal)."""
    cyl = cylinder(params, with_wheels)
    cyl.reset(-0.8 * cyl.half_stroke_m)
    charge = charge_flow_m3_s(params.charge, 4562.0)
    mean, ripple = 0.3 * APPENDIX_FLOW_M3_S, 0.1 * APPENDIX_FLOW_M3_S
    omega = 2.0 * math.pi * frequency_hz
    settle = 0.3
    duration = settle + max(4.0 / frequency_hz, 0.5)
    times, positions = [], []
    for k in range(round(duration / DT_S)):
        # BDF2 takes the input at the end of its step.
        t = (k + 1) * DT_S
        step(cyl, mean + ripple * math.sin(omega * t), charge)
        if t > settle:
            times.append(t)
            positions.append(cyl.position_m)
    t_arr, x_arr = np.array(times), np.array(positions)
    basis = np.column_stack((np.sin(omega * t_arr), np.cos(omega * t_arr), np.ones_like(t_arr), t_arr))
    (a_sin, a_cos, _, _), *_ = np.linalg.lstsq(basis, x_arr, rcond=None)
    # x = a_sin sin + a_cos cos = Im{X e^{jwt}} with X = a_sin + j a_cos, per unit of flow ripple.
    return complex(a_sin, a_cos) / ripple


def assert_matches_simplest_model(params: TruckParameters, with_wheels: bool, frequency_hz: float) -> None:
    measured = response_to_flow(params, with_wheels, frequency_hz)
    expected = simplest_model_gain(params) / (1j * 2.0 * math.pi * frequency_hz)
    ratio = measured / expected
    assert abs(20.0 * math.log10(abs(ratio))) < 1.0, f"{frequency_hz} Hz: {20 * math.log10(abs(ratio)):.2f} dB"
    assert abs(math.degrees(np.angle(ratio))) < 5.0, f"{frequency_hz} Hz: {math.degrees(np.angle(ratio)):.2f} deg"


@pytest.mark.parametrize("actuator", ["single_rack", "linear"])
@pytest.mark.parametrize("frequency_hz", [0.5, 2.0, 10.0, 20.0, 30.0])
def test_actuator_matches_the_simplest_model_up_to_30_hz(actuator: str, frequency_hz: float) -> None:
    """Figure 5.6 for the actuator with a load that adds no inertia (the lab rig's pneumatic cylinder)."""
    assert_matches_simplest_model(parameters(actuator), with_wheels=False, frequency_hz=frequency_hz)


@pytest.mark.parametrize("actuator", ["single_rack", "linear"])
def test_on_the_truck_the_match_holds_below_a_third_of_the_cutoff(actuator: str) -> None:
    """With the road wheels' yaw inertia at the piston, (5.13) puts the cutoff near 20 Hz."""
    params = parameters(actuator)
    cyl = cylinder(params, with_wheels=True)
    alpha = params.actuator.area_b_m2 / params.actuator.area_a_m2
    cap_a, _ = cyl.capacitances(0.0)
    cutoff = math.sqrt((1.0 + alpha**2) * params.actuator.area_a_m2**2 / (cyl.equivalent_mass_kg * cap_a))
    assert 2.0 * math.pi * 10.0 < cutoff < 2.0 * math.pi * 40.0
    for frequency_hz in (0.5, 2.0, cutoff / 3.0 / (2.0 * math.pi)):
        assert_matches_simplest_model(params, with_wheels=True, frequency_hz=frequency_hz)


def test_position_response_to_an_effective_flow_follows_the_simplest_model() -> None:
    """Figure 5.7: a steering-like flow profile, full model against (5.58) in the time domain."""
    params = parameters("single_rack")
    cyl = cylinder(params, with_wheels=True)
    charge = charge_flow_m3_s(params.charge, 4562.0)
    gain = simplest_model_gain(params)
    simple = 0.0
    largest_error = 0.0
    for k in range(3000):
        t_mid = (k + 0.5) * DT_S
        flow = APPENDIX_FLOW_M3_S * math.sin(2.0 * math.pi * 0.5 * t_mid)
        step(cyl, flow, charge)
        simple += gain * flow * DT_S
        largest_error = max(largest_error, abs(cyl.position_m - simple))
    travel = gain * APPENDIX_FLOW_M3_S / (math.pi * 0.5)
    assert largest_error < 0.02 * travel


def test_swash_plate_stroke_spans_beta_minus_one_to_one_at_the_valve_flow() -> None:
    """Full spool: beta moves at C_Q / (A_c H_c / 2) (appendix A.1.3), so -1 to 1 takes A_c H_c / C_Q."""
    sp = replace(parameters("linear").swash_plate, spring_pressure_full_pa=0.0)
    plate = SwashPlate(sp)
    plate.beta = -1.0
    expected_rate_1_s = sp.valve_flow_gain_m3_s / (0.5 * math.pi / 4.0 * sp.control_bore_m**2 * sp.control_stroke_m)
    for _ in range(50):  # the spool settles at 10 V
        plate.step(DT_S, 10.0, 1.0, valve_stuck=False, plate_stuck=False)
    before = plate.beta
    plate.step(DT_S, 10.0, 1.0, valve_stuck=False, plate_stuck=False)
    assert (plate.beta - before) / DT_S == pytest.approx(expected_rate_1_s, rel=1e-3)
    assert plate.control_flow_m3_s == pytest.approx(sp.valve_flow_gain_m3_s, rel=1e-3)


@pytest.mark.parametrize("voltage_v", [0.47, -0.47])
def test_swash_plate_valve_overlap_passes_no_flow(voltage_v: float) -> None:
    """Inside the 5 % spool overlap (0.5 V at 0.1 /V; 0.47 V leaves room for the spool's 5 % overshoot) beta stays."""
    sp = parameters("linear").swash_plate
    plate = SwashPlate(sp)
    for _ in range(500):
        plate.step(DT_S, voltage_v, 1.0, valve_stuck=False, plate_stuck=False)
    assert abs(plate.spool) == pytest.approx(abs(voltage_v) * sp.valve_gain_1_v, rel=1e-3)
    assert plate.beta == 0.0
