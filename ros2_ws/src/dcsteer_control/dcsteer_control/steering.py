"""The steering position controller: input checks, setpoint limits and the selected law.

One core for the ARC steering controller node (/steering/setpoint,
/actuator/state, /pump/state to /pump/swash_plate_command and
/steering/controller_state). The law is chosen by the parameter
``controller``: ``arc2`` (default, section 5.4), ``arc1`` (section 5.2) or
``pid`` (the baseline).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from dcsteer_common.limits import SteeringLimits
from dcsteer_common.spec import choice
from dcsteer_control.arc1 import Arc1Controller, Arc1Parameters
from dcsteer_control.arc2 import Arc2Controller, Arc2Parameters
from dcsteer_control.guard import InputFault, LastSafeOutput, input_fault, saturate
from dcsteer_control.pid import PidController, PidParameters
from dcsteer_control.tracking import ActuatorModel, SteeringLaw, TrackingStep

CONTROLLERS = ("arc2", "arc1", "pid")


@dataclass(frozen=True)
class SteeringControllerParameters:
    """Everything the steering controller node reads (node key ``steering_controller``)."""

    actuator: ActuatorModel
    arc2: Arc2Parameters
    arc1: Arc1Parameters
    pid: PidParameters
    controller: str = choice(CONTROLLERS, "steering law: ARC II (position), ARC I (rate) or the PID baseline")


@dataclass(frozen=True)
class SteeringInputs:
    """One step's measurements and setpoint, as the node took them from its topics."""

    position_desired_m: float
    velocity_desired_m_s: float
    position_measured_m: float
    velocity_measured_m_s: float
    pump_speed_rpm: float
    input_age_s: float  # age of the oldest of the messages these came from
    pressure_difference_pa: float = 0.0  # p_B - p_A of /actuator/state, the regressor of ARC II's leakage


    @classmethod
    def from_messages(cls, messages: Mapping[str, Any], input_age_s: float) -> SteeringInputs:
        """From the messages (or objects with their fields) of the node's inputs by their names in
        dcsteer_common.streams.NODE_STREAMS: setpoint, actuator, pump; NaN for a None."""
        setpoint, actuator, pump = messages["setpoint"], messages["actuator"], messages["pump"]
        return cls(
            position_desired_m=setpoint.position_m if setpoint else math.nan,
            velocity_desired_m_s=setpoint.velocity_m_s if setpoint else math.nan,
            position_measured_m=actuator.position_m if actuator else math.nan,
            velocity_measured_m_s=actuator.velocity_m_s if actuator else math.nan,
            pump_speed_rpm=pump.shaft_speed_rpm if pump else math.nan,
            input_age_s=input_age_s,
            pressure_difference_pa=actuator.pressure_b_pa - actuator.pressure_a_pa if actuator else math.nan,
        )


@dataclass(frozen=True)
class SteeringOutput:
    """The swash-plate command and what the node reports on /steering/controller_state."""

    beta_command: float
    beta_feedforward: float
    beta_feedback: float
    saturated: bool
    parameter_estimates: Mapping[str, float]
    tracking_error_m: float
    position_desired_m: float  # after the stroke limit
    setpoint_limited: bool
    inputs_valid: bool
    fault: InputFault
    held_count: int


_SAFE_FALLBACK = SteeringOutput(0.0, 0.0, 0.0, False, MappingProxyType({}), 0.0, 0.0, False, False, InputFault.NONE, 0)


def make_law(parameters: SteeringControllerParameters, limits: SteeringLimits) -> SteeringLaw:
    """The law named by ``parameters.controller``."""
    if parameters.controller == "arc2":
        return Arc2Controller(parameters.arc2, parameters.actuator, limits)
    if parameters.controller == "arc1":
        return Arc1Controller(parameters.arc1, parameters.actuator, limits)
    return PidController(parameters.pid, parameters.actuator, limits)


class SteeringController:
    """Checks a step's inputs, limits the setpoint to the stroke and runs the selected law.

    - A non-finite input, an input older than ``limits.input_timeout_s``, or
      a pump slower than ``actuator.pump_speed_min_rpm`` (gamma near 0)
      holds the piston where it is: beta 0, with the last good step's other
      figures, ``inputs_valid`` false, the ``fault`` and a running
      ``held_count``; the law's state is not touched. So does a step
      ``dt_s`` that is not positive. The steering cylinder integrates the
      pump's flow, so a held nonzero beta would stroke it to its stop (as the
      swash plate controller holds 0 V, not its last voltage).
    - A desired position beyond ``limits.piston_position_max_m`` is limited
      to it and flagged; the desired velocity is limited to
      ``limits.piston_velocity_max_m_s`` and set to 0 where it would push
      past the limited position.
    - A non-finite law output is never returned (held as above).

    Parameters
    ----------
    parameters : SteeringControllerParameters
    limits : SteeringLimits
    law : SteeringLaw, optional
        Built from ``parameters.controller`` when not given.
    """

    def __init__(
        self, parameters: SteeringControllerParameters, limits: SteeringLimits, law: SteeringLaw | None = None
    ) -> None:
        self._parameters = parameters
        self._limits = limits
        self._law = law if law is not None else make_law(parameters, limits)
        self._last = LastSafeOutput(_SAFE_FALLBACK)

    def reset(self) -> None:
        """Reset the law and forget the held output."""
        self._law.reset()
        self._last.reset()

    def output_messages(self, inputs: SteeringInputs, out: SteeringOutput) -> dict[str, dict[str, Any]]:
        """The fields of the node's output messages of one step, by topic: the command and the ARC's internals
        (the estimates as two sorted, aligned lists)."""
        names = sorted(out.parameter_estimates)
        return {
            "pump/swash_plate_command": {"beta": out.beta_command},
            "steering/controller_state": {
                "controller": self._parameters.controller,
                "position_desired_m": out.position_desired_m,
                "position_measured_m": inputs.position_measured_m,
                "tracking_error_m": out.tracking_error_m,
                "beta_feedforward": out.beta_feedforward,
                "beta_feedback": out.beta_feedback,
                "beta_command": out.beta_command,
                "parameter_names": names,
                "parameter_estimates": [out.parameter_estimates[n] for n in names],
                "saturated": out.saturated,
                "inputs_valid": out.inputs_valid,
            },
        }

    def update(self, inputs: SteeringInputs, dt_s: float) -> SteeringOutput:
        """One control step of ``dt_s`` seconds."""
        fault = input_fault(inputs, self._limits.input_timeout_s, dt_s)
        if fault is InputFault.NONE and inputs.pump_speed_rpm < self._parameters.actuator.pump_speed_min_rpm:
            fault = InputFault.PUMP_SPEED_LOW
        if fault is not InputFault.NONE:
            return self._last.hold(fault)
        position_m, position_limited = saturate(inputs.position_desired_m, self._limits.piston_position_max_m)
        velocity_m_s, _ = saturate(inputs.velocity_desired_m_s, self._limits.piston_velocity_max_m_s)
        if position_limited and velocity_m_s * position_m > 0.0:
            velocity_m_s = 0.0
        step = TrackingStep(
            position_m,
            velocity_m_s,
            inputs.position_measured_m,
            inputs.velocity_measured_m_s,
            inputs.pump_speed_rpm,
            inputs.pressure_difference_pa,
        )
        result = self._law.update(step, dt_s)
        if not result.is_finite():
            return self._last.hold(InputFault.OUTPUT_NOT_FINITE)
        output = SteeringOutput(
            beta_command=result.beta_command,
            beta_feedforward=result.beta_feedforward,
            beta_feedback=result.beta_feedback,
            saturated=result.saturated,
            parameter_estimates=result.parameter_estimates,
            tracking_error_m=step.tracking_error_m,
            position_desired_m=position_m,
            setpoint_limited=position_limited,
            inputs_valid=True,
            fault=InputFault.NONE,
            held_count=self._last.held_count,
        )
        self._last.remember(output, beta_command=0.0, beta_feedforward=0.0, beta_feedback=0.0, saturated=False)
        return output
