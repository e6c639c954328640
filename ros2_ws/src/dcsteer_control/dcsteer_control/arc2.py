r"""Adaptive Robust position Controller II (section 5.4, eqs. 5.59-5.82).

Design model, the "even simpler" first-order model (5.58) with the pump flow (5.20):

.. math::

    \dot x_1 = \gamma\beta + \eta_1 + \tilde d, \qquad
    \gamma = \frac{(1+\alpha) V_{sp} n_e}{(1+\alpha^2) A_A}   \qquad (5.60)

where :math:`\eta_1` is the unknown mean of the flow-loss term and
:math:`\tilde d` its bounded variation. (The seed writes the loss term as
:math:`d = -\gamma Q_s`; from (5.59) it is :math:`d = -(1+\alpha) Q_s /
((1+\alpha^2) A_A)`, a velocity, as :math:`\eta_1` must be.)
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

from dcsteer_common.limits import SteeringLimits
from dcsteer_common.spec import quantity
from dcsteer_control.guard import saturate
from dcsteer_control.projection import check_bounds, projected_step
from dcsteer_control.tracking import ActuatorModel, LawOutput, TrackingStep


@dataclass(frozen=True)
class Arc2Parameters:
    """Gains, bounds and adaptation rate of ARC II."""

    gain_k1_1_s: float = quantity(0.1, 500.0, "1/s", "k_1 of the linear feedback k_s1 = k_1 / gamma, eq. 5.66")
    epsilon_1_m2_s: float = quantity(1e-12, 1.0, "m^2/s", "epsilon_1 of condition 5.67, the size of the error ball")
    disturbance_bound_m_s: float = quantity(0.0, 0.1, "m/s", "delta_d, a bound on |d~| of eq. 5.60")
    adaptation_rate_1_s2: float = quantity(0.0, 1e5, "1/s^2", "Gamma of eq. 5.32")
    eta_1_min_m_s: float = quantity(-0.1, 0.1, "m/s", "lower bound of eta_1 for the projection 5.31")
    eta_1_max_m_s: float = quantity(-0.1, 0.1, "m/s", "upper bound of eta_1 for the projection 5.31")
    eta_1_initial_m_s: float = quantity(-0.1, 0.1, "m/s", "initial estimate of eta_1")

    def __post_init__(self) -> None:
        check_bounds("arc2.eta_1", self.eta_1_min_m_s, self.eta_1_initial_m_s, self.eta_1_max_m_s)

    @property
    def uncertainty_bound_m_s(self) -> float:
        r""":math:`h = (\eta_{1,max} - \eta_{1,min}) + \delta_d \ge |\phi_1^T\tilde\eta - \tilde d|`, m/s."""
        return (self.eta_1_max_m_s - self.eta_1_min_m_s) + self.disturbance_bound_m_s

    @property
    def robust_gain_1_s(self) -> float:
        r""":math:`h^2 / (4\epsilon_1)`, the gain the robust term adds to :math:`k_1`, 1/s."""
        return self.uncertainty_bound_m_s**2 / (4.0 * self.epsilon_1_m2_s)


class Arc2Controller:
    r"""ARC II steering position law, eqs. (5.62)-(5.66) with adaptation (5.32), (5.72).

    .. math::

        z_1 &= x_1 - x_{1,d} \\
        \beta &= \beta_a + \beta_{s,1} + \beta_{s,2}                        && (5.62, 5.63) \\
        \beta_a &= \frac{1}{\gamma}\left(-\hat\eta_1 + \dot x_{1,d}\right)  && (5.64) \\
        \beta_{s,1} &= -\frac{k_1}{\gamma} z_1                               && (5.66) \\
        \beta_{s,2} &= -\frac{h^2}{4\epsilon_1\gamma} z_1, \quad
            h = (\eta_{1,max} - \eta_{1,min}) + \delta_d                      \\
        \dot{\hat\eta}_1 &= \operatorname{Proj}_{\hat\eta_1}(\Gamma z_1)     && (5.32, 5.65, 5.72)

    **The robust term satisfies (5.67) and (5.68).** Condition (ii):
    :math:`\gamma\beta_{s,2} z_1 = -\frac{h^2}{4\epsilon_1} z_1^2 \le 0`.
    Condition (i): the projection keeps :math:`\hat\eta_1 \in [\eta_{1,min},
    \eta_{1,max}]` (5.33) and the true :math:`\eta_1` lies there too, so
    :math:`|\tilde\eta_1| \le \eta_{1,max} - \eta_{1,min}`; with
    :math:`|\tilde d| \le \delta_d` and :math:`\phi_1 = 1`,
    :math:`|-\phi_1^T\tilde\eta + \tilde d| \le h`. Hence

    .. math::

        z_1\{\gamma\beta_{s,2} - \phi_1^T\tilde\eta + \tilde d\}
        \le -\frac{h^2}{4\epsilon_1} z_1^2 + h|z_1|
        = \epsilon_1 - \left(\frac{h|z_1|}{2\sqrt{\epsilon_1}} - \sqrt{\epsilon_1}\right)^2
        \le \epsilon_1 .

    Theorem 2 then gives the bound (5.77),
    :math:`|z_1(t)|^2 \le e^{-2k_1 t}|z_1(0)|^2 + \frac{\epsilon_1}{k_1}(1 - e^{-2k_1 t})`,
    and :math:`z_1 \to 0` when :math:`\tilde d = 0`, for as long as
    :math:`\beta` is not saturated.

    **Saturation.** :math:`\beta` is limited to :math:`\pm\beta_{max}`
    (``SteeringLimits.beta_max``); while it is, the plant does not follow the
    law, (5.70) does not hold and the adaptation is frozen, so the estimate
    cannot wind up on an error the pump could not remove.

    Parameters
    ----------
    parameters : Arc2Parameters
        :math:`k_1`, :math:`\epsilon_1`, :math:`\delta_d`, :math:`\Gamma` and the bounds of :math:`\eta_1`.
    actuator : ActuatorModel
        Known :math:`V_{sp}`, :math:`A_A`, :math:`\alpha`, for :math:`\gamma` at the measured pump speed.
    limits : SteeringLimits
        ``beta_max``.
    """

    def __init__(self, parameters: Arc2Parameters, actuator: ActuatorModel, limits: SteeringLimits) -> None:
        self._p = parameters
        self._actuator = actuator
        self._beta_max = limits.beta_max
        self._eta_1_m_s = parameters.eta_1_initial_m_s

    @property
    def eta_1_m_s(self) -> float:
        r"""The current estimate :math:`\hat\eta_1`, m/s."""
        return self._eta_1_m_s

    def reset(self) -> None:
        """Return the estimate to its initial value."""
        self._eta_1_m_s = self._p.eta_1_initial_m_s

    def update(self, step: TrackingStep, dt_s: float) -> LawOutput:
        """One control step: the saturated beta, then the adaptation (frozen if saturated)."""
        gamma = self._actuator.gamma_m_s(step.pump_speed_rpm)
        z1 = step.tracking_error_m
        beta_a = (-self._eta_1_m_s + step.velocity_desired_m_s) / gamma
        beta_s = -(self._p.gain_k1_1_s + self._p.robust_gain_1_s) * z1 / gamma
        beta, saturated = saturate(beta_a + beta_s, self._beta_max)
        estimates = MappingProxyType({"eta_1_m_s": self._eta_1_m_s})
        if not saturated:
            self._eta_1_m_s = projected_step(
                self._eta_1_m_s, self._p.adaptation_rate_1_s2 * z1, dt_s, self._p.eta_1_min_m_s, self._p.eta_1_max_m_s
            )
        return LawOutput(beta, beta_a, beta_s, saturated, estimates)
