"""The supervisor's vehicle model against eq. 6.7, the rear filter (6.16) against (6.14), closed forms."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.linalg import expm

from dcsteer_failsafe.rear_steer import (
    CasteredRearSteerFeedforward,
    DesiredYawRate,
    LinearVehicleModel,
    RearSteerFeedforward,
    rate_limited,
    trapezoidal_step,
)
from dcsteer_failsafe.supervisor import SupervisorParameters
from dcsteer_plant.truck_parameters import fl60_parameters
from dcsteer_plant.vehicle import yaw_rate_transfer

FREQUENCIES_RAD_S = np.geomspace(0.1, 30.0, 25)


@pytest.fixture(scope="module")
def model(supervisor_parameters: SupervisorParameters) -> LinearVehicleModel:
    return supervisor_parameters.vehicle


def _yaw_response(model: LinearVehicleModel, speed_m_s: float, s: complex, input_index: int) -> complex:
    a, b = model.state_space(speed_m_s)
    return complex(np.linalg.solve(s * np.eye(2) - a, b[:, input_index])[1])


def test_config_model_is_the_nominal_truck(model: LinearVehicleModel) -> None:
    truck = fl60_parameters("single_rack").vehicle
    for name in ("mass_kg", "yaw_inertia_kg_m2", "front_axle_x_m", "drive_axle_x_m", "rear_axle_x_m",
                 "front_cornering_stiffness_n_rad", "drive_cornering_stiffness_n_rad",
                 "rear_cornering_stiffness_n_rad"):
        assert getattr(model, name) == getattr(truck, name), name


@pytest.mark.parametrize("speed_m_s", [10.0, 25.0])
@pytest.mark.parametrize(("axle", "index"), [("front", 0), ("rear", 1)])
def test_state_space_equals_eq_6_7(model: LinearVehicleModel, speed_m_s: float, axle: str, index: int) -> None:
    truck = fl60_parameters("single_rack").vehicle
    for w in FREQUENCIES_RAD_S:
        expected = yaw_rate_transfer(truck, speed_m_s, 1j * w, axle)
        assert _yaw_response(model, speed_m_s, 1j * w, index) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("speed_m_s", [5.0, 20.0, 30.0])
def test_rear_filter_times_rear_response_is_front_response(model: LinearVehicleModel, speed_m_s: float) -> None:
    """(6.14): r/delta_3 x delta_3/delta_c = r/delta_1, at every frequency."""
    gain, zero, pole = model.rear_filter(speed_m_s)
    for w in FREQUENCIES_RAD_S:
        s = 1j * w
        filtered = gain * (s + zero) / (s + pole) * _yaw_response(model, speed_m_s, s, 1)
        assert filtered == pytest.approx(_yaw_response(model, speed_m_s, s, 0), rel=1e-12)
    assert gain < 0.0 < pole, "the rear steers against the driver, through a stable filter (figure 6.5)"


def test_feedforward_step_response_is_exact(model: LinearVehicleModel) -> None:
    """Step of delta_c: delta_3(t_k) = K delta_c (1 + (a - b)/b (1 - exp(-b t_k))) at every sample."""
    speed, dt, command = 20.0, 0.01, 0.02
    gain, zero, pole = model.rear_filter(speed)
    ff = RearSteerFeedforward(model)
    for k in range(300):
        expected = gain * command * (1.0 + (zero - pole) / pole * (1.0 - math.exp(-pole * k * dt)))
        assert ff.update(command, speed, dt) == pytest.approx(expected, rel=1e-12, abs=1e-15)


def test_trapezoidal_step_is_second_order_and_keeps_the_steady_state(model: LinearVehicleModel) -> None:
    a, b = model.state_space(20.0)
    column = b[:, 0]
    exact = expm(a * 1.0)
    errors = []
    for h in (0.02, 0.01):
        state = (1.0, 0.5)
        for _ in range(round(1.0 / h)):
            state = trapezoidal_step(a, column, state, 0.0, h)
        errors.append(np.max(np.abs(np.array(state) - exact @ np.array([1.0, 0.5]))))
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.05)
    state = (0.0, 0.0)
    for _ in range(5000):
        state = trapezoidal_step(a, column, state, 0.01, 0.01)
    assert np.array(state) == pytest.approx(-np.linalg.solve(a, column) * 0.01, rel=1e-9)


def _yaw_against_front_steered(
    model: LinearVehicleModel, speed: float, steps: int, command: Callable[[float], float],
    front: Callable[[float], float],
) -> tuple[float, float]:
    """The linear truck with ``front(t)`` at the front and (6.16) of ``command - front`` at the rear, 1 ms steps:
    the largest difference of its yaw rate from the front-steered one (6.12), and that one's peak."""
    dt = 0.001
    desired, ff = DesiredYawRate(model), RearSteerFeedforward(model)
    a, b = model.state_space(speed)
    truck = (0.0, 0.0)
    worst, peak = 0.0, 0.0
    for k in range(steps):
        t = k * dt
        wanted = desired.update(command(t), speed, dt)  # both yaw rates at step k, before it is advanced
        worst, peak = max(worst, abs(truck[1] - wanted)), max(peak, abs(wanted))
        rear = ff.update(command(t) - front(t), speed, dt)
        # Both wheel angles held over the step: the truck's response to each, added.
        front_part = trapezoidal_step(a, b[:, 0], (0.0, 0.0), front(t), dt)
        rest = trapezoidal_step(a, b[:, 1], truck, rear, dt)
        truck = (rest[0] + front_part[0], rest[1] + front_part[1])
    return worst, peak


def test_rear_steer_reproduces_the_front_steered_yaw_rate(model: LinearVehicleModel) -> None:
    """The linear truck steered only at the rear by (6.16) yaws as the front-steered one (6.12), 0.5 Hz sine."""
    worst, peak = _yaw_against_front_steered(
        model, 20.0, 6000, lambda t: 0.02 * math.sin(2.0 * math.pi * 0.5 * t), lambda t: 0.0)
    assert peak > 0.02
    assert worst < 0.01 * peak


def test_the_rear_filling_in_for_any_front_angle_gives_the_front_steered_yaw_rate(model: LinearVehicleModel) -> None:
    """Superposition in (6.7): a front wandering by itself plus the rear on (6.16) of the shortfall."""
    worst, peak = _yaw_against_front_steered(
        model, 15.0, 8000, lambda t: 0.03 * math.sin(2.0 * math.pi * 0.4 * t),
        lambda t: 0.01 * math.copysign(1.0, math.sin(2.0 * math.pi * 0.9 * t)) + 0.008 * math.sin(7.0 * t))
    assert peak > 0.02
    assert worst < 0.01 * peak


SPEEDS_M_S = [5.0, 10.0, 15.0, 20.0, 25.0, 30.0]


def _castered_closed_form(model: LinearVehicleModel, speed_m_s: float, *, printed: bool = False
                          ) -> tuple[np.ndarray, np.ndarray]:
    """(6.24) as numerator and denominator polynomials in s; ``printed``: with the seed's misprints (C_a in the
    castered constant term, 6.19's C'_b = C_2 + x_3 C_3), else as the errata correct them."""
    m, i, v = model.mass_kg, model.yaw_inertia_kg_m2, speed_m_s
    x1, x2, x3 = model.front_axle_x_m, model.drive_axle_x_m, model.rear_axle_x_m
    c1, c2, c3 = (model.front_cornering_stiffness_n_rad, model.drive_cornering_stiffness_n_rad,
                  model.rear_cornering_stiffness_n_rad)
    ca, cb, cc = model.stiffness_sums
    ca_, cb_, cc_ = c2 + c3, (c2 if printed else x2 * c2) + x3 * c3, x2**2 * c2 + x3**2 * c3
    castered = [m * v**2 * i, v * (m * cc_ + i * ca_), (ca if printed else ca_) * cc_ - cb_**2 - cb_ * m * v**2]
    front = [m * v**2 * i, v * (m * cc + i * ca), ca * cc - cb**2 - cb * m * v**2]
    numerator = np.polymul(castered, [c1 * x1 * m * v, c1 * x1 * (ca - cb / x1)])
    denominator = np.polymul(front, [c3 * x3 * m * v, c3 * x3 * (ca_ - cb_ / x3)])
    return numerator, denominator


def _filter_response(model: LinearVehicleModel, speed_m_s: float, s: complex) -> complex:
    a, b, c, d = model.castered_filter(speed_m_s)
    return complex(c @ np.linalg.solve(s * np.eye(3) - a, b) + d)


@pytest.mark.parametrize("speed_m_s", SPEEDS_M_S)
def test_castered_filter_is_eq_6_24_as_the_errata_correct_it(model: LinearVehicleModel, speed_m_s: float) -> None:
    """Steady gain, poles and the whole frequency response against the closed form (6.24)."""
    numerator, denominator = _castered_closed_form(model, speed_m_s)
    a, _, _, _ = model.castered_filter(speed_m_s)
    assert _filter_response(model, speed_m_s, 0.0) == pytest.approx(numerator[-1] / denominator[-1], rel=1e-9)
    assert sorted(np.linalg.eigvals(a), key=lambda z: (z.real, z.imag)) == pytest.approx(
        sorted(np.roots(denominator), key=lambda z: (z.real, z.imag)), rel=1e-9)
    assert all(np.linalg.eigvals(a).real < 0.0)
    for w in FREQUENCIES_RAD_S:
        closed = np.polyval(numerator, 1j * w) / np.polyval(denominator, 1j * w)
        assert _filter_response(model, speed_m_s, 1j * w) == pytest.approx(closed, rel=1e-9), w


def test_the_printed_6_24_is_off_and_the_locked_front_filter_is_no_castered_one(model: LinearVehicleModel) -> None:
    """The seed's printed (6.19) and constant term change the steady gain by tens of percent; (6.16) on a castered
    front asks for a rear angle several times off at low speed (the reason 6.24 exists)."""
    for speed in (10.0, 25.0):
        numerator, denominator = _castered_closed_form(model, speed, printed=True)
        printed_gain = numerator[-1] / denominator[-1]
        assert abs(printed_gain / _filter_response(model, speed, 0.0) - 1.0) > 0.1
    gain, zero, pole = model.rear_filter(5.0)
    assert abs(gain * zero / pole / _filter_response(model, 5.0, 0.0)) > 1.5


def test_castered_truck_steered_by_6_24_yaws_as_the_front_steered_one(model: LinearVehicleModel) -> None:
    """Figure 6.6: the linear truck with C_1 = 0, steered only at the rear by (6.24), follows (6.12)."""
    castered = dataclasses.replace(model, front_cornering_stiffness_n_rad=0.0)
    dt, speed = 0.001, 20.0
    desired, feedforward = DesiredYawRate(model), CasteredRearSteerFeedforward(model)
    a, b = castered.state_space(speed)
    truck = (0.0, 0.0)
    worst, peak = 0.0, 0.0
    for k in range(8000):
        command = 0.02 * math.sin(2.0 * math.pi * 0.4 * k * dt) + (0.01 if k * dt > 3.0 else 0.0)
        wanted = desired.update(command, speed, dt)
        worst, peak = max(worst, abs(truck[1] - wanted)), max(peak, abs(wanted))
        truck = trapezoidal_step(a, b[:, 1], truck, feedforward.update(command, speed, dt), dt)
    assert peak > 0.02
    assert worst < 0.01 * peak


def test_a_geometry_with_an_unstable_rear_filter_is_refused(model: LinearVehicleModel) -> None:
    """A steered axle ahead of a heavy drive axle (a pusher): the pole of (6.16) would not be stable."""
    with pytest.raises(ValueError, match=r"C_a - C_b/x_3 = .* must be > 0 for a stable rear filter"):
        dataclasses.replace(model, rear_axle_x_m=-0.3, drive_axle_x_m=-3.0, drive_cornering_stiffness_n_rad=2e6)


@given(
    st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(0.0, 2.0), st.floats(1e-4, 0.1),
)
def test_rate_limit_never_moves_faster_and_reaches_a_near_target(
    target: float, previous: float, rate: float, dt: float
) -> None:
    value, cut = rate_limited(target, previous, rate, dt)
    assert abs(value - previous) <= rate * dt * (1 + 1e-12) + 1e-15
    assert cut == (abs(target - previous) > rate * dt)
    if not cut:
        assert value == target
