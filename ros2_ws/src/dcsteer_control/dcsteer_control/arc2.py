r"""Adaptive Robust position Controller II (section 5.4, eqs. 5.59-5.82).

Design model, the "even simpler" first-order model (5.58) with the pump flow (5.20):

.. math::

    \dot x_1 = \gamma\beta + \phi_1^T\eta + \tilde d, \qquad
    \gamma = \frac{(1+\alpha) V_{sp} n_e}{(1+\alpha^2) A_A}   \qquad (5.60)

where :math:`\phi_1^T\eta` is the flow-loss term and :math:`\tilde d` its
bounded remainder. (The seed writes the loss term as :math:`d = -\gamma Q_s`;
from (5.59) it is :math:`d = -(1+\alpha) Q_s / ((1+\alpha^2) A_A)`, a
velocity, as :math:`\eta_1` must be.)

The seed lumps all of :math:`d` into one constant :math:`\eta_1`. The pump's
leakage (4.3-4.4) is, to first order, laminar, :math:`Q_s \approx K\,\Delta p`
with :math:`\Delta p = p_B - p_A`, and the cylinder pressures are measured
(/actuator/state). On the truck the load flips :math:`\Delta p` between about
:math:`\pm 18` MPa at every reversal, so a constant :math:`\eta_1` must be
relearnt each time (it swung between :math:`\pm 7` mm/s on the single-rack
sinusoid, and the error peaked at the reversals). Here the regressor is

.. math::

    \phi_1 = \begin{bmatrix} 1 \\ -\Delta p / \Delta p_{ref} \end{bmatrix}, \qquad
    \eta = \begin{bmatrix} \eta_1 \\ \eta_2 \end{bmatrix}

with :math:`\eta_1` what is left constant and :math:`\eta_2 \ge 0` the
piston speed the leakage costs at :math:`\Delta p_{ref}`: the vector form the
seed uses for ARC I (5.26-5.45), here with one state.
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
    pressure_reference_pa: float = quantity(1e5, 1e8, "Pa", "Delta p_ref, the pressure difference eta_2 is given at")
    pressure_bound_pa: float = quantity(1e5, 1e8, "Pa", "bound on |p_B - p_A| (relief or rating), for h")
    leakage_adaptation_rate_1_s2: float = quantity(0.0, 1e5, "1/s^2", "Gamma_2 of eq. 5.32 for eta_2")
    eta_2_min_m_s: float = quantity(0.0, 0.1, "m/s", "lower bound of eta_2, leakage speed at Delta p_ref")
    eta_2_max_m_s: float = quantity(0.0, 0.1, "m/s", "upper bound of eta_2")
    eta_2_initial_m_s: float = quantity(0.0, 0.1, "m/s", "initial estimate of eta_2: the pump's nominal leakage")

    def __post_init__(self) -> None:
        check_bounds("arc2.eta_1", self.eta_1_min_m_s, self.eta_1_initial_m_s, self.eta_1_max_m_s)
        check_bounds("arc2.eta_2", self.eta_2_min_m_s, self.eta_2_initial_m_s, self.eta_2_max_m_s)

    @property
    def uncertainty_bound_m_s(self) -> float:
        r"""A bound on :math:`|\phi_1^T\tilde\eta - \tilde d|` for every :math:`|\Delta p| \le \Delta p_{max}`, m/s.

        .. math::

            h = (\eta_{1,max} - \eta_{1,min})
                + \frac{\Delta p_{max}}{\Delta p_{ref}}(\eta_{2,max} - \eta_{2,min}) + \delta_d
        """
        pressure_ratio = self.pressure_bound_pa / self.pressure_reference_pa
        return (
            (self.eta_1_max_m_s - self.eta_1_min_m_s)
            + pressure_ratio * (self.eta_2_max_m_s - self.eta_2_min_m_s)
            + self.disturbance_bound_m_s
        )

    @property
    def robust_gain_1_s(self) -> float:
        r""":math:`h^2 / (4\epsilon_1)`, the gain the robust term adds to :math:`k_1`, 1/s."""
        return self.uncertainty_bound_m_s**2 / (4.0 * self.epsilon_1_m2_s)


class Arc2Controller:
    r"""ARC II steering position law, eqs. (5.62)-(5.66) with adaptation (5.32), (5.72).

    .. math::

        z_1 &= x_1 - x_{1,d} \\
        \beta &= \beta_a + \beta_{s,1} + \beta_{s,2}                        && (5.62, 5.63) \\
        \beta_a &= \frac{1}{\gamma}\left(-\phi_1^T\hat\eta + \dot x_{1,d}\right)  && (5.64) \\
        \beta_{s,1} &= -\frac{k_1}{\gamma} z_1                               && (5.66) \\
        \beta_{s,2} &= -\frac{h^2}{4\epsilon_1\gamma} z_1                     \\
        \dot{\hat\eta} &= \operatorname{Proj}_{\hat\eta}(\Gamma \phi_1 z_1), \quad
            \Gamma = \operatorname{diag}(\Gamma_1, \Gamma_2)                 && (5.32, 5.65, 5.72)

    with :math:`h` of :attr:`Arc2Parameters.uncertainty_bound_m_s`.

    **The robust term satisfies (5.67) and (5.68).** Condition (ii):
    :math:`\gamma\beta_{s,2} z_1 = -\frac{h^2}{4\epsilon_1} z_1^2 \le 0`.
    Condition (i): the projection keeps each :math:`\hat\eta_i \in [\eta_{i,min},
    \eta_{i,max}]` (5.33) and the true :math:`\eta_i` lies there too, so
    :math:`|\tilde\eta_i| \le \eta_{i,max} - \eta_{i,min}`; with
    :math:`|\phi_{1,2}| = |\Delta p|/\Delta p_{ref} \le \Delta p_{max}/\Delta p_{ref}`
    and :math:`|\tilde d| \le \delta_d`,
    :math:`|-\phi_1^T\tilde\eta + \tilde d| \le h`. Hence

    .. math::

        z_1\{\gamma\beta_{s,2} - \phi_1^T\tilde\eta + \tilde d\}
        \le -\frac{h^2}{4\epsilon_1} z_1^2 + h|z_1|
        = \epsilon_1 - \left(\frac{h|z_1|}{2\sqrt{\epsilon_1}} - \sqrt{\epsilon_1}\right)^2
        \le \epsilon_1 .

    Theorem 2 then gives the bound (5.77),
    :math:`|z_1(t)|^2 \le e^{-2k_1 t}|z_1(0)|^2 + \frac{\epsilon_1}{k_1}(1 - e^{-2k_1 t})`,
    and :math:`z_1 \to 0` when :math:`\tilde d = 0`, for as long as
    :math:`\beta` is not saturated (B: :math:`V = z_1^2/2 +
    \tilde\eta^T\Gamma^{-1}\tilde\eta/2` has :math:`\dot V \le -k_1 z_1^2`
    with the adaptation :math:`\Gamma\phi_1 z_1`, (5.34) for each component).

    **Saturation.** :math:`\beta` is limited to :math:`\pm\beta_{max}`
    (``SteeringLimits.beta_max``); while it is, the plant does not follow the
    law, (5.70) does not hold and the adaptation is frozen, so the estimate
    cannot wind up on an error the pump could not remove.

    Parameters
    ----------
    parameters : Arc2Parameters
        :math:`k_1`, :math:`\epsilon_1`, :math:`\delta_d`, :math:`\Gamma`, :math:`\Delta p_{ref}`,
        :math:`\Delta p_{max}` and the bounds of :math:`\eta`.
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
        self._eta_2_m_s = parameters.eta_2_initial_m_s

    @property
    def eta_1_m_s(self) -> float:
        r"""The current estimate :math:`\hat\eta_1`, m/s."""
        return self._eta_1_m_s

    @property
    def eta_2_m_s(self) -> float:
        r"""The current estimate :math:`\hat\eta_2`, m/s at :math:`\Delta p_{ref}`."""
        return self._eta_2_m_s

    def reset(self) -> None:
        """Return the estimates to their initial values."""
        self._eta_1_m_s = self._p.eta_1_initial_m_s
        self._eta_2_m_s = self._p.eta_2_initial_m_s

    def update(self, step: TrackingStep, dt_s: float) -> LawOutput:
        """One control step: the saturated beta, then the adaptation (frozen if saturated)."""
        gamma = self._actuator.gamma_m_s(step.pump_speed_rpm)
        p = self._p
        z1 = step.tracking_error_m
        # The proof's bound h holds for |dp| <= pressure_bound_pa; a reading beyond it (a spike, a bad
        # transducer) is limited there, explicitly, so the robust term keeps its guarantee.
        pressure_difference_pa, _ = saturate(step.pressure_difference_pa, p.pressure_bound_pa)
        phi_2 = -pressure_difference_pa / p.pressure_reference_pa
        loss_m_s = self._eta_1_m_s + phi_2 * self._eta_2_m_s
        beta_a = (-loss_m_s + step.velocity_desired_m_s) / gamma
        beta_s = -(p.gain_k1_1_s + p.robust_gain_1_s) * z1 / gamma
        beta, saturated = saturate(beta_a + beta_s, self._beta_max)
        estimates = MappingProxyType({"eta_1_m_s": self._eta_1_m_s, "eta_2_m_s": self._eta_2_m_s})
        if not saturated:
            self._eta_1_m_s = projected_step(
                self._eta_1_m_s, p.adaptation_rate_1_s2 * z1, dt_s, p.eta_1_min_m_s, p.eta_1_max_m_s
            )
            self._eta_2_m_s = projected_step(
                self._eta_2_m_s, p.leakage_adaptation_rate_1_s2 * phi_2 * z1, dt_s, p.eta_2_min_m_s, p.eta_2_max_m_s
            )
        return LawOutput(beta, beta_a, beta_s, saturated, estimates)
