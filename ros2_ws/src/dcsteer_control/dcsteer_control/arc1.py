r"""Adaptive Robust Controller I (section 5.2, eqs. 5.26-5.56), rate tracking inside a position loop.

Design model, the third-order model (5.17)-(5.19) with the errata's input gain:

.. math::

    \dot x_1 = x_2, \quad \dot x_2 = x_3, \quad
    \dot x_3 = -\eta_1 x_3 + \eta_2\{-(1+\alpha^2)A_A^2 x_2 + (1+\alpha)A_A V_{sp} n_e \beta\}
               + \eta_3 + \tilde d                                                       \qquad (5.28)

with :math:`\eta_1 = b/m_{eq}`, :math:`\eta_2 = 1/(m_{eq} C_H)` and
:math:`\eta_3` the mean of the loss term (5.21)-(5.25).

**Why it is hard (section 5.2.3).** The law needs the acceleration
:math:`x_3` and :math:`\dot x_{3,eq}`, which holds the second derivative of
the desired rate. Here they come from state-variable filters
(:class:`~dcsteer_control.filters.StateVariableFilter`) of the measured
velocity and of the desired velocity. A filter of bandwidth
:math:`\omega_f` amplifies velocity noise by about :math:`\omega_f` in
:math:`x_3` and :math:`\omega_f^2` in the jerk of the reference, and lags
by about :math:`2\zeta_f\omega/\omega_f` rad at :math:`\omega`; the loop
gain :math:`k_3` must stay well below :math:`\omega_f` or the lag
destabilizes it, while a large :math:`\omega_f` passes the noise into
:math:`\beta` through :math:`k_{s,3} z_3`. Controlling position through
the rate, as done here with :math:`x_{2,d} = \dot x_{1,d} - k_1 z_1`, needs
one derivative more. ARC II (:mod:`dcsteer_control.arc2`) avoids all of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

from dcsteer_common.limits import SteeringLimits
from dcsteer_common.spec import ParameterError, quantity
from dcsteer_control.filters import StateVariableFilter
from dcsteer_control.guard import saturate
from dcsteer_control.projection import check_bounds, projected_step
from dcsteer_control.tracking import ActuatorModel, LawOutput, TrackingStep


@dataclass(frozen=True)
class Arc1Parameters:
    """Gains, bounds, adaptation rates and derivative filter of ARC I."""

    gain_k1_1_s: float = quantity(0.0, 200.0, "1/s", "position loop x_2d = xdot_1d - k_1 z_1 (0: rate tracking only)")
    gain_k2_1_s: float = quantity(0.1, 1000.0, "1/s", "k_2 of the sliding line z_3 = zdot_2 + k_2 z_2, eq. 5.29")
    gain_k3_1_s: float = quantity(0.1, 5000.0, "1/s", "k_3 of k_s3 = k_3 / ((1+alpha) A_A V_sp n_e eta_2min), eq. 5.39")
    # Up to 1e9: dcsteer_bench.tune_arc1 found the robust term best nearly off (eps_3 2e6-2e7).
    epsilon_3_m2_s5: float = quantity(1e-12, 1e9, "m^2/s^5", "epsilon_3 of condition 5.40")
    disturbance_bound_m_s3: float = quantity(0.0, 1e4, "m/s^3", "delta_d, a bound on |d~| of eq. 5.28")
    eta_1_min_1_s: float = quantity(0.0, 1e4, "1/s", "lower bound of eta_1 = b / m_eq")
    eta_1_max_1_s: float = quantity(0.0, 1e4, "1/s", "upper bound of eta_1")
    eta_1_initial_1_s: float = quantity(0.0, 1e4, "1/s", "initial estimate of eta_1")
    adaptation_rate_eta_1_s3_m2: float = quantity(0.0, 1e12, "s^3/m^2", "Gamma_1 of eq. 5.32")
    eta_2_min_1_m4s2: float = quantity(1e3, 1e15, "1/(m^4 s^2)", "lower bound of eta_2 = 1/(m_eq C_H), > 0")
    eta_2_max_1_m4s2: float = quantity(1e3, 1e15, "1/(m^4 s^2)", "upper bound of eta_2")
    eta_2_initial_1_m4s2: float = quantity(1e3, 1e15, "1/(m^4 s^2)", "initial estimate of eta_2")
    adaptation_rate_eta_2_1_m10: float = quantity(0.0, 1e30, "1/m^10", "Gamma_2 of eq. 5.32")
    eta_3_min_m_s3: float = quantity(-1e4, 1e4, "m/s^3", "lower bound of eta_3 = d_o")
    eta_3_max_m_s3: float = quantity(-1e4, 1e4, "m/s^3", "upper bound of eta_3")
    eta_3_initial_m_s3: float = quantity(-1e4, 1e4, "m/s^3", "initial estimate of eta_3")
    adaptation_rate_eta_3_1_s2: float = quantity(0.0, 1e8, "1/s^2", "Gamma_3 of eq. 5.32")
    derivative_filter_cutoff_rad_s: float = quantity(1.0, 5000.0, "rad/s", "omega_f of the filtered derivatives")
    derivative_filter_damping: float = quantity(0.3, 2.0, "1", "zeta_f of the filtered derivatives")

    def __post_init__(self) -> None:
        check_bounds("arc1.eta_1", self.eta_1_min_1_s, self.eta_1_initial_1_s, self.eta_1_max_1_s)
        check_bounds("arc1.eta_2", self.eta_2_min_1_m4s2, self.eta_2_initial_1_m4s2, self.eta_2_max_1_m4s2)
        check_bounds("arc1.eta_3", self.eta_3_min_m_s3, self.eta_3_initial_m_s3, self.eta_3_max_m_s3)
        if self.gain_k3_1_s >= self.derivative_filter_cutoff_rad_s:
            raise ParameterError(
                f"arc1.gain_k3_1_s = {self.gain_k3_1_s:g} must stay below "
                f"arc1.derivative_filter_cutoff_rad_s = {self.derivative_filter_cutoff_rad_s:g} (section 5.2.3)"
            )


class Arc1Controller:
    r"""ARC I: rate tracking (5.29)-(5.45), with the desired rate from a position loop.

    .. math::

        z_1 &= x_1 - x_{1,d}, \quad x_{2,d} = \dot x_{1,d} - k_1 z_1, \quad z_2 = x_2 - x_{2,d} \\
        x_{3,eq} &= \dot x_{2,d} - k_2 z_2, \quad z_3 = x_3 - x_{3,eq}                     && (5.29) \\
        \beta_a &= \frac{\hat\eta_1 x_3 - \hat\eta_3 + \dot x_{3,eq}}{(1+\alpha) A_A V_{sp} n_e \hat\eta_2}
                 + \frac{(1+\alpha^2) A_A}{(1+\alpha) V_{sp} n_e} x_2                       && (5.37)^* \\
        \beta_s &= -\frac{k_3 + h_3^2/(4\epsilon_3)}{(1+\alpha) A_A V_{sp} n_e \eta_{2,min}} z_3  && (5.39) \\
        \dot{\hat\eta} &= \operatorname{Proj}_{\hat\eta}(\Gamma \phi_3 z_3), \quad
        \phi_3 = [-x_3;\ (1+\alpha) A_A V_{sp} n_e \beta_a';\ 1]                            && (5.38, 5.45)

    (*) with the errata's :math:`x_2` term, which cancels
    :math:`\eta_2 (1+\alpha^2) A_A^2 x_2` for any :math:`\eta_2`; so the
    second regressor entry holds only :math:`\beta_a'`, the first fraction
    of :math:`\beta_a` (the part divided by :math:`\hat\eta_2`), which makes
    (5.43) exact:

    .. math::

        \dot z_3 = -\frac{\eta_2}{\eta_{2,min}}(k_3 + h_3^2/4\epsilon_3) z_3 - \phi_3^T\tilde\eta + \tilde d

    **Robust term.** :math:`\beta_{s,2} = -\frac{h_3^2}{4\epsilon_3 g \eta_{2,min}} z_3`, with
    :math:`g = (1+\alpha)A_A V_{sp} n_e` and
    :math:`h_3 = \Delta\eta_1|x_3| + \Delta\eta_2|g\beta_a'| + \Delta\eta_3 + \delta_d`
    :math:`\ge |\phi_3^T\tilde\eta - \tilde d|`
    (:math:`\Delta\eta_i = \eta_{i,max} - \eta_{i,min}`). Condition (5.41):
    :math:`g\eta_2 z_3\beta_{s,2} = -\frac{\eta_2}{\eta_{2,min}}\frac{h_3^2}{4\epsilon_3} z_3^2 \le 0`.
    Condition (5.40): :math:`z_3\{g\eta_2\beta_{s,2} - \phi_3^T\tilde\eta + \tilde d\}
    \le -\frac{h_3^2}{4\epsilon_3} z_3^2 + h_3|z_3| \le \epsilon_3` (complete the square).

    :math:`x_3`, :math:`\dot x_{1,d}`'s derivatives come from
    state-variable filters, and :math:`x_2` is the measured velocity's
    filtered value: the ECU differentiates the position reading, and raw,
    the flow term :math:`x_2/\gamma` passed its quantization into
    :math:`\beta` whole (0.36 for a 20 um flicker at 1000 rev/min). The
    derivatives of :math:`x_{2,d}` follow
    analytically: :math:`\dot x_{2,d} = \ddot x_{1,d} - k_1(x_2 - \dot x_{1,d})`,
    :math:`\ddot x_{2,d} = \dddot x_{1,d} - k_1(x_3 - \ddot x_{1,d})`,
    :math:`\dot x_{3,eq} = \ddot x_{2,d} - k_2(x_3 - \dot x_{2,d})`.
    Saturation at :math:`\pm\beta_{max}` freezes the adaptation.

    Parameters
    ----------
    parameters : Arc1Parameters
    actuator : ActuatorModel
        Known :math:`V_{sp}`, :math:`A_A`, :math:`\alpha`.
    limits : SteeringLimits
        ``beta_max``.
    """

    def __init__(self, parameters: Arc1Parameters, actuator: ActuatorModel, limits: SteeringLimits) -> None:
        p = parameters
        self._p = p
        self._actuator = actuator
        self._beta_max = limits.beta_max
        self._lows = (p.eta_1_min_1_s, p.eta_2_min_1_m4s2, p.eta_3_min_m_s3)
        self._highs = (p.eta_1_max_1_s, p.eta_2_max_1_m4s2, p.eta_3_max_m_s3)
        self._rates = (p.adaptation_rate_eta_1_s3_m2, p.adaptation_rate_eta_2_1_m10, p.adaptation_rate_eta_3_1_s2)
        self._initial = (p.eta_1_initial_1_s, p.eta_2_initial_1_m4s2, p.eta_3_initial_m_s3)
        self._eta: tuple[float, ...] = self._initial
        self._desired_filter = StateVariableFilter(p.derivative_filter_cutoff_rad_s, p.derivative_filter_damping)
        self._measured_filter = StateVariableFilter(p.derivative_filter_cutoff_rad_s, p.derivative_filter_damping)

    def reset(self) -> None:
        """Initial estimates, empty filters."""
        self._eta = self._initial
        self._desired_filter.reset()
        self._measured_filter.reset()

    def update(self, step: TrackingStep, dt_s: float) -> LawOutput:
        """One control step: the saturated beta, then the adaptation (frozen if saturated)."""
        p = self._p
        k1, k2 = p.gain_k1_1_s, p.gain_k2_1_s
        desired = self._desired_filter.update(step.velocity_desired_m_s, dt_s)
        measured = self._measured_filter.update(step.velocity_measured_m_s, dt_s)
        x2, x3 = measured.value, measured.first  # both of the filter: a consistent, smoothed (x_2, x_3)
        v_d, a_d, j_d = step.velocity_desired_m_s, desired.first, desired.second
        x2d = v_d - k1 * step.tracking_error_m
        x2d_dot = a_d - k1 * (x2 - v_d)
        x2d_ddot = j_d - k1 * (x3 - a_d)
        z2 = x2 - x2d
        x3eq = x2d_dot - k2 * z2
        x3eq_dot = x2d_ddot - k2 * (x3 - x2d_dot)
        z3 = x3 - x3eq

        eta1, eta2, eta3 = self._eta
        g = self._actuator.rate_input_gain(step.pump_speed_rpm)
        beta_a_eta2 = (eta1 * x3 - eta3 + x3eq_dot) / (g * eta2)
        beta_a = beta_a_eta2 + x2 / self._actuator.gamma_m_s(step.pump_speed_rpm)
        spans = [high - low for low, high in zip(self._lows, self._highs, strict=True)]
        h3 = spans[0] * abs(x3) + spans[1] * abs(g * beta_a_eta2) + spans[2] + p.disturbance_bound_m_s3
        beta_s = -(p.gain_k3_1_s + h3 * h3 / (4.0 * p.epsilon_3_m2_s5)) * z3 / (g * p.eta_2_min_1_m4s2)
        beta, saturated = saturate(beta_a + beta_s, self._beta_max)
        estimates = MappingProxyType({"eta_1_1_s": eta1, "eta_2_1_m4s2": eta2, "eta_3_m_s3": eta3})
        if not saturated:
            regressor = (-x3, g * beta_a_eta2, 1.0)
            self._eta = tuple(
                projected_step(eta, rate * phi * z3, dt_s, low, high)
                for eta, rate, phi, low, high in zip(
                    self._eta, self._rates, regressor, self._lows, self._highs, strict=True
                )
            )
        return LawOutput(beta, beta_a, beta_s, saturated, estimates)
