"""Swash-plate controller closed with the valve (4.11) and control cylinder (4.13); charge pump (A.4-A.5)."""

from __future__ import annotations

import math

import pytest

from dcsteer_common.limits import SteeringLimits
from dcsteer_control.guard import InputFault
from dcsteer_control.swash_plate_control import (
    SwashPlateController,
    SwashPlateInputs,
    SwashPlateParameters,
    ValveCylinderModel,
    charge_pump_speed_rpm,
    control_flow_m3_s,
)

DT_S = 0.0005


def closed_loop(parameters: SwashPlateParameters, limits: SteeringLimits, commands: list[float]) -> list[float]:
    controller = SwashPlateController(parameters, limits)
    model = ValveCylinderModel(parameters, beta_initial=0.0)
    betas = []
    for command in commands:
        out = controller.update(SwashPlateInputs(command, model.beta, 0.0), DT_S)
        assert abs(out.valve_voltage_v) <= limits.valve_voltage_max_v
        betas.append(model.step(out.valve_voltage_v, DT_S))
    return betas


def test_step_reaches_beta_with_the_claimed_bandwidth(
    swash_parameters: SwashPlateParameters, limits: SteeringLimits
) -> None:
    """A beta step reaches 63 % in about 1/omega_b, without overshoot beyond 10 %, and without a dead zone."""
    for step in (0.02, 0.1):
        betas = closed_loop(swash_parameters, limits, [step] * 400)
        t63_s = DT_S * next(k for k, b in enumerate(betas) if b >= 0.632 * step)
        # up to 1.5: the larger step also waits for the charge-flow rate limit of the reference
        assert 0.8 <= t63_s * swash_parameters.bandwidth_rad_s <= 1.5, f"t63 = {t63_s * 1e3:.1f} ms"
        assert max(betas) < 1.1 * step
        # P alone would stop deadband_v / K_p = 0.013 short; the deadband inverse and integrator do not
        assert abs(betas[-1] - step) < 0.02 * step


def test_gain_at_the_claimed_bandwidth(swash_parameters: SwashPlateParameters, limits: SteeringLimits) -> None:
    """|T(j omega_b)| >= 1/sqrt(2): the -3 dB bandwidth is at least omega_b, with no resonant peak."""
    amplitude = 0.05

    def gain(w: float) -> float:
        n = round(8 * 2 * math.pi / w / DT_S)
        betas = closed_loop(swash_parameters, limits, [amplitude * math.sin(w * k * DT_S) for k in range(n)])
        return max(abs(b) for b in betas[n // 2 :]) / amplitude

    assert 1 / math.sqrt(2) <= gain(swash_parameters.bandwidth_rad_s) <= 1.05
    assert gain(0.3 * swash_parameters.bandwidth_rad_s) <= 1.05
    assert gain(3.0 * swash_parameters.bandwidth_rad_s) < 1 / math.sqrt(2)


def test_large_step_respects_rate_and_stroke(swash_parameters: SwashPlateParameters, limits: SteeringLimits) -> None:
    controller = SwashPlateController(swash_parameters, limits)
    model = ValveCylinderModel(swash_parameters, beta_initial=0.0)
    references = []
    for _ in range(1000):
        out = controller.update(SwashPlateInputs(5.0, model.beta, 0.0), DT_S)
        references.append(out.beta_reference)
        model.step(out.valve_voltage_v, DT_S)
    rates = [(b - a) / DT_S for a, b in zip([0.0, *references], references, strict=False)]
    assert max(rates) <= swash_parameters.beta_rate_max_1_s + 1e-9
    assert max(references) == limits.beta_max
    assert abs(model.beta - limits.beta_max) < 0.01


def test_charge_pump_speed_reproduces_appendix_a(swash_parameters: SwashPlateParameters) -> None:
    flow_l_min = control_flow_m3_s(swash_parameters.control_cylinder, swash_parameters.charge_pump) * 60e3
    assert flow_l_min == pytest.approx(8.21, abs=0.005)
    assert charge_pump_speed_rpm(swash_parameters.control_cylinder, swash_parameters.charge_pump) == pytest.approx(
        4562, abs=1
    )


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_bad_inputs_command_zero_volts(
    swash_parameters: SwashPlateParameters, limits: SteeringLimits, bad: float
) -> None:
    controller = SwashPlateController(swash_parameters, limits)
    assert controller.update(SwashPlateInputs(0.5, 0.0, 0.0), DT_S).valve_voltage_v > 0.0
    for inputs in (SwashPlateInputs(bad, 0.0, 0.0), SwashPlateInputs(0.5, bad, 0.0), SwashPlateInputs(0.5, 0.0, bad)):
        held = controller.update(inputs, DT_S)
        assert held.valve_voltage_v == 0.0 and not held.inputs_valid and held.fault is InputFault.NOT_FINITE
    stale = controller.update(SwashPlateInputs(0.5, 0.0, 1.0), DT_S)
    assert stale.fault is InputFault.STALE and stale.held_count == 4


def test_a_held_output_safe_form_naming_no_field_of_the_output_is_refused_when_stored(
    swash_parameters: SwashPlateParameters, limits: SteeringLimits
) -> None:
    from dcsteer_control.guard import LastSafeOutput

    fallback = SwashPlateController(swash_parameters, limits).update(SwashPlateInputs(0.5, 0.0, 0.0), DT_S)
    last = LastSafeOutput(fallback)
    with pytest.raises(TypeError, match="cannot hold with valve_volts set"):
        last.remember(fallback, valve_volts=0.0)
    with pytest.raises(TypeError, match="cannot hold with fault set"):
        last.remember(fallback, fault=InputFault.NONE)
    last.remember(fallback, valve_voltage_v=0.0)
    held = last.hold(InputFault.STALE)
    assert (held.valve_voltage_v, held.fault, held.held_count, held.inputs_valid) == (0.0, InputFault.STALE, 1, False)
