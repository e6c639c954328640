"""The fail-safe modes: confirmation, latching, the order of the fallbacks, limits for any input sequence."""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dcsteer_common.limits import SteeringLimits
from dcsteer_failsafe.supervisor import (
    FRONT_LOST_MODES,
    FailSafeSupervisor,
    Mode,
    SupervisorInputs,
    SupervisorParameters,
)

DT_S = 0.01
HEALTHY = SupervisorInputs(
    tracking_error_m=2e-4, controller_inputs_valid=True, controller_saturated=False, beta_command=0.1,
    beta_measured=0.1, pump_speed_rpm=1400.0, charge_pressure_pa=2.1e6,
    driver_wheel_angle_rad=0.02, speed_m_s=20.0, yaw_rate_rad_s=0.0, rear_axle_available=True,
)
PUMP_LOST = dataclasses.replace(HEALTHY, pump_speed_rpm=0.0, controller_inputs_valid=False)


def _run(supervisor: FailSafeSupervisor, inputs: SupervisorInputs, seconds: float) -> list[Mode]:
    return [supervisor.update(inputs, DT_S).mode for _ in range(round(seconds / DT_S))]


def test_a_healthy_truck_stays_normal_with_the_rear_straight(
    supervisor_parameters: SupervisorParameters, limits: SteeringLimits
) -> None:
    supervisor = FailSafeSupervisor(supervisor_parameters, limits)
    for _ in range(200):
        out = supervisor.update(HEALTHY, DT_S)
        assert (out.mode, out.rear_active, out.clutch_engaged, out.yaw_moment_active) == (
            Mode.NORMAL, False, False, False)
        assert out.rear_angle_rad == 0.0 and out.yaw_moment_nm == 0.0
    assert out.desired_yaw_rate_rad_s > 0.0, "the desired yaw rate (6.12) follows the driver's left command"


def test_a_short_fault_degrades_and_clears(supervisor_parameters: SupervisorParameters, limits: SteeringLimits) -> None:
    supervisor = FailSafeSupervisor(supervisor_parameters, limits)
    short = supervisor_parameters.fault_confirm_s - DT_S
    modes = _run(supervisor, dataclasses.replace(HEALTHY, tracking_error_m=0.02), short)
    assert set(modes) == {Mode.DEGRADED}
    assert _run(supervisor, HEALTHY, DT_S) == [Mode.NORMAL]


def test_pump_loss_hands_over_to_the_rear_axle_after_the_confirmation_time_and_latches(
    supervisor_parameters: SupervisorParameters, limits: SteeringLimits
) -> None:
    supervisor = FailSafeSupervisor(supervisor_parameters, limits)
    _run(supervisor, HEALTHY, 1.0)
    modes = _run(supervisor, PUMP_LOST, 0.2)
    first = modes.index(Mode.REAR_AXLE)
    # A fault seen on a step is taken to have lasted that step: confirmed on its n-th step.
    assert (first + 1) * DT_S == pytest.approx(supervisor_parameters.fault_confirm_s, abs=1e-9)
    assert set(modes[:first]) == {Mode.DEGRADED}
    out = supervisor.update(HEALTHY, DT_S)
    assert out.mode is Mode.REAR_AXLE, "a lost front stays lost when its signals look good again"
    assert "pump_speed_low" in out.reason
    assert out.rear_active and not out.clutch_engaged and not out.yaw_moment_active
    # Steering left at 20 m/s with the front lost: the rear steers right (figure 6.5).
    assert out.rear_angle_rad < 0.0


def test_fallbacks_in_order_rear_axle_clutch(supervisor_parameters: SupervisorParameters,
                                             limits: SteeringLimits) -> None:
    supervisor = FailSafeSupervisor(supervisor_parameters, limits)
    assert _run(supervisor, PUMP_LOST, 0.2)[-1] is Mode.REAR_AXLE
    out = supervisor.update(dataclasses.replace(PUMP_LOST, rear_axle_available=False), DT_S)
    assert out.mode is Mode.CLUTCH and out.clutch_engaged and not out.rear_active
    assert "rear axle unavailable" in out.reason
    assert supervisor.update(PUMP_LOST, DT_S).mode is Mode.CLUTCH, "the rear axle is not trusted again"


def test_without_clutch_differential_braking_then_safe_stop(
    supervisor_parameters: SupervisorParameters, limits: SteeringLimits
) -> None:
    no_clutch = dataclasses.replace(supervisor_parameters, clutch_installed=False)
    supervisor = FailSafeSupervisor(no_clutch, limits)
    no_rear = dataclasses.replace(PUMP_LOST, rear_axle_available=False, yaw_rate_rad_s=-0.05)
    modes = _run(supervisor, no_rear, no_clutch.differential_braking_max_s + 1.0)
    braking = [m for m in modes if m is Mode.DIFFERENTIAL_BRAKING]
    assert len(braking) * DT_S == pytest.approx(no_clutch.differential_braking_max_s, abs=1.5 * DT_S)
    assert modes[-1] is Mode.SAFE_STOP
    out = supervisor.update(no_rear, DT_S)
    assert not (out.rear_active or out.clutch_engaged or out.yaw_moment_active)


def test_differential_braking_yaws_toward_the_driver(supervisor_parameters: SupervisorParameters,
                                                     limits: SteeringLimits) -> None:
    no_clutch = dataclasses.replace(supervisor_parameters, clutch_installed=False)
    supervisor = FailSafeSupervisor(no_clutch, limits)
    out = _run(supervisor, dataclasses.replace(PUMP_LOST, rear_axle_available=False), 0.5)
    last = supervisor.update(dataclasses.replace(PUMP_LOST, rear_axle_available=False), DT_S)
    assert out[-1] is Mode.DIFFERENTIAL_BRAKING and last.yaw_moment_active
    assert 0.0 < last.yaw_moment_nm <= limits.yaw_moment_max_nm


def test_slow_truck_uses_the_clutch(supervisor_parameters: SupervisorParameters, limits: SteeringLimits) -> None:
    supervisor = FailSafeSupervisor(supervisor_parameters, limits)
    slow = dataclasses.replace(PUMP_LOST, speed_m_s=0.5 * supervisor_parameters.rear_axle_speed_min_m_s)
    assert _run(supervisor, slow, 0.2)[-1] is Mode.CLUTCH


def test_a_saturated_controller_is_not_a_lost_front_a_plate_that_does_not_follow_is(
    supervisor_parameters: SupervisorParameters, limits: SteeringLimits
) -> None:
    supervisor = FailSafeSupervisor(supervisor_parameters, limits)
    outrun = dataclasses.replace(HEALTHY, tracking_error_m=0.02, controller_saturated=True, beta_command=1.0,
                                 beta_measured=0.95)
    assert set(_run(supervisor, outrun, 1.0)) == {Mode.NORMAL}, "the setpoint outruns a pump that follows"
    stuck = dataclasses.replace(outrun, beta_measured=0.3)
    modes = _run(supervisor, stuck, 1.0)
    # The residual (0.05 low-passed toward 0.7) crosses beta_error_max within one time constant
    # (0.1 s), then the fault must last beta_confirm_s.
    p = supervisor_parameters
    handover_s = (modes.index(Mode.REAR_AXLE) + 1) * DT_S
    assert p.beta_confirm_s < handover_s <= p.beta_confirm_s + 1.0 / p.beta_residual_cutoff_rad_s
    assert "swash_plate_not_following" in supervisor.update(stuck, DT_S).reason


def test_bad_time_step_is_refused_by_name(supervisor_parameters: SupervisorParameters, limits: SteeringLimits) -> None:
    with pytest.raises(ValueError, match=r"dt_s = 0\.0 s must be finite and > 0"):
        FailSafeSupervisor(supervisor_parameters, limits).update(HEALTHY, 0.0)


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
    rear_axle_available=st.booleans(),
)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(inputs, st.integers(1, 30)), min_size=1, max_size=30), st.booleans())
def test_any_input_sequence_keeps_limits_and_never_returns_from_a_lost_front(
    supervisor_parameters: SupervisorParameters, limits: SteeringLimits,
    sequence: list[tuple[SupervisorInputs, int]], clutch_installed: bool,
) -> None:
    params = dataclasses.replace(supervisor_parameters, clutch_installed=clutch_installed)
    supervisor = FailSafeSupervisor(params, limits)
    previous_angle, previous_mode = 0.0, Mode.NORMAL
    for step_inputs, repeat in sequence:
        for _ in range(repeat):
            out = supervisor.update(step_inputs, DT_S)
            assert math.isfinite(out.rear_angle_rad) and math.isfinite(out.yaw_moment_nm)
            assert abs(out.rear_angle_rad) <= limits.rear_wheel_angle_max_rad
            assert abs(out.rear_angle_rad - previous_angle) <= limits.rear_wheel_rate_max_rad_s * DT_S * (1 + 1e-9)
            assert abs(out.yaw_moment_nm) <= limits.yaw_moment_max_nm
            if previous_mode in FRONT_LOST_MODES:
                assert out.mode >= previous_mode
            assert out.rear_active == (out.mode is Mode.REAR_AXLE)
            assert not out.clutch_engaged or (clutch_installed and out.mode in FRONT_LOST_MODES)
            previous_angle, previous_mode = out.rear_angle_rad, out.mode
