"""DC pump flow and torque with loss polynomials (eqs. 4.1-4.6), and the charge pump.

The loss tables (4.4, 4.6) are written in normalized variables, so that the
coefficients are fractions of the rated flow and torque:

.. math::

    Q_s = Q_{ref} \\sum K_Q(i_1, i_2, i_3)\\, |\\beta|^{i_1} \\nu^{i_2} |u|^{i_3} \\operatorname{sign}(u),
    \\qquad \\nu = n / n_{rated},\\; u = \\Delta p / \\Delta p_{rated},\\; Q_{ref} = V_d n_{rated}

Only terms with :math:`i_3 \\ge 1` are kept: a loss flow without a pressure
difference would create energy when the pump motors.
"""

from __future__ import annotations

import math

from dcsteer_plant.truck_parameters import ChargeParameters, PumpParameters


class Pump:
    """The DC pump: effective flow from port A to port B and shaft torque."""

    def __init__(self, params: PumpParameters) -> None:
        self.params = params
        self._rated_speed_rev_s = params.rated_speed_rpm / 60.0
        self._flow_ref_m3_s = params.displacement_m3_rev * self._rated_speed_rev_s
        self._torque_ref_nm = params.displacement_m3_rev * params.rated_pressure_pa / (2.0 * math.pi)

    def flow(self, beta: float, speed_rev_s: float, dp_pa: float) -> tuple[float, float]:
        """Effective flow (4.3) from port A to port B and its pressure conductance.

        .. math:: Q_e = \\beta V_d n - Q_s(\\beta, n, \\Delta p), \\qquad \\Delta p = p_B - p_A

        Returns ``(Q_e, dQ_s/d(dp))``; the conductance (m^3/(s Pa), >= 0) lets the
        implicit circuit solver treat the leakage as a resistor between the ports.
        """
        p = self.params
        nu = speed_rev_s / self._rated_speed_rev_s
        u = dp_pa / p.rated_pressure_pa
        magnitude = abs(u)
        linear = p.k_q_001 + p.k_q_011 * nu + p.k_q_101 * abs(beta)
        leakage = self._flow_ref_m3_s * (linear + p.k_q_002 * magnitude) * u
        conductance = self._flow_ref_m3_s / p.rated_pressure_pa * (linear + 2.0 * p.k_q_002 * magnitude)
        return beta * p.displacement_m3_rev * speed_rev_s - leakage, conductance

    def shaft_torque_nm(self, beta: float, speed_rev_s: float, dp_pa: float) -> float:
        """Torque to drive the pump (4.5), ideal part plus the loss polynomial (4.6).

        .. math:: T_e = \\frac{\\beta V_d \\Delta p}{2\\pi} + T_s(\\beta, n, \\Delta p)

        The seed writes :math:`- T_s` with losses counted negative; here
        :math:`T_s \\ge 0` always opposes the rotation.
        """
        p = self.params
        ideal = beta * p.displacement_m3_rev * dp_pa / (2.0 * math.pi)
        if speed_rev_s <= 0.0:
            return ideal
        nu = speed_rev_s / self._rated_speed_rev_s
        u = abs(dp_pa) / p.rated_pressure_pa
        loss = p.k_t_000 + p.k_t_010 * nu + p.k_t_020 * nu * nu + p.k_t_001 * u + p.k_t_101 * abs(beta) * u
        return ideal + self._torque_ref_nm * loss


def charge_flow_m3_s(params: ChargeParameters, speed_rpm: float) -> float:
    """Charge pump delivery, :math:`Q_{cp} = V_{cp} n_{cp} \\eta_{vol}` (A.5 solved for Q)."""
    return params.displacement_m3_rev * speed_rpm / 60.0 * params.volumetric_efficiency
