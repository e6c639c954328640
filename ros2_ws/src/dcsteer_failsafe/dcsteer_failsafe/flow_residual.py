r"""The piston's motion against the pump's flow: a residual of the position sensor and the oil path (chapter 4).

The continuity of the high-pressure chamber (4.7-4.10, equal areas
:math:`A_A = A_B = A`), with B the high side,

.. math::

    A\dot x = \beta V_d n - G\,(p_B - p_A) - C_{H,B}(x)\,\dot p_B - Q_{r,B},
    \qquad C_{H,B}(x) = (V_{mid} + A x)/K,
    \qquad Q_{r,B} = G_r \max(0,\, p_B - p_c - \Delta p_r)

(A the high side: :math:`+ C_{H,A}(x)\dot p_A + Q_{r,A}`, :math:`C_{H,A} = (V_{mid} - A x)/K`),
holds the pump's ideal flow (4.1, :math:`n` in rev/s), its laminar leakage and
the cylinder's internal one lumped in :math:`G` (the linear terms of 4.4), the
oil's compression (4.8, 4.10) and the high-pressure relief into the charge
gallery (4.7's :math:`Q_r`, at :math:`\Delta p_r` over the charge pressure
:math:`p_c`). The low side is not used: its check valve holds it at the charge
pressure by a flow that no sensor sees. Every quantity on the right is
measured (the swash-plate potentiometer, the pump speed, the chamber and charge
pressures, the position), so the right side predicts the piston's velocity
from the flow. The position sensor's own output filter (a first-order lag, its
90 % settling time) is applied to the prediction, so that both describe the
reading.

The residual is the reading's motion that the prediction does not explain,
forgotten over ``horizon_s`` and smoothed at ``cutoff_rad_s``:

.. math::

    q_k = e^{-\Delta t / T_h} q_{k-1} + (x_k - x_{k-1}) - \hat{\dot x}_k \Delta t,
    \qquad r_k = r_{k-1} + (1 - e^{-\omega_c \Delta t})(q_k - r_{k-1})

in metres: a constant velocity error :math:`e` settles at :math:`e T_h`. The
reading enters by its increments, not its difference quotient, so its noise
and quantization stay the size they are in metres rather than growing with
the control rate. A position sensor that sticks, drifts or jumps makes it
grow; a stuck swash plate does not, because the potentiometer reads where the
plate is.

**The threshold follows the model's uncertainty** (an adaptive threshold):
the bound of the predicted velocity's error,

.. math::

    b_k = e_0 + \frac{\Delta G\,|p_B - p_A| + \epsilon_\beta V_d n
          + \kappa_C\,|\mathrm{LPF}(C_H(x)\,\dot p)_{high}|}{A}
          \; [+\, G_r\,\delta p / A \text{ while the relief may be open}],

(the high chamber's compression flow smoothed at :math:`\omega_c`, since the
pressures' noise, differentiated, is no flow; :math:`\delta p` the pressure
transducers' error, which a stiff relief turns into tens of mm/s) goes
through the residual's own filters, and a floor for the reading's noise and
quantization is added: :math:`\theta_k = r_{floor} + \mathrm{LPF}(\sum
e^{-(k-j)\Delta t/T_h} b_j \Delta t)`. A worn pump that leaks four times the
nominal at 200 bar is no fault; a drifting sensor on the straight, where the
pressures are low, is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dcsteer_common.spec import quantity


@dataclass(frozen=True)
class FlowResidualParameters:
    """The supervisor's model of the steering circuit (node key ``failsafe_supervisor.flow``) and its residual."""

    pump_displacement_m3_rev: float = quantity(1e-7, 1e-3, "m^3/rev", "V_d of eq. 4.1")
    piston_area_m2: float = quantity(1e-5, 0.1, "m^2", "A of the cylinder (A_A = A_B)")
    leakage_m3_s_pa: float = quantity(0.0, 1e-9, "m^3/(s Pa)", "G: the pump's laminar leakage (4.4) plus the "
                                      "cylinder's internal leakage, port to port")
    chamber_volume_m3: float = quantity(0.0, 0.01, "m^3", "V_mid: a chamber's oil at mid-stroke with its port, "
                                        "dead and line volume (4.8, 4.10)")
    bulk_modulus_pa: float = quantity(1e8, 1e10, "Pa", "K: the oil's effective bulk modulus (4.8)")
    relief_above_charge_pa: float = quantity(1e6, 1e8, "Pa", "Delta p_r: the high-pressure relief opens this far "
                                             "over the charge pressure")
    relief_conductance_m3_s_pa: float = quantity(0.0, 1e-7, "m^3/(s Pa)", "G_r: the relief's flow per Pa over its "
                                                 "setting")
    position_settling_s: float = quantity(0.0, 10.0, "s", "90 % settling time of the position sensor's output "
                                          "filter (0: none)")
    horizon_s: float = quantity(0.01, 60.0, "s", "T_h: the residual forgets unexplained motion over this")
    cutoff_rad_s: float = quantity(0.1, 1000.0, "rad/s", "omega_c: low-pass of the residual")
    velocity_uncertainty_m_s: float = quantity(0.0, 1.0, "m/s", "e_0: the velocity error of what the model "
                                               "leaves out, at any pressure")
    leakage_uncertainty_m3_s_pa: float = quantity(0.0, 1e-9, "m^3/(s Pa)", "Delta G: how far the leakage may be "
                                                  "from leakage_m3_s_pa")
    beta_uncertainty: float = quantity(0.0, 0.5, "1", "epsilon_beta: the swash-plate reading's error, a share "
                                       "of full displacement")
    compression_uncertainty: float = quantity(0.0, 10.0, "1", "kappa_C: the compression flow's relative error "
                                              "(the bulk modulus)")
    pressure_uncertainty_pa: float = quantity(0.0, 1e7, "Pa", "delta p: the error of a pressure difference of "
                                              "two transducers")
    residual_floor_m: float = quantity(0.0, 0.1, "m", "r_floor: the reading's noise and quantization")


@dataclass(frozen=True)
class FlowReadings:
    """One step's readings of the circuit; NaN for what is missing."""

    position_m: float  # /actuator/state
    beta: float  # /pump/state: the swash-plate potentiometer
    pump_speed_rpm: float  # /pump/state
    pressure_a_pa: float  # /actuator/state
    pressure_b_pa: float  # /actuator/state
    charge_pressure_pa: float  # /pump/state
    stamp_s: float = math.nan  # /actuator/state's stamp: when position and pressures were sampled


class FlowResidual:
    """The residual above; ``reset()``, then ``update(...)`` every control step.

    Parameters
    ----------
    parameters : FlowResidualParameters
    """

    def __init__(self, parameters: FlowResidualParameters) -> None:
        self._p = parameters
        self._time_constant_s = parameters.position_settling_s / math.log(10.0)
        self.reset()

    def reset(self) -> None:
        """Nothing seen: the next sample only starts it."""
        self._last: FlowReadings | None = None
        self._gap_s = 0.0  # time of the calls since the last sample, s
        self._settling_s = 0.0  # the prediction's lag still settling: the residual held at 0 meanwhile, s
        self._predicted_m_s = math.nan
        self._forgetting = 0.0
        self._residual_m = 0.0
        self._bound_forgetting = 0.0
        self._bound_m = 0.0
        self._compression_m3_s = 0.0

    def _restart(self, readings: FlowReadings) -> None:
        """Start afresh from ``readings``: the lag of a prediction begun on a moving piston is not the
        reading's, so nothing is judged for five of the sensor's time constants."""
        self.reset()
        self._last = readings
        self._settling_s = 5.0 * self._time_constant_s

    @property
    def residual_m(self) -> float:
        """:math:`r_k`, m."""
        return self._residual_m

    @property
    def threshold_m(self) -> float:
        """:math:`\\theta_k`, m."""
        return self._p.residual_floor_m + self._bound_m

    @property
    def exceeded(self) -> bool:
        """:math:`|r_k| > \\theta_k`: the motion is not the flow's, whatever the model's uncertainty."""
        return abs(self._residual_m) > self.threshold_m

    def update(self, readings: FlowReadings, dt_s: float) -> float:
        """One call ``dt_s`` seconds after the last; the residual, m.

        A sample is judged over the time since the one before: its stamps' difference where both have one
        (a real-time call that comes late judges the motion of the samples it sees over their own time, and
        one that sees the same sample again changes nothing), else the calls' time. Missing readings (NaN)
        are bridged: the next sample's motion is judged over the gap; a gap longer than ``horizon_s``, or a
        prediction that is not finite, starts it afresh.
        """
        p = self._p
        position_m, beta, pump_speed_rpm = readings.position_m, readings.beta, readings.pump_speed_rpm
        pressure_a_pa, pressure_b_pa = readings.pressure_a_pa, readings.pressure_b_pa
        if not all(math.isfinite(v) for v in (position_m, beta, pump_speed_rpm, pressure_a_pa, pressure_b_pa,
                                              readings.charge_pressure_pa)):
            self._gap_s += dt_s
            return self._residual_m
        last, step_s, self._gap_s = self._last, self._gap_s + dt_s, 0.0
        if last is not None and math.isfinite(readings.stamp_s) and math.isfinite(last.stamp_s):
            if readings.stamp_s <= last.stamp_s:
                return self._residual_m
            step_s = readings.stamp_s - last.stamp_s
        if last is None or step_s > p.horizon_s:
            self._restart(readings)
            return self._residual_m
        self._last = readings
        area = p.piston_area_m2
        # The high chamber's compression and relief flows, signed as they add to the piston's flow.
        high_is_b = pressure_b_pa >= pressure_a_pa
        sign = -1.0 if high_is_b else 1.0
        if high_is_b:
            compression_m3_s = -(p.chamber_volume_m3 + area * position_m) * (pressure_b_pa - last.pressure_b_pa)
        else:
            compression_m3_s = (p.chamber_volume_m3 - area * position_m) * (pressure_a_pa - last.pressure_a_pa)
        compression_m3_s /= p.bulk_modulus_pa * step_s
        over_relief_pa = max(pressure_a_pa, pressure_b_pa) - readings.charge_pressure_pa - p.relief_above_charge_pa
        relief_m3_s = sign * p.relief_conductance_m3_s_pa * max(0.0, over_relief_pa)
        ideal_m3_s = p.pump_displacement_m3_rev * pump_speed_rpm / 60.0
        difference_pa = pressure_b_pa - pressure_a_pa
        velocity_m_s = (beta * ideal_m3_s - p.leakage_m3_s_pa * difference_pa + compression_m3_s
                        + relief_m3_s) / area
        if not math.isfinite(velocity_m_s):
            self._restart(readings)
            return self._residual_m
        # The bound takes the compression flow smoothed: the pressures' noise, differentiated, is no flow.
        forget, smooth = math.exp(-step_s / p.horizon_s), 1.0 - math.exp(-p.cutoff_rad_s * step_s)
        self._compression_m3_s += smooth * (compression_m3_s - self._compression_m3_s)
        bound_m_s = p.velocity_uncertainty_m_s + (p.leakage_uncertainty_m3_s_pa * abs(difference_pa)
                                                  + p.beta_uncertainty * abs(ideal_m3_s)
                                                  + p.compression_uncertainty * abs(self._compression_m3_s)) / area
        if over_relief_pa > -p.pressure_uncertainty_pa:
            bound_m_s += p.relief_conductance_m3_s_pa * p.pressure_uncertainty_pa / area
        if math.isnan(self._predicted_m_s) or self._time_constant_s == 0.0:
            self._predicted_m_s = velocity_m_s
        else:
            self._predicted_m_s += (1.0 - math.exp(-step_s / self._time_constant_s)) * (
                velocity_m_s - self._predicted_m_s)
        if self._settling_s > 0.0:
            self._settling_s -= step_s
            return self._residual_m
        self._forgetting = self._forgetting * forget + (position_m - last.position_m) - self._predicted_m_s * step_s
        self._residual_m += smooth * (self._forgetting - self._residual_m)
        self._bound_forgetting = self._bound_forgetting * forget + bound_m_s * step_s
        self._bound_m += smooth * (self._bound_forgetting - self._bound_m)
        return self._residual_m
