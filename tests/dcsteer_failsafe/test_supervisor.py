"""The fail-safe modes: confirmation, latching, standstill, the fallbacks, limits for any input sequence."""

from __future__ import annotations

import dataclasses
import math
import weakref
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dcsteer_common.limits import SteeringLimits
from dcsteer_common.spec import load_yaml
from dcsteer_failsafe.supervisor import (
    FRONT_FAULT_NAMES,
    FRONT_LOST_MODES,
    REPORTED_CONDITION_NAMES,
    FailSafeSupervisor,
    Mode,
    SupervisorInputs,
    SupervisorOutput,
    SupervisorParameters,
)

DT_S = 0.001  # the control period: the supervisor runs every step
HEALTHY = SupervisorInputs(
    tracking_error_m=2e-4, controller_inputs_valid=True, controller_saturated=False, beta_command=0.0,
    valve_voltage_v=0.5, beta_measured=0.0, pump_speed_rpm=1400.0, charge_pressure_pa=2.1e6,
    driver_wheel_angle_rad=0.02,
    speed_m_s=20.0, yaw_rate_rad_s=0.0, front_wheel_angle_rad=0.0, rear_axle_available=True,
    piston_position_m=0.0, pressure_a_pa=2.5e6, pressure_b_pa=2.5e6,
)
PUMP_LOST = dataclasses.replace(HEALTHY, pump_speed_rpm=0.0, controller_inputs_valid=False)


FLOW = load_yaml(SupervisorParameters, Path(__file__).resolve().parents[2]
                 / "ros2_ws/src/dcsteer_failsafe/config/failsafe_supervisor.yaml", "failsafe_supervisor").flow


#: Where each supervisor's piston is, truly and as read, after the last ``_run`` of it.
_PISTONS: weakref.WeakKeyDictionary[FailSafeSupervisor, tuple[float, float]] = weakref.WeakKeyDictionary()


def _run(supervisor: FailSafeSupervisor, inputs: SupervisorInputs, seconds: float,
         piston_follows: bool = True) -> list[SupervisorOutput]:
    """``inputs`` for ``seconds``. The piston's reading goes on from where the last run left it, moving as the
    flow the inputs imply moves a healthy piston (through the position sensor's lag), or standing still
    (``piston_follows`` false: a stuck sensor)."""
    area, lag = FLOW.piston_area_m2, FLOW.position_settling_s / math.log(10.0)
    velocity_m_s = (inputs.beta_measured * FLOW.pump_displacement_m3_rev * inputs.pump_speed_rpm / 60.0
                    - FLOW.leakage_m3_s_pa * (inputs.pressure_b_pa - inputs.pressure_a_pa)) / area
    if not (piston_follows and math.isfinite(velocity_m_s)):
        velocity_m_s = 0.0
    true_m, reading_m = _PISTONS.get(supervisor, (inputs.piston_position_m, inputs.piston_position_m))
    outputs = []
    for _ in range(round(seconds / DT_S)):
        outputs.append(supervisor.update(dataclasses.replace(inputs, piston_position_m=reading_m), DT_S))
        true_m += velocity_m_s * DT_S
        if piston_follows:
            reading_m += (1.0 - math.exp(-DT_S / lag)) * (true_m - reading_m) if lag else true_m - reading_m
    _PISTONS[supervisor] = (true_m, reading_m)
    return outputs


def _modes(outputs: list[SupervisorOutput]) -> list[Mode]:
    return [o.mode for o in outputs]


def _armed(params: SupervisorParameters, limits: SteeringLimits) -> FailSafeSupervisor:
    """A supervisor that has seen the front healthy for arm_after_s, as after any start-up."""
    supervisor = FailSafeSupervisor(params, limits)
    _run(supervisor, HEALTHY, params.arm_after_s)
    return supervisor


@pytest.fixture
def supervisor(supervisor_parameters: SupervisorParameters, limits: SteeringLimits) -> FailSafeSupervisor:
    return _armed(supervisor_parameters, limits)


def test_nothing_latches_before_every_input_has_come_then_a_dead_front_is_handed_over(
    supervisor_parameters: SupervisorParameters, limits: SteeringLimits
) -> None:
    """A graph still starting (no controller state yet) is no lost front; a pump dead from the start is."""
    supervisor = FailSafeSupervisor(supervisor_parameters, limits)
    silent = dataclasses.replace(PUMP_LOST, tracking_error_m=math.nan)
    outputs = _run(supervisor, silent, 2.0)
    assert {o.mode for o in outputs} == {Mode.DEGRADED} and "not armed yet" in outputs[-1].reason
    assert not supervisor.armed
    arming_steps = round(supervisor_parameters.arm_after_s / DT_S)
    modes = _modes(_run(supervisor, PUMP_LOST, (arming_steps - 1) * DT_S))
    assert set(modes) == {Mode.DEGRADED} and not supervisor.armed
    modes += _modes(_run(supervisor, PUMP_LOST, 0.5))
    assert supervisor.armed
    assert modes[arming_steps - 1] is Mode.REAR_AXLE, "armed, the fault present since the start latches at once"


def test_a_healthy_truck_stays_normal_with_the_rear_straight(supervisor: FailSafeSupervisor) -> None:
    for out in _run(supervisor, HEALTHY, 2.0):
        assert (out.mode, out.rear_active, out.clutch_engaged, out.yaw_moment_active) == (
            Mode.NORMAL, False, False, False)
        assert out.rear_angle_rad == 0.0 and out.yaw_moment_nm == 0.0
    assert out.desired_yaw_rate_rad_s > 0.0, "the desired yaw rate (6.12) follows the driver's left command"


def test_a_short_fault_degrades_and_clears(supervisor: FailSafeSupervisor,
                                          supervisor_parameters: SupervisorParameters) -> None:
    short = supervisor_parameters.fault_confirm_s - DT_S
    modes = _modes(_run(supervisor, dataclasses.replace(HEALTHY, tracking_error_m=0.02), short))
    assert set(modes) == {Mode.DEGRADED}
    assert _modes(_run(supervisor, HEALTHY, DT_S)) == [Mode.NORMAL]


@pytest.mark.parametrize("healthy_steps", [0, 1, 7, 333, 1234])
def test_pump_loss_hands_over_to_the_rear_axle_on_the_confirming_step_and_latches(
    supervisor: FailSafeSupervisor, supervisor_parameters: SupervisorParameters, healthy_steps: int
) -> None:
    for _ in range(healthy_steps):
        supervisor.update(HEALTHY, DT_S)
    modes = _modes(_run(supervisor, PUMP_LOST, 0.2))
    # Timed in whole steps: the same step count whenever the fault starts.
    assert modes.index(Mode.REAR_AXLE) + 1 == round(supervisor_parameters.fault_confirm_s / DT_S)
    assert set(modes[: modes.index(Mode.REAR_AXLE)]) == {Mode.DEGRADED}
    out = _run(supervisor, HEALTHY, 2.0)[-1]
    assert out.mode is Mode.REAR_AXLE, "a lost front stays lost on the move when its signals look good again"
    assert "pump_speed_low" in out.reason
    assert out.rear_active and not out.clutch_engaged and not out.yaw_moment_active
    # Steering left at 20 m/s with the front held straight: the rear steers right (figure 6.5).
    assert out.rear_angle_rad < 0.0


def test_the_rear_supplies_only_what_the_front_does_not(supervisor_parameters: SupervisorParameters,
                                                        limits: SteeringLimits) -> None:
    """Superposition in (6.7): a locked front that delivers the driver's command leaves the rear's feedforward at 0;
    one locked straight does not."""
    feedforward = {}
    for front in (HEALTHY.driver_wheel_angle_rad, 0.0):
        supervisor = FailSafeSupervisor(supervisor_parameters, limits)
        _run(supervisor, dataclasses.replace(HEALTHY, front_wheel_angle_rad=front), supervisor_parameters.arm_after_s)
        out = _run(supervisor, dataclasses.replace(PUMP_LOST, front_wheel_angle_rad=front), 3.0)[-1]
        assert out.mode is Mode.REAR_AXLE and not out.front_castered
        feedforward[front] = out.rear_feedforward_rad
    assert abs(feedforward[HEALTHY.driver_wheel_angle_rad]) < 1e-6 < abs(feedforward[0.0])


@pytest.mark.parametrize("castered_front_filter", ["locked", "castered"])
def test_a_lost_front_with_both_chambers_vented_is_castered_and_the_rear_steers_by_its_filter(
        supervisor_parameters: SupervisorParameters, limits: SteeringLimits, castered_front_filter: str) -> None:
    """Trapped oil holds a locked front whatever its wheels do; vented chambers hold nothing (both hoses burst):
    the rear's feedforward is then (6.16) of the shortfall or (6.24) of the whole command, as configured."""
    supervisor_parameters = dataclasses.replace(supervisor_parameters, castered_front_filter=castered_front_filter)
    supervisor = _armed(supervisor_parameters, limits)
    _run(supervisor, PUMP_LOST, 0.1)
    drifting = _run(supervisor, dataclasses.replace(PUMP_LOST, front_wheel_angle_rad=0.1), 0.5)[-1]
    assert drifting.mode is Mode.REAR_AXLE and not drifting.front_castered
    vented = dataclasses.replace(PUMP_LOST, pressure_a_pa=0.9 * supervisor_parameters.caster_pressure_max_pa,
                                 pressure_b_pa=0.9 * supervisor_parameters.caster_pressure_max_pa)
    confirm_steps = round(supervisor_parameters.fallback_confirm_s / DT_S)
    castered = [o.front_castered for o in _run(supervisor, vented, 10.0)]
    assert castered.index(True) == confirm_steps - 1 and all(castered[confirm_steps - 1:])
    out = supervisor.update(vented, DT_S)
    assert "front castered (chambers at" in out.reason
    # At steady state: (6.24) of the whole command, or (6.16) of the shortfall (the front straight here).
    model = supervisor_parameters.vehicle
    if castered_front_filter == "castered":
        a, b, c, d = model.castered_filter(HEALTHY.speed_m_s)
        steady = float(c @ np.linalg.solve(-a, b) + d)
    else:
        gain, zero, pole = model.rear_filter(HEALTHY.speed_m_s)
        steady = gain * zero / pole
    assert out.rear_feedforward_rad == pytest.approx(steady * HEALTHY.driver_wheel_angle_rad, rel=1e-3)
    assert supervisor.update(PUMP_LOST, DT_S).front_castered, "latched: pressure back changes nothing"
    standing = dataclasses.replace(HEALTHY, speed_m_s=0.0)
    rearmed = _run(supervisor, standing, supervisor_parameters.rearm_after_s + 0.01)[-1]
    assert rearmed.mode is Mode.NORMAL and not rearmed.front_castered


def test_vented_chambers_of_a_front_that_is_not_lost_are_no_caster(supervisor: FailSafeSupervisor) -> None:
    out = _run(supervisor, dataclasses.replace(HEALTHY, pressure_a_pa=1e5, pressure_b_pa=1e5), 0.5)[-1]
    assert out.mode is Mode.NORMAL and not out.front_castered


def test_the_yaw_rate_feedback_steers_against_the_yaw_error(supervisor: FailSafeSupervisor) -> None:
    """Yawing left faster than asked: (6.26) steers the rear left, which yaws the truck right."""
    yawing = dataclasses.replace(PUMP_LOST, driver_wheel_angle_rad=0.0, yaw_rate_rad_s=0.05)
    out = _run(supervisor, yawing, 0.2)[-1]
    assert out.mode is Mode.REAR_AXLE and out.desired_yaw_rate_rad_s < 0.05
    assert out.rear_feedback_rad > 0.0


def test_a_brief_dropout_does_not_change_the_fallback_a_long_one_does(
    supervisor: FailSafeSupervisor, supervisor_parameters: SupervisorParameters
) -> None:
    _run(supervisor, PUMP_LOST, 0.2)
    brief = supervisor_parameters.fallback_confirm_s - DT_S
    no_vehicle = dataclasses.replace(PUMP_LOST, speed_m_s=math.nan, yaw_rate_rad_s=math.nan)
    assert set(_modes(_run(supervisor, no_vehicle, brief))) == {Mode.REAR_AXLE}
    assert _modes(_run(supervisor, no_vehicle, 2 * DT_S))[-1] is Mode.CLUTCH
    assert _modes(_run(supervisor, PUMP_LOST, DT_S)) == [Mode.REAR_AXLE], "back once the vehicle state is"
    no_rear = dataclasses.replace(PUMP_LOST, rear_axle_available=False)
    assert set(_modes(_run(supervisor, no_rear, brief))) == {Mode.REAR_AXLE}
    out = _run(supervisor, no_rear, 2 * DT_S)[-1]
    assert out.mode is Mode.CLUTCH and out.clutch_engaged and not out.rear_active
    assert "rear axle failed" in out.reason
    assert _modes(_run(supervisor, PUMP_LOST, 1.0))[-1] is Mode.CLUTCH, "a failed rear axle is not trusted again"


def test_without_clutch_differential_braking_then_safe_stop(
    supervisor_parameters: SupervisorParameters, limits: SteeringLimits
) -> None:
    no_clutch = dataclasses.replace(supervisor_parameters, clutch_installed=False)
    supervisor = _armed(no_clutch, limits)
    no_rear = dataclasses.replace(PUMP_LOST, rear_axle_available=False)
    outputs = _run(supervisor, no_rear, no_clutch.differential_braking_max_s + 1.0)
    braking = [o for o in outputs if o.mode is Mode.DIFFERENTIAL_BRAKING]
    assert len(braking) * DT_S == pytest.approx(no_clutch.differential_braking_max_s, abs=1.5 * DT_S)
    assert all(o.yaw_moment_active and 0.0 < o.yaw_moment_nm <= limits.yaw_moment_max_nm for o in braking), (
        "the driver asks left: the brakes yaw the truck left, within the limit")
    last = outputs[-1]
    assert last.mode is Mode.SAFE_STOP
    assert not (last.rear_active or last.clutch_engaged or last.yaw_moment_active)
    # Only SAFE_STOP asks the service brakes to stop the truck, at the configured deceleration.
    assert {o.deceleration_m_s2 for o in outputs if o.mode is Mode.SAFE_STOP} == {
        no_clutch.safe_stop_deceleration_m_s2}
    assert all(o.deceleration_m_s2 == 0.0 for o in outputs if o.mode is not Mode.SAFE_STOP)


def test_a_slow_truck_uses_the_clutch(supervisor: FailSafeSupervisor,
                                     supervisor_parameters: SupervisorParameters) -> None:
    slow = dataclasses.replace(PUMP_LOST, speed_m_s=0.5 * (supervisor_parameters.standstill_speed_m_s
                                                           + supervisor_parameters.rear_axle_speed_min_m_s))
    assert _modes(_run(supervisor, slow, 0.3))[-1] is Mode.CLUTCH


def test_at_standstill_a_dead_engine_only_degrades_and_a_healthy_front_rearms(
    supervisor: FailSafeSupervisor, supervisor_parameters: SupervisorParameters
) -> None:
    parked_off = dataclasses.replace(PUMP_LOST, speed_m_s=0.0)
    assert set(_modes(_run(supervisor, parked_off, 5.0))) == {Mode.DEGRADED}, "key-on before the engine runs"
    assert _modes(_run(supervisor, PUMP_LOST, DT_S)) == [Mode.REAR_AXLE], "moving, the confirmed fault loses it"
    stopped = _modes(_run(supervisor, dataclasses.replace(HEALTHY, speed_m_s=0.0), supervisor_parameters.rearm_after_s))
    assert stopped[-2] in FRONT_LOST_MODES and stopped[-1] is Mode.NORMAL, "re-armed on the rearm_after_s-th step"
    assert _modes(_run(supervisor, HEALTHY, DT_S)) == [Mode.NORMAL]


def test_a_saturated_controller_is_not_a_lost_front_a_plate_that_does_not_follow_is(
    supervisor: FailSafeSupervisor, supervisor_parameters: SupervisorParameters
) -> None:
    p = supervisor_parameters
    outrun = dataclasses.replace(HEALTHY, tracking_error_m=0.5 * (p.tracking_error_max_m
                                                                  + p.tracking_error_saturated_max_m),
                                 controller_saturated=True, beta_command=1.0, beta_measured=0.95)
    # The plate strokes toward the command at its fastest rate, and stops 5 % short of it.
    stroke_s = outrun.beta_measured / p.swash_plate_rate_max_1_s
    stroking = [dataclasses.replace(outrun, beta_measured=p.swash_plate_rate_max_1_s * k * DT_S)
                for k in range(round(stroke_s / DT_S))]
    modes = [m for inputs in stroking for m in _modes(_run(supervisor, inputs, DT_S))]
    assert set(modes + _modes(_run(supervisor, outrun, 1.0))) == {Mode.NORMAL}, \
        "the setpoint outruns a pump that follows"
    stuck = dataclasses.replace(outrun, beta_measured=0.3)
    modes = _modes(_run(supervisor, stuck, 1.0))
    # The residual (0.05, low-passed toward 0.7) crosses beta_error_max within one time constant,
    # then the fault must last beta_confirm_s.
    handover_s = (modes.index(Mode.REAR_AXLE) + 1) * DT_S
    assert p.beta_confirm_s < handover_s <= p.beta_confirm_s + 1.0 / p.beta_residual_cutoff_rad_s
    assert "swash_plate_not_following" in supervisor.update(stuck, DT_S).reason


def test_a_large_saturated_error_loses_the_front(supervisor: FailSafeSupervisor,
                                                supervisor_parameters: SupervisorParameters) -> None:
    p = supervisor_parameters
    runaway = dataclasses.replace(HEALTHY, tracking_error_m=2 * p.tracking_error_saturated_max_m,
                                  controller_saturated=True)
    modes = _modes(_run(supervisor, runaway, 1.0))
    assert modes.index(Mode.REAR_AXLE) + 1 == round(p.saturated_confirm_s / DT_S)


def test_a_stale_standstill_speed_does_not_keep_a_moving_truck_from_latching(
    supervisor: FailSafeSupervisor,
) -> None:
    """Stopped, the yaw-rate reading drops out; the truck drives off and loses its pump: the front is lost."""
    _run(supervisor, dataclasses.replace(HEALTHY, speed_m_s=0.0), 1.0)
    no_gyro = dataclasses.replace(PUMP_LOST, yaw_rate_rad_s=math.nan)
    out = _run(supervisor, no_gyro, 0.5)[-1]
    assert out.mode in FRONT_LOST_MODES, out.reason
    assert _run(supervisor, dataclasses.replace(HEALTHY, speed_m_s=math.nan), 2.0)[-1].mode in FRONT_LOST_MODES, (
        "no speed at all is no standstill: no re-arming")


def test_a_rear_axle_out_while_the_front_steers_degrades_and_is_trusted_again(
    supervisor: FailSafeSupervisor, supervisor_parameters: SupervisorParameters
) -> None:
    out = _run(supervisor, dataclasses.replace(HEALTHY, rear_axle_available=False), 0.5)[-1]
    assert out.mode is Mode.DEGRADED and "rear_axle_unavailable" in out.active_faults
    assert _run(supervisor, HEALTHY, DT_S)[-1].mode is Mode.NORMAL
    assert _run(supervisor, PUMP_LOST, 0.2)[-1].mode is Mode.REAR_AXLE, "the rear axle is back: it steers"


def test_rearming_counts_healthy_time_at_standstill_only(
    supervisor: FailSafeSupervisor, supervisor_parameters: SupervisorParameters
) -> None:
    _run(supervisor, HEALTHY, 2.0)
    _run(supervisor, PUMP_LOST, 0.2)
    assert _run(supervisor, HEALTHY, 2.0)[-1].mode is Mode.REAR_AXLE
    stopped = _modes(_run(supervisor, dataclasses.replace(HEALTHY, speed_m_s=0.0), supervisor_parameters.rearm_after_s))
    assert stopped[-2] in FRONT_LOST_MODES and stopped[-1] is Mode.NORMAL, "the 2 s healthy on the move do not count"


def test_standing_without_clutch_or_rear_axle_is_a_safe_stop_with_no_braking(
    supervisor_parameters: SupervisorParameters, limits: SteeringLimits
) -> None:
    supervisor = _armed(dataclasses.replace(supervisor_parameters, clutch_installed=False), limits)
    no_rear = dataclasses.replace(PUMP_LOST, rear_axle_available=False)
    assert _run(supervisor, no_rear, 0.5)[-1].mode is Mode.DIFFERENTIAL_BRAKING
    out = _run(supervisor, dataclasses.replace(no_rear, speed_m_s=0.0), 0.2)[-1]
    assert out.mode is Mode.SAFE_STOP and not out.yaw_moment_active
    assert out.deceleration_m_s2 > 0.0, "standing at SAFE_STOP, the brakes hold the truck"


def test_the_safe_stop_deceleration_is_cut_to_the_shared_limit(
    supervisor_parameters: SupervisorParameters, limits: SteeringLimits
) -> None:
    hard = dataclasses.replace(supervisor_parameters, clutch_installed=False,
                               safe_stop_deceleration_m_s2=limits.deceleration_max_m_s2 + 2.0)
    supervisor = _armed(hard, limits)
    no_rear = dataclasses.replace(PUMP_LOST, rear_axle_available=False)
    _run(supervisor, no_rear, 0.5)  # lost on the move
    out = _run(supervisor, dataclasses.replace(no_rear, speed_m_s=0.0), 0.2)[-1]
    assert out.mode is Mode.SAFE_STOP and out.deceleration_m_s2 == limits.deceleration_max_m_s2


def test_bad_time_step_is_refused_by_name(supervisor: FailSafeSupervisor) -> None:
    with pytest.raises(ValueError, match=r"dt_s = 0\.0 s must be finite and > 0"):
        supervisor.update(HEALTHY, 0.0)


maybe_nan = st.one_of(st.floats(-1e6, 1e6), st.just(math.nan), st.just(math.inf))
inputs = st.builds(
    SupervisorInputs,
    tracking_error_m=st.one_of(st.floats(-0.05, 0.05), st.just(math.nan)),
    controller_inputs_valid=st.booleans(),
    controller_saturated=st.booleans(),
    beta_command=st.one_of(st.floats(-1.0, 1.0), st.just(math.nan)),
    beta_measured=st.one_of(st.floats(-1.0, 1.0), st.just(math.nan)),
    pump_speed_rpm=st.one_of(st.floats(0.0, 3000.0), st.just(math.nan)),
    charge_pressure_pa=st.one_of(st.floats(0.0, 3e6), st.just(math.nan)),
    driver_wheel_angle_rad=maybe_nan,
    speed_m_s=st.one_of(st.floats(0.0, 40.0), st.just(math.nan)),
    yaw_rate_rad_s=maybe_nan,
    front_wheel_angle_rad=maybe_nan,
    rear_axle_available=st.booleans(),
)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(inputs, st.integers(1, 200)), min_size=1, max_size=20), st.booleans())
def test_any_input_sequence_keeps_limits_and_leaves_a_lost_front_only_at_standstill(
    supervisor_parameters: SupervisorParameters, limits: SteeringLimits,
    sequence: list[tuple[SupervisorInputs, int]], clutch_installed: bool,
) -> None:
    params = dataclasses.replace(supervisor_parameters, clutch_installed=clutch_installed)
    supervisor = _armed(params, limits)
    previous_angle, previous_mode = 0.0, Mode.NORMAL
    for step_inputs, repeat in sequence:
        speed = step_inputs.speed_m_s  # standstill needs a fresh speed; a missing one counts as moving
        standing = math.isfinite(speed) and speed < params.standstill_speed_m_s
        for _ in range(repeat):
            out = supervisor.update(step_inputs, DT_S)
            assert math.isfinite(out.rear_angle_rad) and math.isfinite(out.yaw_moment_nm)
            assert abs(out.rear_angle_rad) <= limits.rear_wheel_angle_max_rad
            assert abs(out.rear_angle_rad - previous_angle) <= limits.rear_wheel_rate_max_rad_s * DT_S * (1 + 1e-9)
            assert abs(out.yaw_moment_nm) <= limits.yaw_moment_max_nm
            if previous_mode in FRONT_LOST_MODES and out.mode not in FRONT_LOST_MODES:
                assert standing, "a lost front is re-armed only at standstill"
            if out.mode in FRONT_LOST_MODES and previous_mode not in FRONT_LOST_MODES:
                assert not standing, "a front fault does not latch at standstill"
            assert out.rear_active == (out.mode is Mode.REAR_AXLE)
            assert out.clutch_engaged == (out.mode is Mode.CLUTCH)
            assert out.yaw_moment_active == (out.mode is Mode.DIFFERENTIAL_BRAKING)
            assert not (out.yaw_moment_active and standing), "no braking budget spent standing"
            assert out.mode is not Mode.CLUTCH or clutch_installed
            assert set(out.active_faults) <= FRONT_FAULT_NAMES | REPORTED_CONDITION_NAMES, out.active_faults
            previous_angle, previous_mode = out.rear_angle_rad, out.mode


def test_the_names_it_reports_are_its_published_sets_and_each_front_fault_name_is_reached(
        supervisor_parameters: SupervisorParameters, limits: SteeringLimits) -> None:
    """``FRONT_FAULT_NAMES`` and ``REPORTED_CONDITION_NAMES`` are what benchmarks and tests match faults by: every
    name a run reports is in them, and each front fault name is reported by the input that stands for it."""
    p = supervisor_parameters
    causes = {
        "front_silent": dataclasses.replace(HEALTHY, tracking_error_m=math.nan),
        "tracking_error": dataclasses.replace(HEALTHY, tracking_error_m=2 * p.tracking_error_max_m),
        "pump_speed_low": dataclasses.replace(HEALTHY, pump_speed_rpm=0.0),
        "swash_plate_not_following": dataclasses.replace(HEALTHY, beta_command=1.0, beta_measured=0.0),
        "piston_not_following_flow": dataclasses.replace(HEALTHY, beta_command=0.3, beta_measured=0.3),
        "charge_pressure_low": dataclasses.replace(HEALTHY, charge_pressure_pa=0.0),
        "controller_holding": dataclasses.replace(HEALTHY, controller_inputs_valid=False),
        "rear_axle_unavailable": dataclasses.replace(HEALTHY, rear_axle_available=False),
        "vehicle_state_missing": dataclasses.replace(HEALTHY, speed_m_s=math.nan, yaw_rate_rad_s=math.nan),
    }
    assert set(causes) == FRONT_FAULT_NAMES | REPORTED_CONDITION_NAMES
    for name, inputs in causes.items():
        outputs = _run(_armed(p, limits), inputs, 1.0, piston_follows=name != "piston_not_following_flow")
        reported = {n for o in outputs for n in o.active_faults}
        assert name in reported, (name, reported)
        assert reported <= FRONT_FAULT_NAMES | REPORTED_CONDITION_NAMES, reported


def test_the_swash_plate_model_is_the_swash_plate_loop_as_its_controller_is_tuned(
        supervisor_parameters: SupervisorParameters) -> None:
    """The supervisor's healthy plate follows the controller's bandwidth and the charge pump's full swing
    (-1 to +1 in full_swing_time_s): a retuned loop without the supervisor's model would raise false alarms."""
    from dcsteer_control.swash_plate_control import SwashPlateParameters

    controller = load_yaml(SwashPlateParameters, Path(__file__).resolve().parents[2]
                           / "ros2_ws/src/dcsteer_control/config/swash_plate_controller.yaml", "swash_plate_controller")
    assert supervisor_parameters.swash_plate_bandwidth_rad_s == controller.bandwidth_rad_s
    assert supervisor_parameters.swash_plate_rate_max_1_s == pytest.approx(
        2.0 / controller.charge_pump.full_swing_time_s, rel=5e-3)
