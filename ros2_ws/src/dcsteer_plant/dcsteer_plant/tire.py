"""Axle lateral force: linear at small slip (4.23), saturating at the friction limit."""

from __future__ import annotations

import math


def lateral_force_n(cornering_stiffness_n_rad: float, force_limit_n: float, slip_rad: float) -> tuple[float, float]:
    """Side force of an axle and its slope.

    .. math:: F_y = \\mu F_z \\tanh\\left(\\frac{C\\,\\alpha}{\\mu F_z}\\right)

    has slope :math:`C` at :math:`\\alpha = 0` (eq. 4.23) and tends to
    :math:`\\mu F_z` at large slip. Returns ``(F_y, dF_y/dalpha)``.
    """
    ratio = math.tanh(cornering_stiffness_n_rad * slip_rad / force_limit_n)
    return force_limit_n * ratio, cornering_stiffness_n_rad * (1.0 - ratio * ratio)
