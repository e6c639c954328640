"""The contact patches' brush model (dcsteer_plant.load): sums, the continuous closed form, Masing hysteresis."""

from __future__ import annotations

from dataclasses import replace

import pytest

from dcsteer_plant.load import KingpinLoad, patch_rings
from dcsteer_plant.truck_parameters import fl60_parameters

STIFFNESS_NM_RAD = 2.0e5
LIMIT_NM = 4.1e3


def _virgin_moment_nm(rings: int, twist_rad: float) -> float:
    """The rings' moment when twisted from rest by ``twist_rad`` in one direction."""
    stiffness, slide = patch_rings(rings, STIFFNESS_NM_RAD, LIMIT_NM)
    return sum(k * min(twist_rad, s) for k, s in zip(stiffness, slide, strict=True))


@pytest.mark.parametrize("rings", [1, 3, 16, 64])
def test_the_rings_sum_to_the_patch_stiffness_and_limit_moment(rings: int) -> None:
    stiffness, slide = patch_rings(rings, STIFFNESS_NM_RAD, LIMIT_NM)
    assert sum(stiffness) == pytest.approx(STIFFNESS_NM_RAD, rel=1e-12)
    assert sum(k * s for k, s in zip(stiffness, slide, strict=True)) == pytest.approx(LIMIT_NM, rel=1e-12)
    assert slide == sorted(slide, reverse=True)  # the outer rings slide first


def test_sixteen_rings_are_within_half_a_percent_of_the_continuous_patch() -> None:
    """Brush model of pure spin: k theta up to theta_s = 3/4 M_max / k, then M_max (1 - (theta_s / theta)^3 / 4)."""
    theta_s = 0.75 * LIMIT_NM / STIFFNESS_NM_RAD
    for i in range(1, 400):
        theta = i * 1e-4
        closed = STIFFNESS_NM_RAD * theta if theta < theta_s else LIMIT_NM * (1.0 - (theta_s / theta) ** 3 / 4.0)
        assert _virgin_moment_nm(16, theta) == pytest.approx(closed, abs=0.005 * LIMIT_NM), theta
    assert _virgin_moment_nm(1, 1.0) == pytest.approx(LIMIT_NM)  # one ring: the hard slide limit


def _load(rings: int) -> KingpinLoad:
    params = fl60_parameters("linear")
    geometry = replace(params.steering_geometry, scrub_patch_rings=rings)
    return KingpinLoad(geometry, params.vehicle.front_axle_load_n, params.vehicle.mass_kg)


def test_a_reversal_unloads_by_twice_the_virgin_curve_at_half_the_swing() -> None:
    """Masing's rule, exact for rings that slide independently (an Iwan model): the lock-to-lock hysteresis."""
    load = _load(16)
    for _ in range(100):
        load.update_twist(1e-2, 0.0, 1e-3)  # 1 rad: every ring slides, the innermost too
    at_lock = load.scrub_moment_nm
    limit_nm = sum(k * s for k, s in zip(load.ring_stiffness_nm_rad, load.ring_slide_rad, strict=True))
    assert at_lock == pytest.approx(-limit_nm)  # the moment opposes the twist
    for swing_steps in (5, 20, 60):
        reversed_load = _load(16)
        reversed_load.ring_twist_rad = list(load.ring_twist_rad)
        for _ in range(swing_steps):
            reversed_load.update_twist(-1e-3, 0.0, 1e-3)
        swing = swing_steps * 1e-3
        stiffness, slide = reversed_load.ring_stiffness_nm_rad, reversed_load.ring_slide_rad
        virgin_half = sum(k * min(swing / 2, s) for k, s in zip(stiffness, slide, strict=True))
        assert reversed_load.scrub_moment_nm - at_lock == pytest.approx(2 * virgin_half, rel=1e-9), swing


def test_rolling_relaxes_every_ring_and_standstill_keeps_the_twist() -> None:
    load = _load(16)
    load.update_twist(0.005, 0.0, 1e-3)
    twisted = load.scrub_moment_nm
    load.update_twist(0.0, 0.0, 1.0)
    assert load.scrub_moment_nm == twisted
    load.update_twist(0.0, 10.0, 1.0)  # 10 m of rolling, 20 relaxation lengths
    assert abs(load.scrub_moment_nm) < 1e-6 * abs(twisted)


def test_bad_ring_parameters_are_refused_by_value() -> None:
    with pytest.raises(ValueError, match=r"count = 0 \(>= 1\)"):
        patch_rings(0, STIFFNESS_NM_RAD, LIMIT_NM)
    with pytest.raises(ValueError, match=r"stiffness = -1.0 N m/rad \(> 0\)"):
        patch_rings(4, -1.0, LIMIT_NM)
