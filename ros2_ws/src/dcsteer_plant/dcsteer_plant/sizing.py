"""Appendix A: the sizing of the steering pump (A.1-A.3), recomputed from the plant's parameters.

The swash-plate control flow and the charge pump speed (A.4, A.5) are the
swash-plate controller's to compute (dcsteer_control.swash_plate_control), which
commands the charge pump.

The dissertation states eta_vol = 0.98 for the DC pump but divides by 0.9
(16.27 cm^3/rev); :func:`pump_displacement_m3_rev` takes the efficiency as
an argument so both readings can be reproduced.
"""

from __future__ import annotations

from dcsteer_plant.truck_parameters import TruckParameters

PRINTED_PUMP_EFFICIENCY = 0.9
STATED_PUMP_EFFICIENCY = 0.98
HANDWHEEL_RATE_REV_S = 2.0


def piston_velocity_m_s(params: TruckParameters, handwheel_rate_rev_s: float) -> float:
    """:math:`\\dot x_{piston} = \\dot\\theta_{handwheel}\\, r_{worm}` (A.2.1)."""
    return handwheel_rate_rev_s * params.steering_gear.worm_lead_m_rev


def required_flow_m3_s(params: TruckParameters, handwheel_rate_rev_s: float) -> float:
    """:math:`Q = A_{piston}\\dot x_{piston}` (A.2) with the single rack's piston area."""
    return params.actuator.area_a_m2 * piston_velocity_m_s(params, handwheel_rate_rev_s)


def pump_displacement_m3_rev(params: TruckParameters, handwheel_rate_rev_s: float, efficiency: float) -> float:
    """:math:`V_p = Q / (n_{e,idle}\\,\\eta_{vol})` (A.3)."""
    idle_rev_s = params.pump.engine_idle_speed_rpm / 60.0
    return required_flow_m3_s(params, handwheel_rate_rev_s) / (idle_rev_s * efficiency)
