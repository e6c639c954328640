"""What the three steering position laws (ARC II, ARC I, PID) share: the known pump and
cylinder, the checked inputs of one step and the form of their result."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

from dcsteer_common.spec import quantity


@dataclass(frozen=True)
class ActuatorModel:
    """The pump and cylinder quantities the controllers take as known (eq. 5.59)."""

    pump_displacement_m3_rev: float = quantity(1e-6, 1e-4, "m^3/rev", "DC pump displacement V_sp")
    piston_area_a_m2: float = quantity(1e-4, 0.05, "m^2", "piston area A_A of chamber A")
    area_ratio: float = quantity(0.2, 1.0, "1", "alpha = A_B / A_A")
    pump_speed_min_rpm: float = quantity(50.0, 1000.0, "rev/min", "below this the pump cannot steer")

    def gamma_m_s(self, pump_speed_rpm: float) -> float:
        r"""Piston speed per unit swash-plate angle, the known gain of eq. (5.59)-(5.60).

        .. math::

            \gamma = \frac{(1+\alpha) V_{sp} n_e}{(1+\alpha^2) A_A}

        Parameters
        ----------
        pump_speed_rpm : float
            Measured pump shaft speed :math:`n_e`, rev/min.

        Returns
        -------
        float
            :math:`\gamma`, m/s per unit :math:`\beta`.
        """
        alpha = self.area_ratio
        speed_rev_s = pump_speed_rpm / 60.0
        return (
            (1.0 + alpha)
            * self.pump_displacement_m3_rev
            * speed_rev_s
            / ((1.0 + alpha * alpha) * self.piston_area_a_m2)
        )

    def rate_input_gain(self, pump_speed_rpm: float) -> float:
        r""":math:`(1+\alpha) A_A V_{sp} n_e`, the input gain of ARC I's (5.30) without :math:`\eta_2`, m^5/s."""
        return (1.0 + self.area_ratio) * self.piston_area_a_m2 * self.pump_displacement_m3_rev * pump_speed_rpm / 60.0


@dataclass(frozen=True)
class TrackingStep:
    """The checked, limited quantities a steering law sees in one step."""

    position_desired_m: float
    velocity_desired_m_s: float
    position_measured_m: float
    velocity_measured_m_s: float
    pump_speed_rpm: float
    pressure_difference_pa: float = 0.0  # measured p_B - p_A, the pressure the pump leaks across (eq. 4.3)

    @property
    def tracking_error_m(self) -> float:
        """:math:`z_1 = x_1 - x_{1,d}`, measured minus desired, m."""
        return self.position_measured_m - self.position_desired_m


@dataclass(frozen=True)
class LawOutput:
    """One step of a steering law: the saturated command and its parts."""

    beta_command: float
    beta_feedforward: float
    beta_feedback: float
    saturated: bool
    parameter_estimates: Mapping[str, float]

    def is_finite(self) -> bool:
        """True when every number of the output is finite."""
        numbers = [self.beta_command, self.beta_feedforward, self.beta_feedback, *self.parameter_estimates.values()]
        return all(math.isfinite(n) for n in numbers)


class SteeringLaw(Protocol):
    """A steering position law: ARC II, ARC I or PID."""

    def reset(self) -> None:
        """Return to the initial estimates and empty filters."""

    def update(self, step: TrackingStep, dt_s: float) -> LawOutput:
        """Compute the saturated beta command of one step of ``dt_s`` seconds."""
        ...
