"""Appendix A reproduced from the parameter files."""

from __future__ import annotations

from pathlib import Path

import pytest

from dcsteer_plant import sizing
from dcsteer_plant.truck_parameters import load_truck_parameters

CONFIG = Path(__file__).resolve().parents[2] / "ros2_ws/src/dcsteer_plant/config"
L_MIN = 1e-3 / 60.0


@pytest.fixture(scope="module")
def rack():  # type: ignore[no-untyped-def]
    return load_truck_parameters(CONFIG / "fl60_truck.yaml", CONFIG / "actuator_single_rack.yaml")


def test_piston_velocity_at_two_handwheel_turns_per_second(rack) -> None:  # type: ignore[no-untyped-def]
    velocity = sizing.piston_velocity_m_s(rack, sizing.HANDWHEEL_RATE_REV_S)
    assert round(velocity, 3) == 0.027
    assert velocity == pytest.approx(0.02733, rel=1e-3)


def test_required_flow(rack) -> None:  # type: ignore[no-untyped-def]
    assert sizing.required_flow_m3_s(rack, sizing.HANDWHEEL_RATE_REV_S) / L_MIN == pytest.approx(8.79, abs=0.005)


def test_pump_displacement_as_printed_with_0_9(rack) -> None:  # type: ignore[no-untyped-def]
    printed = sizing.pump_displacement_m3_rev(rack, sizing.HANDWHEEL_RATE_REV_S, sizing.PRINTED_PUMP_EFFICIENCY)
    assert printed * 1e6 == pytest.approx(16.27, abs=0.01)
    # The text's 0.98 would give 14.94 cm3/rev; either way the 18 cm3/rev pump is the next size.
    stated = sizing.pump_displacement_m3_rev(rack, sizing.HANDWHEEL_RATE_REV_S, sizing.STATED_PUMP_EFFICIENCY)
    assert stated * 1e6 == pytest.approx(14.94, abs=0.01)
    assert printed < rack.pump.displacement_m3_rev
