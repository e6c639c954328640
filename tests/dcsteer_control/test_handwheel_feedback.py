"""Handwheel feedback: ratio schedule, stroke and rate limits, feel torque limit, bad inputs."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dcsteer_bench.ros_free_loop import controller_parameters
from dcsteer_common.limits import SteeringLimits
from dcsteer_control.guard import InputFault, all_finite
from dcsteer_control.handwheel_feedback import HandwheelFeedback, HandwheelFeedbackParameters, HandwheelInputs
from dcsteer_plant.truck_parameters import fl60_parameters

DT_S = 0.001
angles = st.floats(min_value=-50.0, max_value=50.0, allow_nan=False)
rates = st.floats(min_value=-100.0, max_value=100.0, allow_nan=False)
speeds = st.floats(min_value=0.0, max_value=60.0, allow_nan=False)
pressures = st.floats(min_value=0.0, max_value=4e7, allow_nan=False)
inputs = st.builds(
    HandwheelInputs,
    handwheel_angle_rad=angles,
    handwheel_rate_rad_s=rates,
    handwheel_torque_nm=st.floats(min_value=-50.0, max_value=50.0),
    vehicle_speed_m_s=speeds,
    front_wheel_angle_rad=st.floats(min_value=-1.5, max_value=1.5),
    pressure_a_pa=pressures,
    pressure_b_pa=pressures,
    input_age_s=st.just(0.0),
)


def at_rest(angle_rad: float, speed_m_s: float) -> HandwheelInputs:
    return HandwheelInputs(angle_rad, 0.0, 0.0, speed_m_s, 0.0, 1e6, 1e6, 0.0)


@given(st.lists(speeds, min_size=2, max_size=50))
def test_ratio_is_monotonic_in_speed(
    handwheel_parameters: HandwheelFeedbackParameters, speed_list: list[float]
) -> None:
    ordered = sorted(speed_list)
    ratios = [handwheel_parameters.steering_ratio(v) for v in ordered]
    assert all(a <= b for a, b in itertools.pairwise(ratios))
    assert handwheel_parameters.steering_ratio(0.0) < handwheel_parameters.steering_ratio(30.0)


def test_fewer_turns_lock_to_lock_when_parking(
    handwheel_parameters: HandwheelFeedbackParameters, limits: SteeringLimits
) -> None:
    feedback = HandwheelFeedback(handwheel_parameters, limits)
    full_lock = feedback.position_max_m / (
        handwheel_parameters.linkage.pitch_radius_m * handwheel_parameters.linkage.linkage_ratio
    )

    def turns_lock_to_lock(speed: float) -> float:
        return 2 * full_lock * handwheel_parameters.steering_ratio(speed) / (2 * math.pi)

    conventional_turns = 5.5  # limits file: the FL60's gear, 5.5 turns lock to lock
    assert turns_lock_to_lock(0.0) < 0.7 * conventional_turns < 1.1 * conventional_turns < turns_lock_to_lock(25.0)


@settings(max_examples=200, deadline=None)
@given(st.lists(inputs, min_size=1, max_size=60))
def test_stroke_and_rate_limits_hold_for_any_input(
    handwheel_parameters: HandwheelFeedbackParameters, limits: SteeringLimits, sequence: list[HandwheelInputs]
) -> None:
    feedback = HandwheelFeedback(handwheel_parameters, limits)
    x_max, v_max = limits.piston_position_max_m, limits.piston_velocity_max_m_s
    linkage = handwheel_parameters.linkage
    start = sequence[0].front_wheel_angle_rad * linkage.pitch_radius_m * linkage.linkage_ratio
    previous = math.copysign(min(abs(start), x_max), start)
    for item in sequence:
        out = feedback.update(item, DT_S)
        assert abs(out.position_m) <= x_max
        assert abs(out.road_wheel_angle_rad) <= limits.road_wheel_angle_max_rad
        assert abs(out.velocity_m_s) <= v_max * (1 + 1e-12)
        assert abs(out.position_m - previous) <= v_max * DT_S * (1 + 1e-9)
        assert abs(out.feel_torque_nm) <= limits.handwheel_torque_max_nm
        previous = out.position_m


def test_setpoint_beyond_stroke_is_limited_and_flagged(
    handwheel_parameters: HandwheelFeedbackParameters, limits: SteeringLimits
) -> None:
    feedback = HandwheelFeedback(handwheel_parameters, limits)
    out = feedback.update(at_rest(30.0, 0.0), DT_S)
    assert out.limited
    for _ in range(5000):
        out = feedback.update(at_rest(30.0, 0.0), DT_S)
    assert out.position_m == feedback.position_max_m and out.limited and out.velocity_m_s == 0.0
    assert out.feel_torque_nm == -limits.handwheel_torque_max_nm and out.torque_saturated  # end of travel


def test_feel_is_light_when_parking_and_firmer_at_speed(
    handwheel_parameters: HandwheelFeedbackParameters, limits: SteeringLimits
) -> None:
    def torque(speed: float) -> float:
        return HandwheelFeedback(handwheel_parameters, limits).update(at_rest(0.5, speed), DT_S).feel_torque_nm

    assert torque(0.0) < 0.0 and torque(25.0) < torque(10.0) < torque(0.0)  # always centring, firmer with speed


def test_road_feel_opposes_the_load(handwheel_parameters: HandwheelFeedbackParameters, limits: SteeringLimits) -> None:
    """p_B > p_A holds the piston left against a centring load: the driver feels it to the right."""
    feedback = HandwheelFeedback(handwheel_parameters, limits)
    loaded = feedback.update(HandwheelInputs(0.0, 0.0, 0.0, 10.0, 0.0, 1e6, 11e6, 0.0), DT_S)
    assert loaded.feel_torque_nm < 0.0


def test_non_finite_and_stale_inputs_never_reach_the_output(
    handwheel_parameters: HandwheelFeedbackParameters, limits: SteeringLimits
) -> None:
    feedback = HandwheelFeedback(handwheel_parameters, limits)
    good = HandwheelInputs(0.2, 1.0, 0.5, 5.0, 0.0, 1e6, 2e6, 0.0)
    first = feedback.update(replace(good, handwheel_angle_rad=math.nan), DT_S)
    assert (first.position_m, first.inputs_valid, first.fault) == (0.0, False, InputFault.NOT_FINITE)
    last_good = feedback.update(good, DT_S)
    names = (
        "handwheel_angle_rad",
        "handwheel_rate_rad_s",
        "handwheel_torque_nm",
        "front_wheel_angle_rad",
        "input_age_s",
    )
    for name in names:
        for bad in (math.nan, math.inf, -math.inf):
            held = feedback.update(replace(good, **{name: bad}), DT_S)
            values = (held.position_m, held.velocity_m_s, held.feel_torque_nm, held.road_wheel_angle_rad)
            assert all(math.isfinite(v) for v in values)
            assert held.position_m == last_good.position_m and held.velocity_m_s == 0.0
            assert not held.inputs_valid and held.fault is InputFault.NOT_FINITE
    stale = feedback.update(replace(good, input_age_s=1.0), DT_S)
    assert stale.fault is InputFault.STALE and stale.held_count == 1 + 3 * len(names) + 1


@settings(deadline=None, max_examples=50)
@given(st.lists(inputs, min_size=2, max_size=40))
def test_acceleration_limit_holds_for_any_input(
    handwheel_parameters: HandwheelFeedbackParameters, limits: SteeringLimits, sequence: list[HandwheelInputs]
) -> None:
    feedback = HandwheelFeedback(handwheel_parameters, limits)
    a_max = handwheel_parameters.acceleration_max_m_s2
    previous = 0.0  # the shaper starts at rest
    for item in sequence:
        out = feedback.update(item, DT_S)
        assert abs(out.velocity_m_s - previous) <= a_max * DT_S * (1.0 + 1e-9)
        assert abs(out.velocity_m_s) <= limits.piston_velocity_max_m_s
        assert abs(out.position_m) <= feedback.position_max_m
        previous = out.velocity_m_s


def test_setpoint_velocity_is_the_derivative_of_the_position_and_stops_inside_the_stroke(
    handwheel_parameters: HandwheelFeedbackParameters, limits: SteeringLimits
) -> None:
    feedback = HandwheelFeedback(handwheel_parameters, limits)
    outputs = [feedback.update(at_rest(50.0 * min(1.0, k / 500), 0.0), DT_S) for k in range(3000)]
    for before, after in itertools.pairwise(outputs):
        assert math.isclose(after.position_m - before.position_m, after.velocity_m_s * DT_S, abs_tol=1e-12)
    assert max(out.position_m for out in outputs) <= feedback.position_max_m
    assert math.isclose(outputs[-1].position_m, feedback.position_max_m, rel_tol=1e-6)
    assert outputs[-1].velocity_m_s == 0.0


def test_setpoint_follows_a_slow_request_exactly(
    handwheel_parameters: HandwheelFeedbackParameters, limits: SteeringLimits
) -> None:
    """Within the limits the shaper changes nothing: the setpoint is the request."""
    feedback = HandwheelFeedback(handwheel_parameters, limits)
    travel = handwheel_parameters.linkage.pitch_radius_m * handwheel_parameters.linkage.linkage_ratio
    ratio = handwheel_parameters.steering_ratio(0.0)
    w = 2.0 * math.pi * 0.1
    for k in range(2000):
        t = k * DT_S
        angle, rate = 1.0 * math.sin(w * t), w * math.cos(w * t)
        out = feedback.update(HandwheelInputs(angle, rate, 0.0, 0.0, 0.0, 1e6, 1e6, 0.0), DT_S)
        if t > 0.5:  # after the start from rest, which the acceleration limit rounds off
            assert math.isclose(out.position_m, travel * angle / ratio, abs_tol=1e-9)


def test_speed_filter_step_response_is_first_order(
    handwheel_parameters: HandwheelFeedbackParameters, limits: SteeringLimits
) -> None:
    """A step of the speed moves the ratio as 1 - exp(-w t): 63 % after one time constant, no overshoot."""
    feedback = HandwheelFeedback(handwheel_parameters, limits)
    low, high = handwheel_parameters.schedule.speed_parking_m_s, handwheel_parameters.schedule.speed_highway_m_s
    feedback.update(at_rest(0.0, low), DT_S)
    tau_s = 1.0 / handwheel_parameters.speed_filter_cutoff_rad_s
    ratios = [feedback.update(at_rest(0.0, high), DT_S).steering_ratio for _ in range(round(3.0 * tau_s / DT_S))]
    r_low, r_high = handwheel_parameters.steering_ratio(low), handwheel_parameters.steering_ratio(high)
    share = [(r - r_low) / (r_high - r_low) for r in ratios]
    k_tau = round(tau_s / DT_S) - 1
    assert math.isclose(share[k_tau], 1.0 - math.exp(-1.0), abs_tol=2e-3)
    assert all(b >= a for a, b in itertools.pairwise(share)) and max(share) < 1.0




@pytest.mark.parametrize("angle_rad", [1e308, -1e308, 1e150])
@pytest.mark.parametrize("rate_rad_s", [1e308, -1e308, 0.0])
def test_huge_finite_inputs_give_finite_limited_outputs(
    handwheel_parameters: HandwheelFeedbackParameters, limits: SteeringLimits, angle_rad: float, rate_rad_s: float
) -> None:
    """Finite but absurd sensor values (overflowing products inside the feel) never send inf or NaN."""
    feedback = HandwheelFeedback(handwheel_parameters, limits)
    out = feedback.update(HandwheelInputs(angle_rad, rate_rad_s, 0.0, 20.0, 0.0, 1e6, 1e6, 0.0), DT_S)
    assert all_finite(out)
    assert abs(out.feel_torque_nm) <= limits.handwheel_torque_max_nm
    assert abs(out.position_m) <= limits.piston_position_max_m


@pytest.mark.parametrize("actuator", ["single_rack", "linear"])
def test_the_setpoint_uses_the_trucks_own_linkage(actuator: str) -> None:
    """The setpoint's road wheel angle and the truck's are the same angle: one piston travel per wheel radian."""
    linkage = controller_parameters(actuator).handwheel.linkage
    assert linkage.pitch_radius_m * linkage.linkage_ratio == pytest.approx(
        fl60_parameters(actuator).actuator.piston_per_wheel_m_rad, rel=1e-12)


def test_a_lost_speed_or_pressure_keeps_the_driver_steering(
    handwheel_parameters: HandwheelFeedbackParameters, limits: SteeringLimits
) -> None:
    """The speed only schedules the ratio and the pressures only give road feel: without them the setpoint
    still follows the handwheel, at the last filtered speed's ratio (the highway ratio if none came)."""
    feedback = HandwheelFeedback(handwheel_parameters, limits)
    good = HandwheelInputs(0.0, 0.0, 0.0, 2.0, 0.0, 1e6, 2e6, 0.0)
    for _ in range(2000):
        before = feedback.update(good, DT_S)
    assert not before.speed_missing
    turned = replace(good, handwheel_angle_rad=0.5, vehicle_speed_m_s=math.nan, pressure_b_pa=math.nan)
    for _ in range(2000):
        out = feedback.update(turned, DT_S)
    assert out.inputs_valid and out.speed_missing and out.fault is InputFault.NONE
    assert out.steering_ratio == pytest.approx(before.steering_ratio)
    assert out.road_wheel_angle_rad == pytest.approx(0.5 / before.steering_ratio, rel=1e-6)
    assert math.isfinite(out.feel_torque_nm)
    never = HandwheelFeedback(handwheel_parameters, limits).update(
        replace(turned, handwheel_angle_rad=0.0), DT_S)
    assert never.inputs_valid and never.steering_ratio == handwheel_parameters.steering_ratio_highway
