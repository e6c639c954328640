"""The PID baseline a user would otherwise pick, with the same velocity feedforward as ARC II."""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

from dcsteer_common.limits import SteeringLimits
from dcsteer_common.spec import quantity
from dcsteer_control.filters import LowPassFilter
from dcsteer_control.guard import saturate
from dcsteer_control.tracking import ActuatorModel, LawOutput, TrackingStep


@dataclass(frozen=True)
class PidParameters:
    """Fixed gains of the PID baseline (tuned on the nominal plant, see the YAML)."""

    proportional_gain_1_m: float = quantity(0.0, 1e5, "1/m", "beta per metre of position error")
    integral_gain_1_m_s: float = quantity(0.0, 1e7, "1/(m s)", "beta per metre-second of integrated error")
    derivative_gain_s_m: float = quantity(0.0, 1e3, "s/m", "beta per m/s of measured piston velocity")
    derivative_filter_cutoff_rad_s: float = quantity(1.0, 5000.0, "rad/s", "low-pass on the measured velocity")


class PidController:
    r"""PID on the position error, derivative on measurement, conditional-integration anti-windup.

    .. math::

        e &= x_{1,d} - x_1 = -z_1 \\
        \beta &= \operatorname{sat}_{\beta_{max}}\!\left(\frac{\dot x_{1,d}}{\gamma}
                 + K_p e + K_i \int e\,dt - K_d\, \mathrm{LP}(\dot x_1)\right)

    The feedforward :math:`\dot x_{1,d}/\gamma` (:math:`\gamma` of eq. 5.60
    at the measured pump speed) is ARC II's :math:`\beta_a` with
    :math:`\hat\eta_1 = 0`, so the comparison isolates adaptation and
    robust feedback. The derivative acts on the measured velocity (no kick
    on setpoint steps), through a first-order low-pass. Anti-windup: the
    integrator does not move in a step whose output is saturated in the
    direction the error would push it, and its contribution is limited to
    :math:`\pm\beta_{max}`.

    Parameters
    ----------
    parameters : PidParameters
        :math:`K_p`, :math:`K_i`, :math:`K_d`, derivative filter.
    actuator : ActuatorModel
        For :math:`\gamma` of the feedforward.
    limits : SteeringLimits
        ``beta_max``.
    """

    def __init__(self, parameters: PidParameters, actuator: ActuatorModel, limits: SteeringLimits) -> None:
        self._p = parameters
        self._actuator = actuator
        self._beta_max = limits.beta_max
        self._velocity_filter = LowPassFilter(parameters.derivative_filter_cutoff_rad_s)
        self._integral_beta = 0.0

    def reset(self) -> None:
        """Empty integrator and filter."""
        self._integral_beta = 0.0
        self._velocity_filter.reset()

    def update(self, step: TrackingStep, dt_s: float) -> LawOutput:
        """One control step."""
        p = self._p
        error_m = -step.tracking_error_m
        velocity_m_s = self._velocity_filter.update(step.velocity_measured_m_s, dt_s)
        beta_ff = step.velocity_desired_m_s / self._actuator.gamma_m_s(step.pump_speed_rpm)
        beta_fb = p.proportional_gain_1_m * error_m + self._integral_beta - p.derivative_gain_s_m * velocity_m_s
        beta, saturated = saturate(beta_ff + beta_fb, self._beta_max)
        pushes_further = (beta_ff + beta_fb) * error_m > 0.0
        if not (saturated and pushes_further):
            self._integral_beta, _ = saturate(
                self._integral_beta + p.integral_gain_1_m_s * error_m * dt_s, self._beta_max
            )
        return LawOutput(beta, beta_ff, beta_fb, saturated, MappingProxyType({"integral_beta": self._integral_beta}))
