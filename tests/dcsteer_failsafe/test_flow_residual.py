"""The flow residual against closed forms: motion the flow explains leaves none, a drift settles at its rate
times the horizon, the sensor's lag and the oil's compression are the model's, the relief widens the threshold."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import pytest

from dcsteer_failsafe.flow_residual import FlowReadings, FlowResidual, FlowResidualParameters
from dcsteer_failsafe.supervisor import SupervisorParameters

DT_S = 0.001
SPEED_RPM = 1200.0
CHARGE_PA = 2.0e6


@pytest.fixture
def flow(supervisor_parameters: SupervisorParameters) -> FlowResidualParameters:
    """The single rack's model, without the position sensor's lag unless a test adds it."""
    return dataclasses.replace(supervisor_parameters.flow, position_settling_s=0.0)


def _ideal_velocity_m_s(p: FlowResidualParameters, beta: float) -> float:
    return beta * p.pump_displacement_m3_rev * SPEED_RPM / 60.0 / p.piston_area_m2


def _readings(position_m: float, beta: float, pressure_a_pa: float = CHARGE_PA,
              pressure_b_pa: float = CHARGE_PA) -> FlowReadings:
    return FlowReadings(position_m, beta, SPEED_RPM, pressure_a_pa, pressure_b_pa, CHARGE_PA)


def _ramp(residual: FlowResidual, beta: float, reading: Callable[[float], float], seconds: float,
          pressures_pa: tuple[float, float] = (CHARGE_PA, CHARGE_PA)) -> list[float]:
    """``reading(t)`` with the plate at ``beta``, chambers A and B at ``pressures_pa``; the residual each step."""
    return [residual.update(_readings(reading(k * DT_S), beta, *pressures_pa), DT_S)
            for k in range(round(seconds / DT_S))]


def test_a_piston_moving_with_the_flow_leaves_no_residual(flow: FlowResidualParameters) -> None:
    velocity = _ideal_velocity_m_s(flow, 0.4)
    residuals = _ramp(FlowResidual(flow), 0.4, lambda t: velocity * t, 3.0)
    assert max(abs(r) for r in residuals) < 1e-12


def test_a_drifting_reading_settles_at_the_drift_times_the_horizon(flow: FlowResidualParameters) -> None:
    """q_k = e^{-dt/T_h} q_{k-1} + e dt settles at e dt / (1 - e^{-dt/T_h}), about e T_h; r follows it."""
    velocity, drift_m_s = _ideal_velocity_m_s(flow, 0.2), 0.0046
    residual = FlowResidual(flow)
    settled = _ramp(residual, 0.2, lambda t: (velocity + drift_m_s) * t, 20.0 * flow.horizon_s)[-1]
    assert settled == pytest.approx(drift_m_s * DT_S / (1.0 - math.exp(-DT_S / flow.horizon_s)), rel=1e-8)
    assert residual.exceeded and settled > residual.threshold_m
    # A stuck reading while the flow moves the piston: the opposite sign, the whole velocity.
    stuck = _ramp(FlowResidual(flow), 0.2, lambda t: 0.0, 20.0 * flow.horizon_s)[-1]
    assert stuck == pytest.approx(-velocity * DT_S / (1.0 - math.exp(-DT_S / flow.horizon_s)), rel=1e-8)


def test_the_position_sensors_lag_is_the_models(flow: FlowResidualParameters) -> None:
    """A ramp read through a first-order lag of time constant tau trails by v tau; when the plate returns to 0
    the reading goes on by v tau (1 - e^{-t/tau}). Ignoring the lag, that would be a residual of v tau; the
    model keeps it within two steps' motion, 2 v dt (its filter is discrete)."""
    tau, velocity = 0.1 / math.log(10.0), _ideal_velocity_m_s(flow, 0.5)

    def residuals(parameters: FlowResidualParameters) -> list[float]:
        residual = FlowResidual(parameters)
        moving = _ramp(residual, 0.5, lambda t: velocity * (t - tau), 1.0)
        stopped = _ramp(residual, 0.0, lambda t: velocity * (1.0 - tau * math.exp(-t / tau)), 1.0)
        return moving + stopped

    assert max(abs(r) for r in residuals(dataclasses.replace(flow, position_settling_s=0.1))) < 2.0 * velocity * DT_S
    assert max(abs(r) for r in residuals(flow)) > 0.5 * velocity * tau


@pytest.mark.parametrize("high_side", ["a", "b"])
def test_oil_the_high_chamber_compresses_is_no_motion(flow: FlowResidualParameters, high_side: str) -> None:
    """A piston held still while the pump strokes into the high chamber: the flow goes into compressing its
    oil, C_H(x) dp/dt = beta V_d n - G (p_B - p_A), and the low side stays at the charge pressure."""
    position_m, rate_pa_s = 0.01, 2.0e8
    sign = 1.0 if high_side == "b" else -1.0
    volume = flow.chamber_volume_m3 + sign * flow.piston_area_m2 * position_m
    residual = FlowResidual(flow)
    pressure, residuals = CHARGE_PA, []
    for _ in range(round(0.05 / DT_S)):
        leak = flow.leakage_m3_s_pa * (pressure - CHARGE_PA)
        beta = sign * (volume * rate_pa_s / flow.bulk_modulus_pa + leak) / (
            flow.pump_displacement_m3_rev * SPEED_RPM / 60.0)
        pressure += rate_pa_s * DT_S
        high, low = pressure, CHARGE_PA
        residuals.append(residual.update(_readings(position_m, beta, *((low, high) if sign > 0 else (high, low))),
                                         DT_S))
    # The leakage is taken at this step's pressure, the compression over the step: a step's worth of leak.
    leak_step_m = flow.leakage_m3_s_pa * rate_pa_s * DT_S * DT_S / flow.piston_area_m2
    assert max(abs(r) for r in residuals) < 100 * leak_step_m + 1e-12
    assert not residual.exceeded


def test_a_piston_at_its_stop_with_the_pump_into_the_relief_leaves_no_residual(
        flow: FlowResidualParameters) -> None:
    """The relief passes G_r (p_B - p_c - Delta p_r): at the pressure where that is the pump's whole flow, a
    stalled piston is the model's; the same piston with the relief shut (the flow gone nowhere) is not."""
    beta, relief = 0.8, flow.relief_conductance_m3_s_pa
    # beta V_d n = G (p_B - p_c) + G_r (p_B - p_c - Delta p_r): the leak takes some, the relief the rest.
    relieving_pa = CHARGE_PA + (beta * flow.pump_displacement_m3_rev * SPEED_RPM / 60.0
                                + relief * flow.relief_above_charge_pa) / (flow.leakage_m3_s_pa + relief)
    residual = FlowResidual(flow)
    stalled = _ramp(residual, beta, lambda t: 0.02, 0.5, (CHARGE_PA, relieving_pa))
    assert max(abs(r) for r in stalled) < 1e-12 and not residual.exceeded
    assert residual.threshold_m > flow.residual_floor_m, "the relief's flow is uncertain by the transducers'"
    shut = FlowResidual(flow)
    _ramp(shut, beta, lambda t: 0.02, 0.5, (CHARGE_PA, CHARGE_PA + 0.5 * flow.relief_above_charge_pa))
    assert shut.exceeded


def test_a_missing_sample_is_bridged_and_a_long_gap_starts_afresh(flow: FlowResidualParameters) -> None:
    """A stroke at full rate through the tilt sensor's lag: one lost sample, its motion judged with the next
    one's, leaves the residual as it was; a gap longer than the horizon restarts it, and while the restarted
    prediction's lag settles nothing is judged, so the stroke under way raises no fault."""
    lagged = dataclasses.replace(flow, position_settling_s=0.1)
    tau, velocity = 0.1 / math.log(10.0), _ideal_velocity_m_s(flow, 1.0)
    steps = round(0.6 / DT_S)
    readings = [_readings(velocity * (k * DT_S - tau), 1.0) for k in range(steps)]

    def run(missing: range) -> list[float]:
        residual, out = FlowResidual(lagged), []
        for k, reading in enumerate(readings):
            out.append(residual.update(_readings(math.nan, 1.0) if k in missing else reading, DT_S))
            assert not residual.exceeded, k
        return out

    whole, bridged = run(range(0)), run(range(300, 301))
    assert max(abs(a - b) for a, b in zip(whole, bridged, strict=True)) < 1e-9
    restarted = run(range(100, 100 + round(1.5 * flow.horizon_s / DT_S)))
    assert restarted[-1] == pytest.approx(whole[-1], abs=1e-6)


def test_a_sample_is_judged_over_its_own_time_not_the_calls(flow: FlowResidualParameters) -> None:
    """In real time a call may come late (it then sees samples 40 ms apart) or twice on the same sample: with
    the stamps, the motion is judged over the samples' time and a repeat changes nothing."""
    velocity = _ideal_velocity_m_s(flow, 0.6)
    residual = FlowResidual(flow)
    for k in range(300):
        t = k * 0.001 if k < 200 else 0.2 + (k - 200) * 0.04  # from the 200th call on, one sample per 40 ms
        reading = dataclasses.replace(_readings(velocity * t, 0.6), stamp_s=t)
        judged = residual.update(reading, 0.001)
        assert residual.update(reading, 0.001) == judged  # the same sample again
    assert abs(residual.residual_m) < 1e-9 and not residual.exceeded
