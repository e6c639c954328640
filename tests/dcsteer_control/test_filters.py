"""The setpoint shaper's braking: it stops at the stroke without ever slowing faster than a_max."""

from __future__ import annotations

import pytest

from dcsteer_control.filters import SetpointShaper

DT_S = 1e-3
A_MAX = 0.22
X_MAX = 0.0355


@pytest.mark.parametrize("request_m", [X_MAX * 1.001, X_MAX * 3.0, 1.0])
@pytest.mark.parametrize("velocity_max_m_s", [0.027, 0.08, 0.0123])
def test_braking_into_the_stroke_keeps_the_acceleration_limit(request_m: float, velocity_max_m_s: float) -> None:
    """From rest at -X_MAX to a request beyond +X_MAX: off-grid cruise speeds used to brake too hard at the end."""
    shaper = SetpointShaper(velocity_max_m_s, A_MAX, X_MAX)
    shaper.start(-X_MAX)
    previous, largest_change = 0.0, 0.0
    for _ in range(20000):
        out = shaper.update(request_m, 0.0, DT_S)
        largest_change = max(largest_change, abs(out.velocity - previous))
        previous = out.velocity
    assert largest_change <= A_MAX * DT_S * (1.0 + 1e-9)
    assert out.position == pytest.approx(X_MAX, abs=1e-12) and out.velocity == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("distance_m", [1e-9, 2.2e-7, 3.3e-7, 1e-5, 0.01, 0.1])
def test_braking_speed_stops_exactly_at_the_distance(distance_m: float) -> None:
    """Speeds that fall by a_max dt a step from the braking speed cover exactly the distance."""
    shaper = SetpointShaper(10.0, A_MAX, X_MAX)
    speed = shaper._braking_speed(distance_m, DT_S)
    covered, remaining = 0.0, speed
    while remaining > 1e-15:
        covered += remaining * DT_S
        remaining = shaper._braking_speed(distance_m - covered, DT_S)
        assert speed - remaining <= A_MAX * DT_S * (1.0 + 1e-9)
        speed = remaining
    assert covered == pytest.approx(distance_m, rel=1e-9)
