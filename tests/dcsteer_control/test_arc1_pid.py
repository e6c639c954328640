"""ARC I and the PID baseline track a position step on the ideal plants."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from dcsteer_common.limits import SteeringLimits
from dcsteer_control.steering import SteeringController, SteeringControllerParameters, SteeringInputs
from dcsteer_control.tracking import ActuatorModel, TrackingStep

DT_S = 0.001
PUMP_RPM = 1000.0
STEP_M = 0.002


class ThirdOrderPlant:
    """Eqs. (5.26)-(5.28) with the errata's input gain, true parameters unknown to the controller."""

    def __init__(self, actuator: ActuatorModel, eta_1_1_s: float, eta_2: float, eta_3_m_s3: float) -> None:
        self.actuator = actuator
        self.eta = (eta_1_1_s, eta_2, eta_3_m_s3)
        self.state = [0.0, 0.0, 0.0]

    def derivative(self, state: list[float], beta: float) -> list[float]:
        eta_1, eta_2, eta_3 = self.eta
        a, alpha = self.actuator.piston_area_a_m2, self.actuator.area_ratio
        _, x2, x3 = state
        x3_dot = -eta_1 * x3 + eta_2 * (-(1 + alpha**2) * a**2 * x2 + self.actuator.rate_input_gain(PUMP_RPM) * beta)
        return [x2, x3, x3_dot + eta_3]

    def step(self, beta: float, dt_s: float, substeps: int = 20) -> None:
        h = dt_s / substeps
        for _ in range(substeps):  # classical Runge-Kutta, beta held
            s = self.state
            k1 = self.derivative(s, beta)
            k2 = self.derivative([v + 0.5 * h * d for v, d in zip(s, k1, strict=True)], beta)
            k3 = self.derivative([v + 0.5 * h * d for v, d in zip(s, k2, strict=True)], beta)
            k4 = self.derivative([v + h * d for v, d in zip(s, k3, strict=True)], beta)
            self.state = [v + h / 6 * (a + 2 * b + 2 * c + d) for v, a, b, c, d in zip(s, k1, k2, k3, k4, strict=True)]


def step_response_third_order(controller: SteeringController, plant: ThirdOrderPlant, seconds: float) -> list[float]:
    positions = []
    for _ in range(round(seconds / DT_S)):
        x1, x2, _ = plant.state
        out = controller.update(SteeringInputs(STEP_M, 0.0, x1, x2, PUMP_RPM, 0.0), DT_S)
        assert out.inputs_valid
        plant.step(out.beta_command, DT_S)
        positions.append(plant.state[0])
    return positions


def step_response_first_order(
    controller: SteeringController, gamma: float, eta_1: float, seconds: float
) -> list[float]:
    x, velocity, positions = 0.0, 0.0, []
    for _ in range(round(seconds / DT_S)):
        out = controller.update(SteeringInputs(STEP_M, 0.0, x, velocity, PUMP_RPM, 0.0), DT_S)
        velocity = gamma * out.beta_command + eta_1
        x += DT_S * velocity
        positions.append(x)
    return positions


def assert_tracks_step(positions: list[float], settle_s: float, overshoot_m: float) -> None:
    settled = positions[round(settle_s / DT_S) :]
    assert max(abs(x - STEP_M) for x in settled) < 2e-5, "not settled within 20 um"
    assert max(positions) < STEP_M + overshoot_m
    assert abs(positions[-1] - STEP_M) < 5e-6


@pytest.mark.parametrize("controller_name", ["arc1", "pid"])
def test_step_on_third_order_plant(
    steering_parameters: SteeringControllerParameters, limits: SteeringLimits, controller_name: str
) -> None:
    """The model (5.26)-(5.28) of ARC I with eta_2 at 60 % (bulk modulus -40 %) and a loss eta_3.

    ARC I's position error decays at its k_1 once the rate loops have settled (x_2d = xdot_1d - k_1 z_1):
    the tuned k_1 (tune_arc1) is slow, so it gets 1.5 s plus the ln(2 mm / 20 um) / k_1 to settle."""
    parameters = replace(steering_parameters, controller=controller_name)
    plant = ThirdOrderPlant(parameters.actuator, 75.0, 0.6 * 6.1e8, -200.0)
    settle_s = 1.5 + (math.log(STEP_M / 2e-5) / parameters.arc1.gain_k1_1_s if controller_name == "arc1" else 0.0)
    positions = step_response_third_order(SteeringController(parameters, limits), plant, settle_s + 1.5)
    assert_tracks_step(positions, settle_s=settle_s, overshoot_m=0.3 * STEP_M)


@pytest.mark.parametrize("controller_name", ["arc2", "pid"])
def test_step_on_first_order_plant(
    steering_parameters: SteeringControllerParameters, limits: SteeringLimits, controller_name: str
) -> None:
    parameters = replace(steering_parameters, controller=controller_name)
    gamma = parameters.actuator.gamma_m_s(PUMP_RPM)
    positions = step_response_first_order(SteeringController(parameters, limits), gamma, -0.006, 3.0)
    assert_tracks_step(positions, settle_s=1.5, overshoot_m=0.3 * STEP_M)


def test_arc1_reports_its_three_estimates(
    steering_parameters: SteeringControllerParameters, limits: SteeringLimits
) -> None:
    controller = SteeringController(replace(steering_parameters, controller="arc1"), limits)
    out = controller.update(SteeringInputs(STEP_M, 0.0, 0.0, 0.0, PUMP_RPM, 0.0), DT_S)
    assert set(out.parameter_estimates) == {"eta_1_1_s", "eta_2_1_m4s2", "eta_3_m_s3"}


def test_arc1_keeps_the_noise_of_a_differentiated_position_out_of_its_flow_term(
        steering_parameters: SteeringControllerParameters, limits: SteeringLimits) -> None:
    """At rest, a position reading that flickers at random by one 20 um step, and its 1 kHz difference quotient
    as the velocity (what the ECU computes: eq. 5.37's x_2 has no sensor of its own). The flow term x_2 / gamma
    would pass that velocity into beta whole (0.36 a quantum at 1000 rev/min); through the derivative
    filter, the feedforward keeps well under half of it."""
    import random

    from dcsteer_control.arc1 import Arc1Controller

    actuator = steering_parameters.actuator
    # Adaptation off, the estimates at their initial values: the feedforward's noise is the filters' alone.
    still = replace(steering_parameters.arc1, adaptation_rate_eta_1_s3_m2=0.0, adaptation_rate_eta_2_1_m10=0.0,
                    adaptation_rate_eta_3_1_s2=0.0)
    law = Arc1Controller(still, actuator, limits)
    flicker = random.Random(7)
    quantum_m, position, feedforward, velocities = 20e-6, 0.0, [], []
    for _ in range(2000):
        last, position = position, quantum_m * flicker.choice((-1, 0, 1))
        velocity = (position - last) / DT_S
        step = TrackingStep(position_desired_m=0.0, velocity_desired_m_s=0.0, position_measured_m=position,
                            velocity_measured_m_s=velocity, pump_speed_rpm=PUMP_RPM)
        feedforward.append(law.update(step, DT_S).beta_feedforward)
        velocities.append(velocity)
    gamma = actuator.gamma_m_s(PUMP_RPM)
    raw_rms = math.sqrt(sum(v * v for v in velocities[500:]) / 1500) / gamma
    assert raw_rms > 0.3
    assert math.sqrt(sum(b * b for b in feedforward[500:]) / 1500) < 0.5 * raw_rms
