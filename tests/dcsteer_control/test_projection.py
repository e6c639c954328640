"""The discontinuous projection (5.31-5.34): bounds hold for any input sequence."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from dcsteer_control.projection import project, projected_step

finite = st.floats(min_value=-1e9, max_value=1e9, allow_nan=False)
steps = st.floats(min_value=0.0, max_value=10.0, allow_nan=False)


@st.composite
def bounds_and_start(draw: st.DrawFn) -> tuple[float, float, float]:
    low = draw(st.floats(min_value=-1e3, max_value=1e3))
    high = low + draw(st.floats(min_value=1e-6, max_value=1e3))
    return low, high, draw(st.floats(min_value=low, max_value=high))


@given(bounds_and_start(), st.lists(st.tuples(finite, steps), max_size=200))
def test_estimate_never_leaves_its_bounds(
    bounds: tuple[float, float, float], sequence: list[tuple[float, float]]
) -> None:
    low, high, estimate = bounds
    for rate, dt_s in sequence:
        estimate = projected_step(estimate, rate, dt_s, low, high)
        assert low <= estimate <= high


@given(bounds_and_start(), st.floats(min_value=0.0, max_value=1.0), finite)
def test_projection_property_ii(bounds: tuple[float, float, float], where: float, rate: float) -> None:
    """(5.34): eta~ (Proj(tau) - tau) <= 0 for every true eta inside the bounds."""
    low, high, estimate = bounds
    true_eta = low + where * (high - low)
    assert (estimate - true_eta) * (project(estimate, rate, low, high) - rate) <= 0.0


def test_projection_stops_only_outward_motion() -> None:
    assert project(1.0, 5.0, -1.0, 1.0) == 0.0
    assert project(1.0, -5.0, -1.0, 1.0) == -5.0
    assert project(-1.0, -5.0, -1.0, 1.0) == 0.0
    assert project(0.0, 5.0, -1.0, 1.0) == 5.0
