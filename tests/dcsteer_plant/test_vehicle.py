"""Vehicle: eq. 6.7 in the linear regime; no NaN from standstill to 35 m/s; the rear axle servo."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from dcsteer_plant.truck_parameters import TruckParameters, load_truck_parameters
from dcsteer_plant.vehicle import RearAxle, Vehicle, steer_per_curvature_m, yaw_rate_transfer

CONFIG = Path(__file__).resolve().parents[2] / "ros2_ws/src/dcsteer_plant/config"
DT_S = 1e-3
SMALL_ANGLE_RAD = 1e-3


@pytest.fixture(scope="module")
def params() -> TruckParameters:
    return load_truck_parameters(CONFIG / "fl60_truck.yaml", CONFIG / "actuator_linear.yaml")


def inputs(axle: str, angle: float) -> tuple[float, float]:
    return (angle, 0.0) if axle == "front" else (0.0, angle)


@pytest.mark.parametrize("axle", ["front", "rear"])
@pytest.mark.parametrize("speed_m_s", [10.0, 25.0])
def test_steady_state_yaw_rate_matches_eq_6_7(params: TruckParameters, axle: str, speed_m_s: float) -> None:
    vehicle = Vehicle(params.vehicle)
    for _ in range(round(15.0 / DT_S)):
        vehicle.step(DT_S, *inputs(axle, SMALL_ANGLE_RAD), 0.0, speed_m_s)
    expected = yaw_rate_transfer(params.vehicle, speed_m_s, 0j, axle).real * SMALL_ANGLE_RAD
    assert vehicle.yaw_rate_rad_s == pytest.approx(expected, rel=0.01)


def simulated_yaw_response(params: TruckParameters, axle: str, speed_m_s: float, frequency_hz: float) -> complex:
    vehicle = Vehicle(params.vehicle)
    omega = 2.0 * math.pi * frequency_hz
    settle = 8.0
    duration = settle + max(3.0 / frequency_hz, 3.0)
    times, rates = [], []
    for k in range(round(duration / DT_S)):
        angle = SMALL_ANGLE_RAD * math.sin(omega * (k + 0.5) * DT_S)
        vehicle.step(DT_S, *inputs(axle, angle), 0.0, speed_m_s)
        t = (k + 1) * DT_S
        if t > settle:
            times.append(t)
            rates.append(vehicle.yaw_rate_rad_s)
    t_arr = np.array(times)
    basis = np.column_stack((np.sin(omega * t_arr), np.cos(omega * t_arr), np.ones_like(t_arr)))
    (a_sin, a_cos, _), *_ = np.linalg.lstsq(basis, np.array(rates), rcond=None)
    return complex(a_sin, a_cos) / SMALL_ANGLE_RAD


@pytest.mark.parametrize("axle", ["front", "rear"])
@pytest.mark.parametrize("speed_m_s", [10.0, 25.0])
@pytest.mark.parametrize("frequency_hz", [0.2, 0.5, 1.0, 2.0])
def test_frequency_response_matches_eq_6_7(
    params: TruckParameters, axle: str, speed_m_s: float, frequency_hz: float
) -> None:
    measured = simulated_yaw_response(params, axle, speed_m_s, frequency_hz)
    expected = yaw_rate_transfer(params.vehicle, speed_m_s, 2j * math.pi * frequency_hz, axle)
    assert abs(measured) == pytest.approx(abs(expected), rel=0.02)
    assert abs(math.degrees(np.angle(measured / expected))) < 2.0


def test_no_nan_from_standstill_to_35_m_s_with_inputs_at_the_stops(params: TruckParameters) -> None:
    for speed in np.linspace(0.0, 35.0, 15):
        vehicle = Vehicle(params.vehicle)
        for k in range(3000):
            sign = 1.0 if (k // 700) % 2 == 0 else -1.0
            vehicle.step(DT_S, sign * 0.8, -sign * params.rear_axle.angle_max_rad, sign * 1e4, float(speed))
            values = (
                vehicle.lateral_velocity_m_s,
                vehicle.yaw_rate_rad_s,
                vehicle.x_m,
                vehicle.y_m,
                vehicle.heading_rad,
            )
            assert all(math.isfinite(v) for v in values), f"{speed} m/s, step {k}: {values}"
        # The tires saturate: the side force never exceeds mu F_z.
        assert abs(vehicle.front_force_n) <= vehicle.force_limits_n[0] * (1.0 + 1e-12)


def test_standstill_truck_does_not_move_sideways(params: TruckParameters) -> None:
    vehicle = Vehicle(params.vehicle)
    for _ in range(2000):
        vehicle.step(DT_S, 0.6, 0.1, 0.0, 0.0)
    assert vehicle.lateral_velocity_m_s == 0.0 and vehicle.yaw_rate_rad_s == 0.0
    assert vehicle.x_m == 0.0 and vehicle.y_m == 0.0


def test_tire_saturates_at_large_slip(params: TruckParameters) -> None:
    linear = Vehicle(params.vehicle)
    large = Vehicle(params.vehicle)
    for _ in range(5000):
        linear.step(DT_S, 0.002, 0.0, 0.0, 20.0)
        large.step(DT_S, 0.4, 0.0, 0.0, 20.0)
    # 200 times the steer angle gives far less than 200 times the yaw rate.
    assert large.yaw_rate_rad_s < 0.5 * 200.0 * linear.yaw_rate_rad_s
    assert large.lateral_acceleration_m_s2 <= params.vehicle.road_friction_coefficient * 9.81


def test_rear_axle_servo_is_rate_limited_and_returns_straight_when_inactive(params: TruckParameters) -> None:
    rear = RearAxle(params.rear_axle)
    previous = 0.0
    for _ in range(2000):
        rear.step(DT_S, 0.14, True, True)
        assert abs(rear.angle_rad - previous) <= params.rear_axle.rate_max_rad_s * DT_S * (1.0 + 1e-9)
        previous = rear.angle_rad
    assert rear.angle_rad == pytest.approx(0.14, abs=1e-6)
    rear.step(DT_S, 0.14, True, False)
    assert rear.angle_rad == previous
    for _ in range(2000):
        rear.step(DT_S, 0.14, False, True)
    assert abs(rear.angle_rad) < 1e-6


def test_steer_per_curvature_is_the_wheelbase_at_a_crawl_and_grows_with_understeer(params: TruckParameters) -> None:
    """Two axles (no drive-axle stiffness): L = x_1 - x_3 at a crawl; the FL60 understeers (K_us > 0)."""
    two_axles = replace(params.vehicle, drive_cornering_stiffness_n_rad=1e-6)
    wheelbase = two_axles.front_axle_x_m - two_axles.rear_axle_x_m
    assert steer_per_curvature_m(two_axles, 0.0) == pytest.approx(wheelbase, rel=1e-4)
    crawl, highway = steer_per_curvature_m(params.vehicle, 0.0), steer_per_curvature_m(params.vehicle, 20.0)
    assert highway > crawl > 0.0
    # Steered with it, the simulated truck settles on the curve: yaw rate v * kappa (linear regime, 1 km radius).
    curvature = 1.0 / 1000.0
    vehicle = Vehicle(params.vehicle)
    for _ in range(round(15.0 / DT_S)):
        vehicle.step(DT_S, highway * curvature, 0.0, 0.0, 20.0)
    assert vehicle.yaw_rate_rad_s == pytest.approx(20.0 * curvature, rel=0.01)
