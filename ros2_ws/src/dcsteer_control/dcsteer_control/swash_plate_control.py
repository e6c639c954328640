r"""Swash-plate controller: beta command to proportional-valve voltage, and the charge pump speed.

The plant it closes the loop around is the displacement control system of
section 4.1.3: a proportional valve (4.11), whose spool flow (4.12) drives
the double-acting control cylinder that sets the swash plate (4.13),

.. math::

    Y_{sv}(s) = \frac{D_{sv}\omega_{sv}^2}{s^2 + 2\zeta_{sv}\omega_{sv}s + \omega_{sv}^2} V_{sv}(s), \qquad
    \dot\beta = \frac{Q_{sv}}{A_c H_c / 2} = K_\beta\, \mathrm{dz}(y_{sv})

with the spool in volts (:math:`D_{sv} = 1`), a spool overlap of
:math:`v_{db}` volts (:math:`\mathrm{dz}`, the deadband) and
:math:`K_\beta = C_Q / (A_c H_c/2)` in 1/(V s): the full stroke
:math:`H_c` of the control cylinder spans :math:`\beta = -1 \dots 1`, as the
sizing (A.4) takes the whole volume :math:`\frac{\pi}{4}D_c^2 H_c` for a
-100 % to +100 % swing. :math:`C_{Q,P} P_L` is neglected.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from dcsteer_common.limits import SteeringLimits
from dcsteer_common.spec import ParameterError, quantity
from dcsteer_control.guard import InputFault, LastSafeOutput, all_finite, input_fault, saturate

# Below this share of the valve's natural frequency the valve is a near-unity gain at crossover.
_VALVE_SEPARATION = 4.0


@dataclass(frozen=True)
class ValveParameters:
    """The proportional valve of the swash-plate control system (eqs. 4.11-4.12)."""

    flow_gain_m3_s_v: float = quantity(1e-7, 1e-2, "m^3/(s V)", "C_Q D_sv: control flow per volt of spool command")
    natural_frequency_rad_s: float = quantity(10.0, 5000.0, "rad/s", "omega_sv of eq. 4.11")
    damping_ratio: float = quantity(0.1, 2.0, "1", "zeta_sv of eq. 4.11")
    deadband_v: float = quantity(0.0, 3.0, "V", "spool overlap: command without flow")


@dataclass(frozen=True)
class ControlCylinderParameters:
    """The double-acting cylinder that moves the swash plate (eq. 4.13, appendix A.1.3)."""

    bore_m: float = quantity(0.005, 0.1, "m", "D_DC, control cylinder bore")
    stroke_m: float = quantity(0.005, 0.2, "m", "H_DC, stroke for beta -1 to 1")

    @property
    def swept_volume_m3(self) -> float:
        """Volume displaced from beta -1 to 1, m^3."""
        return math.pi / 4.0 * self.bore_m**2 * self.stroke_m

    def beta_rate_per_volt(self, valve: ValveParameters) -> float:
        r""":math:`K_\beta = C_Q D_{sv} / (A_c H_c / 2)`, beta per volt-second."""
        return valve.flow_gain_m3_s_v / (self.swept_volume_m3 / 2.0)


@dataclass(frozen=True)
class ChargePumpParameters:
    """Charge pump sizing inputs (appendix A.2)."""

    displacement_m3_rev: float = quantity(1e-7, 1e-4, "m^3/rev", "V_CP, charge pump displacement")
    volumetric_efficiency: float = quantity(0.5, 1.0, "1", "eta_vol of the charge pump")
    full_swing_time_s: float = quantity(0.01, 1.0, "s", "Delta t_min for beta -1 to 1, eq. A.4")


@dataclass(frozen=True)
class SwashPlateParameters:
    """Everything the swash-plate controller node reads (node key ``swash_plate_controller``)."""

    valve: ValveParameters
    control_cylinder: ControlCylinderParameters
    charge_pump: ChargePumpParameters
    bandwidth_rad_s: float = quantity(1.0, 2000.0, "rad/s", "closed-loop bandwidth of beta, the loop crossover")
    integral_time_s: float = quantity(0.001, 10.0, "s", "T_i of the PI controller")
    deadband_blend_beta: float = quantity(1e-4, 0.1, "1", "beta error over which the deadband inverse ramps in")

    def __post_init__(self) -> None:
        if self.bandwidth_rad_s * _VALVE_SEPARATION > self.valve.natural_frequency_rad_s:
            raise ParameterError(
                f"bandwidth_rad_s = {self.bandwidth_rad_s:g} must be at most valve.natural_frequency_rad_s / "
                f"{_VALVE_SEPARATION:g} = {self.valve.natural_frequency_rad_s / _VALVE_SEPARATION:g}"
            )

    @property
    def proportional_gain_v(self) -> float:
        r""":math:`K_p = \omega_b / K_\beta`, volts per unit beta error: crossover at :math:`\omega_b`."""
        return self.bandwidth_rad_s / self.control_cylinder.beta_rate_per_volt(self.valve)

    @property
    def beta_rate_max_1_s(self) -> float:
        """Swash-plate rate the charge flow supports: a full swing (2) in ``full_swing_time_s``."""
        return 2.0 / self.charge_pump.full_swing_time_s


def control_flow_m3_s(cylinder: ControlCylinderParameters, charge_pump: ChargePumpParameters) -> float:
    r"""Flow the swash-plate control needs, eq. (A.4): :math:`Q_{DC} = V_{DC} / \Delta t_{min}`, m^3/s."""
    return cylinder.swept_volume_m3 / charge_pump.full_swing_time_s


def charge_pump_speed_rpm(cylinder: ControlCylinderParameters, charge_pump: ChargePumpParameters) -> float:
    r"""Charge pump speed for that flow, eq. (A.5): :math:`n_{CP} = Q_{DC} / (V_{CP}\eta_{vol})`, rev/min."""
    flow = control_flow_m3_s(cylinder, charge_pump)
    return 60.0 * flow / (charge_pump.displacement_m3_rev * charge_pump.volumetric_efficiency)


@dataclass(frozen=True)
class SwashPlateInputs:
    """One step's beta command and measured beta."""

    beta_command: float
    beta_measured: float
    input_age_s: float  # age of the older of the two messages

    @classmethod
    def from_messages(cls, messages: Mapping[str, Any], input_age_s: float) -> SwashPlateInputs:
        """From the messages (or objects with their fields) of the node's inputs by their names in
        dcsteer_common.streams.NODE_STREAMS: command, pump; NaN for a None."""
        command, pump = messages["command"], messages["pump"]
        return cls(
            beta_command=command.beta if command else math.nan,
            beta_measured=pump.beta if pump else math.nan,
            input_age_s=input_age_s,
        )


@dataclass(frozen=True)
class SwashPlateOutput:
    """The valve voltage (/pump/valve_command) and the charge pump speed (/pump/charge_pump_command)."""

    valve_voltage_v: float
    beta_reference: float  # command after the stroke and rate limits
    saturated: bool
    charge_pump_speed_rpm: float
    inputs_valid: bool
    fault: InputFault
    held_count: int


class SwashPlateController:
    r"""PI control of the swash-plate angle with deadband inverse, stroke and rate limits.

    .. math::

        \beta_r &= \text{rate-limit}_{\dot\beta_{max}}(\operatorname{sat}_{\beta_{max}}(\beta_{cmd})), \quad
        e = \beta_r - \beta \\
        v_{lin} &= K_p\left(e + \frac{1}{T_i}\int e\,dt\right), \quad K_p = \omega_b / K_\beta \\
        v &= \operatorname{sat}_{v_{max}}\left(v_{lin} + v_{db}\,
             \operatorname{sat}_1\!\left(\frac{v_{lin}}{K_p e_{blend}}\right)\right)

    With the valve much faster than :math:`\omega_b`
    (:math:`\omega_b \le \omega_{sv}/4`, checked at start), the loop is
    :math:`K_p K_\beta/s = \omega_b/s` near crossover, so beta follows its
    reference about like :math:`\omega_b/(s + \omega_b)`: 63 % of a step in
    :math:`1/\omega_b`. The valve's lag (16 deg at 125 rad/s for
    :math:`\omega_{sv}` = 628 rad/s) and the PI zero at
    :math:`1/T_i \ll \omega_b` (it removes a constant swash-plate moment)
    raise :math:`|T(j\omega_b)|` to about 0.9, so the -3 dB bandwidth is
    above :math:`\omega_b` (about :math:`1.6\,\omega_b`) without a resonant peak. The
    deadband inverse adds the overlap voltage in the direction of the
    correction, ramped over :math:`e_{blend}` so it does not chatter at
    zero error. The control cylinder's limits: the reference is kept to
    :math:`\pm\beta_{max}` (the stroke) and to the rate the charge flow
    supports (:math:`2/\Delta t_{min}`, A.4), and the integrator stops while
    the voltage is saturated or the cylinder sits at an end in the
    direction of the error.

    Bad inputs command 0 V, not the last voltage: the control cylinder
    integrates the valve flow, so a held voltage would drive the swash plate
    to its stop, while 0 V leaves it where it is.

    Parameters
    ----------
    parameters : SwashPlateParameters
    limits : SteeringLimits
        ``beta_max``, ``valve_voltage_max_v``, ``input_timeout_s``.
    """

    def __init__(self, parameters: SwashPlateParameters, limits: SteeringLimits) -> None:
        self._p = parameters
        self._limits = limits
        self._kp = parameters.proportional_gain_v
        self._charge_pump_speed_rpm = charge_pump_speed_rpm(parameters.control_cylinder, parameters.charge_pump)
        self._reference: float | None = None
        self._integral_v = 0.0
        fallback = SwashPlateOutput(0.0, 0.0, False, self._charge_pump_speed_rpm, False, InputFault.NONE, 0)
        self._last = LastSafeOutput(fallback)

    def reset(self) -> None:
        """Empty integrator; the next reference starts from the measured beta."""
        self._reference = None
        self._integral_v = 0.0
        self._last.reset()

    @staticmethod
    def output_messages(inputs: SwashPlateInputs, out: SwashPlateOutput) -> dict[str, dict[str, Any]]:
        """The fields of the node's output messages of one step, by topic."""
        return {"pump/valve_command": {"voltage_v": out.valve_voltage_v},
                "pump/charge_pump_command": {"speed_rpm": out.charge_pump_speed_rpm}}

    def update(self, inputs: SwashPlateInputs, dt_s: float) -> SwashPlateOutput:
        """One control step of ``dt_s`` seconds."""
        fault = input_fault(inputs, self._limits.input_timeout_s, dt_s)
        if fault is not InputFault.NONE:
            return self._last.hold(fault)
        target, _ = saturate(inputs.beta_command, self._limits.beta_max)
        previous = inputs.beta_measured if self._reference is None else self._reference
        change, _ = saturate(target - previous, self._p.beta_rate_max_1_s * dt_s)
        reference = previous + change
        error = reference - inputs.beta_measured
        linear_v = self._kp * error + self._integral_v
        blend = max(-1.0, min(1.0, linear_v / (self._kp * self._p.deadband_blend_beta)))
        voltage, saturated = saturate(linear_v + self._p.valve.deadband_v * blend, self._limits.valve_voltage_max_v)
        at_stop = abs(inputs.beta_measured) >= 1.0 and error * inputs.beta_measured > 0.0
        winding_up = saturated and error * voltage > 0.0
        if not (at_stop or winding_up):
            self._integral_v, _ = saturate(
                self._integral_v + self._kp * error * dt_s / self._p.integral_time_s, self._limits.valve_voltage_max_v
            )
        self._reference = reference
        output = SwashPlateOutput(
            voltage, reference, saturated, self._charge_pump_speed_rpm, True, InputFault.NONE, self._last.held_count
        )
        if not all_finite(output):
            return self._last.hold(InputFault.OUTPUT_NOT_FINITE)
        self._last.remember(output, valve_voltage_v=0.0, saturated=False)
        return output


class ValveCylinderModel:
    """The valve (4.11) and control cylinder (4.13) as a plant, for tuning and tests.

    Semi-implicit Euler with sub-steps of at most a tenth of the valve's
    period; beta stops at -1 and 1 (the cylinder's ends).

    Parameters
    ----------
    parameters : SwashPlateParameters
        Its ``valve`` and ``control_cylinder``.
    beta_initial : float
        Swash-plate angle at the start.
    """

    def __init__(self, parameters: SwashPlateParameters, beta_initial: float) -> None:
        self._valve = parameters.valve
        self._beta_rate_per_volt = parameters.control_cylinder.beta_rate_per_volt(parameters.valve)
        self._max_substep_s = 0.1 / parameters.valve.natural_frequency_rad_s
        self.spool_v = 0.0
        self.spool_rate_v_s = 0.0
        self.beta = beta_initial

    def step(self, voltage_v: float, dt_s: float) -> float:
        """Advance ``dt_s`` with the valve voltage held; return beta."""
        w, zeta, deadband = self._valve.natural_frequency_rad_s, self._valve.damping_ratio, self._valve.deadband_v
        substeps = max(1, math.ceil(dt_s / self._max_substep_s))
        h = dt_s / substeps
        for _ in range(substeps):
            accel = w * w * (voltage_v - self.spool_v) - 2.0 * zeta * w * self.spool_rate_v_s
            self.spool_rate_v_s += h * accel
            self.spool_v += h * self.spool_rate_v_s
            open_v = math.copysign(max(abs(self.spool_v) - deadband, 0.0), self.spool_v)
            self.beta = max(-1.0, min(1.0, self.beta + h * self._beta_rate_per_volt * open_v))
        return self.beta
