"""ARC II on the ideal first-order plant (5.60): Theorem 2, saturation, bad inputs."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from dcsteer_common.limits import SteeringLimits
from dcsteer_control.guard import InputFault
from dcsteer_control.steering import SteeringController, SteeringControllerParameters, SteeringInputs

DT_S = 0.001
PUMP_RPM = 1000.0


def run_first_order_plant(
    controller: SteeringController,
    gamma_m_s: float,
    eta_1_m_s: float,
    desired: list[tuple[float, float]],
    x0_m: float,
) -> list[tuple[float, float, float]]:
    """x' = gamma beta + eta_1 with beta held over each step (exact); returns (x, z_1, eta_1 estimate)."""
    x, velocity = x0_m, 0.0
    history = []
    for position_d, velocity_d in desired:
        out = controller.update(SteeringInputs(position_d, velocity_d, x, velocity, PUMP_RPM, 0.0), DT_S)
        assert out.inputs_valid
        history.append((x, out.tracking_error_m, out.parameter_estimates["eta_1_m_s"]))
        velocity = gamma_m_s * out.beta_command + eta_1_m_s
        x += DT_S * velocity
    return history


def sinusoid(amplitude_m: float, frequency_hz: float, duration_s: float) -> list[tuple[float, float]]:
    w = 2.0 * math.pi * frequency_hz
    n = round(duration_s / DT_S)
    return [(amplitude_m * math.sin(w * k * DT_S), amplitude_m * w * math.cos(w * k * DT_S)) for k in range(n)]


def test_error_bound_5_77_holds_and_error_converges(
    steering_parameters: SteeringControllerParameters, limits: SteeringLimits
) -> None:
    p = steering_parameters.arc2
    actuator = steering_parameters.actuator
    gamma = actuator.gamma_m_s(PUMP_RPM)
    eta_1 = 0.008  # constant, unknown to the controller (initial estimate 0), d~ = 0
    controller = SteeringController(steering_parameters, limits)
    z0 = 0.0005
    history = run_first_order_plant(controller, gamma, eta_1, sinusoid(0.005, 0.5, 6.0), x0_m=z0)
    k1, eps = p.gain_k1_1_s, p.epsilon_1_m2_s
    for k, (_, z, _) in enumerate(history):
        t = k * DT_S
        bound = math.exp(-2.0 * k1 * t) * z0**2 + eps / k1 * (1.0 - math.exp(-2.0 * k1 * t))
        assert z * z <= bound, f"(5.77) violated at t = {t:.3f} s: z^2 = {z * z:.3e} > {bound:.3e}"
    # Theorem 2 B: with d~ = 0 the error goes to zero and eta_1 is learnt.
    last_second = history[-1000:]
    assert max(abs(z) for _, z, _ in last_second) < 2e-6
    assert abs(history[-1][2] - eta_1) < 1e-4
    # and the error was not small to begin with, so convergence is not trivial
    assert max(abs(z) for _, z, _ in history[:500]) > 50 * max(abs(z) for _, z, _ in last_second)


def test_saturation_freezes_adaptation_and_recovers_without_overshoot(
    steering_parameters: SteeringControllerParameters, limits: SteeringLimits
) -> None:
    actuator = steering_parameters.actuator
    gamma = actuator.gamma_m_s(PUMP_RPM)
    eta_1 = -0.006
    controller = SteeringController(steering_parameters, limits)
    target = 0.030  # 30 mm step, ~0.6 s at full pump flow
    x = 0.0
    outputs = []
    positions = []
    for _ in range(4000):
        out = controller.update(SteeringInputs(target, 0.0, x, 0.0, PUMP_RPM, 0.0), DT_S)
        outputs.append(out)
        positions.append(x)
        x += DT_S * (gamma * out.beta_command + eta_1)
    saturated = [o for o in outputs if o.saturated]
    assert len(saturated) > 300, "the step must saturate beta for a while"
    assert all(abs(o.beta_command) == limits.beta_max for o in saturated)
    assert all(abs(o.beta_command) <= limits.beta_max for o in outputs)
    # frozen while saturated: the estimate did not move during the saturated run
    estimates_while_saturated = {o.parameter_estimates["eta_1_m_s"] for o in saturated[1:]}
    assert len(estimates_while_saturated) == 1
    assert max(positions) <= target + 5e-5, f"overshoot {1e3 * (max(positions) - target):.3f} mm"
    assert abs(positions[-1] - target) < 1e-5


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_inputs_hold_the_piston_with_zero_flow(
    steering_parameters: SteeringControllerParameters, limits: SteeringLimits, bad: float
) -> None:
    """A held step commands beta 0 (the cylinder integrates the flow: a held beta would stroke it to its stop)
    and keeps the last good step's other figures."""
    controller = SteeringController(steering_parameters, limits)
    good = SteeringInputs(0.001, 0.0, 0.0, 0.0, PUMP_RPM, 0.0)
    first = controller.update(replace(good, position_measured_m=bad), DT_S)
    assert (first.beta_command, first.inputs_valid, first.fault) == (0.0, False, InputFault.NOT_FINITE)
    last_good = controller.update(good, DT_S)
    assert last_good.beta_command > 0.0
    for field in (
        "position_desired_m",
        "velocity_desired_m_s",
        "position_measured_m",
        "velocity_measured_m_s",
        "pump_speed_rpm",
        "input_age_s",
        "pressure_difference_pa",
    ):
        held = controller.update(replace(good, **{field: bad}), DT_S)
        assert (held.beta_command, held.beta_feedforward, held.beta_feedback) == (0.0, 0.0, 0.0)
        assert held.position_desired_m == last_good.position_desired_m
        assert held.parameter_estimates == last_good.parameter_estimates
        assert not held.inputs_valid and held.fault is InputFault.NOT_FINITE
    assert held.held_count == 8


def test_a_pressure_reading_beyond_the_bound_keeps_beta_within_the_robust_design(
    steering_parameters: SteeringControllerParameters, limits: SteeringLimits
) -> None:
    """A transducer reading 10x the relief pressure acts as the bound, not as a tenfold leakage."""
    bound = steering_parameters.arc2.pressure_bound_pa
    at_bound = SteeringController(steering_parameters, limits)
    beyond = SteeringController(steering_parameters, limits)
    for _ in range(50):
        a = at_bound.update(SteeringInputs(0.001, 0.0, 0.0, 0.0, PUMP_RPM, 0.0, bound), DT_S)
        b = beyond.update(SteeringInputs(0.001, 0.0, 0.0, 0.0, PUMP_RPM, 0.0, 10.0 * bound), DT_S)
    assert a == b


def test_stale_inputs_and_stopped_pump_are_missing(
    steering_parameters: SteeringControllerParameters, limits: SteeringLimits
) -> None:
    controller = SteeringController(steering_parameters, limits)
    good = SteeringInputs(0.001, 0.0, 0.0, 0.0, PUMP_RPM, 0.0)
    assert controller.update(good, DT_S).beta_command > 0.0
    stale = controller.update(replace(good, input_age_s=2 * limits.input_timeout_s), DT_S)
    assert stale.fault is InputFault.STALE and stale.beta_command == 0.0
    stopped = controller.update(replace(good, pump_speed_rpm=0.0), DT_S)
    assert stopped.fault is InputFault.PUMP_SPEED_LOW and stopped.beta_command == 0.0
    assert controller.update(good, 0.0).fault is InputFault.BAD_TIME_STEP


def test_setpoint_beyond_stroke_is_limited_and_flagged(
    steering_parameters: SteeringControllerParameters, limits: SteeringLimits
) -> None:
    controller = SteeringController(steering_parameters, limits)
    out = controller.update(SteeringInputs(0.2, 0.02, limits.piston_position_max_m, 0.0, PUMP_RPM, 0.0), DT_S)
    assert out.setpoint_limited and out.position_desired_m == limits.piston_position_max_m
    assert out.tracking_error_m == 0.0
    assert out.beta_feedforward == 0.0  # no outward velocity at the stroke limit, eta_1 estimate 0 at start


def test_leakage_regressor_learns_a_pressure_dependent_loss(
    steering_parameters: SteeringControllerParameters, limits: SteeringLimits
) -> None:
    """x' = gamma beta - c (p_B - p_A) with the load flipping: eta_2 converges to c Delta p_ref, z_1 to 0."""
    p = steering_parameters.arc2
    gamma = steering_parameters.actuator.gamma_m_s(PUMP_RPM)
    eta_2_true = 0.6 * p.eta_2_max_m_s  # unknown to the controller (it starts at the nominal estimate)
    controller = SteeringController(steering_parameters, limits)
    x = 0.0
    errors, estimates = [], []
    for position_d, velocity_d in sinusoid(0.005, 0.25, 40.0):
        dp = 1.5e7 * (1.0 if velocity_d >= 0.0 else -1.0)  # the load opposes the motion
        inputs = SteeringInputs(position_d, velocity_d, x, 0.0, PUMP_RPM, 0.0, dp)
        out = controller.update(inputs, DT_S)
        errors.append(out.tracking_error_m)
        estimates.append(out.parameter_estimates["eta_2_m_s"])
        x += DT_S * (gamma * out.beta_command - eta_2_true * dp / p.pressure_reference_pa)
    assert all(p.eta_2_min_m_s <= e <= p.eta_2_max_m_s for e in estimates)
    assert math.isclose(estimates[-1], eta_2_true, rel_tol=0.05)
    assert max(abs(z) for z in errors[-4000:]) < 0.1 * max(abs(z) for z in errors[:4000])
