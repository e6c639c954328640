"""Swash-plate control: proportional valve (4.11), valve flow (4.12), control cylinder (4.13)."""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from dcsteer_plant.truck_parameters import SwashPlateParameters

#: Table 7.4: the proportional valve takes -10..10 V.
VALVE_VOLTAGE_MAX_V = 10.0


class SwashPlate:
    """Valve spool and normalized swash-plate angle.

    The valve is the second-order system

    .. math:: Y_{sv}(s) = \\frac{D_{sv}\\omega_{sv}^2}{s^2 + 2\\zeta_{sv}\\omega_{sv}s + \\omega_{sv}^2} V_{sv}(s)

    discretized exactly for a voltage held over the step (zero-order hold), so
    it is exact at any step. The control cylinder integrates the linearized
    valve flow (4.12, 4.13) against the centering springs,

    .. math::

        \\dot\\beta = \\frac{1}{A_c H_c / 2}\\left(C_Q s_p \\frac{\\mathrm{dz}_o(y_{sv})}{1 - o}
        - C_{Q,P} P_L\\right),\\qquad P_L = P_{spring}\\,\\beta,

    implicitly in :math:`\\beta`, limited to -1..1. The stroke :math:`H_c`
    spans :math:`\\beta = -1 \\dots 1`, as appendix A.1.3 sizes it (the whole
    volume :math:`A_c H_c` for a -100 % to +100 % swing), so
    :math:`\\beta = 2 x_c / H_c`; (4.13) as printed, :math:`\\beta = x_c/H_c`,
    would need twice the stroke. :math:`\\mathrm{dz}_o` is the spool overlap
    :math:`o` (no flow while :math:`|y_{sv}| \\le o`), scaled so that
    :math:`C_Q` stays the flow at full spool. :math:`s_p` scales the flow
    gain with the square root of the available charge pressure (no charge
    pressure, no control flow).

    A parked valve is driven by the truck's I/O module to hold the plate at
    neutral: the voltage that, past the overlap, gives
    :math:`\\dot\\beta = -\\beta/\\tau_n` at full charge pressure
    (``neutral_return_time_s``), limited to the valve's range. A stuck spool
    or plate defeats it, as it defeats the controller.
    """

    def __init__(self, params: SwashPlateParameters) -> None:
        self.params = params
        self.control_area_m2 = math.pi / 4.0 * params.control_bore_m**2
        self.control_volume_m3 = self.control_area_m2 * params.control_stroke_m
        # Control volume per unit beta: the stroke spans beta -1..1 (appendix A.1.3).
        self._volume_per_beta_m3 = 0.5 * self.control_volume_m3
        # Flow of the valve's pressure loss at full swing, and the centering rate it gives beta (4.12, 4.13).
        self._spring_flow_m3_s = params.valve_pressure_gain_m3_s_pa * params.spring_pressure_full_pa
        self._spring_rate_1_s = self._spring_flow_m3_s / self._volume_per_beta_m3
        self._open_spool_scale = 1.0 / (1.0 - params.valve_overlap_fraction)
        # Volts per unit beta, past the overlap, for beta' = -beta / tau_n at full supply (the plate's rate per
        # volt is C_Q D_sv scale / V_beta).
        rate_per_volt_1_s = (params.valve_flow_gain_m3_s * params.valve_gain_1_v * self._open_spool_scale
                             / self._volume_per_beta_m3)
        self._neutral_gain_v = 1.0 / (params.neutral_return_time_s * rate_per_volt_1_s)
        self._overlap_v = params.valve_overlap_fraction / params.valve_gain_1_v
        self._discrete_step_s = -1.0
        self._phi = (1.0, 0.0, 0.0, 1.0)
        self._gamma = (0.0, 0.0)
        self.spool = 0.0
        self.spool_rate_1_s = 0.0
        self.beta = 0.0
        self.control_flow_m3_s = 0.0

    def reset(self) -> None:
        """Spool and swash plate centred."""
        self.spool = 0.0
        self.spool_rate_1_s = 0.0
        self.beta = 0.0
        self.control_flow_m3_s = 0.0

    def _discretize(self, step_s: float) -> None:
        p = self.params
        w = p.valve_natural_frequency_rad_s
        system = np.array(
            [[0.0, 1.0, 0.0], [-w * w, -2.0 * p.valve_damping_ratio * w, p.valve_gain_1_v * w * w], [0.0, 0.0, 0.0]]
        )
        # Python floats, not numpy scalars: every state downstream would otherwise be a slow np.float64.
        transition = expm(system * step_s).tolist()
        self._phi = (transition[0][0], transition[0][1], transition[1][0], transition[1][1])
        self._gamma = (transition[0][2], transition[1][2])
        self._discrete_step_s = step_s

    def neutral_voltage_v(self) -> float:
        """What the I/O module puts on a parked valve now: the plate driven to neutral (0 V at neutral)."""
        if self.beta == 0.0:
            return 0.0
        voltage_v = -math.copysign(self._overlap_v, self.beta) - self._neutral_gain_v * self.beta
        return min(VALVE_VOLTAGE_MAX_V, max(-VALVE_VOLTAGE_MAX_V, voltage_v))

    def step(
        self, step_s: float, voltage_v: float, supply_fraction: float, valve_stuck: bool, plate_stuck: bool
    ) -> None:
        """Advance by ``step_s`` with the valve voltage held; ``supply_fraction`` in 0..1."""
        if step_s != self._discrete_step_s:
            self._discretize(step_s)
        old_spool = self.spool
        if not valve_stuck:
            f00, f01, f10, f11 = self._phi
            g0, g1 = self._gamma
            y, dy = self.spool, self.spool_rate_1_s
            self.spool = f00 * y + f01 * dy + g0 * voltage_v
            self.spool_rate_1_s = f10 * y + f11 * dy + g1 * voltage_v
        else:
            self.spool_rate_1_s = 0.0
        if plate_stuck:
            self.control_flow_m3_s = 0.0
            return
        p = self.params
        mean_spool = 0.5 * (old_spool + self.spool)
        open_spool = math.copysign(max(abs(mean_spool) - p.valve_overlap_fraction, 0.0), mean_spool)
        gain = p.valve_flow_gain_m3_s * math.sqrt(supply_fraction) * self._open_spool_scale / self._volume_per_beta_m3
        new_beta = (self.beta + step_s * gain * open_spool) / (1.0 + step_s * self._spring_rate_1_s)
        new_beta = min(1.0, max(-1.0, new_beta))
        # The charge circuit supplies the swept volume and the valve's pressure loss.
        self.control_flow_m3_s = self._volume_per_beta_m3 * abs(
            new_beta - self.beta
        ) / step_s + self._spring_flow_m3_s * abs(new_beta)
        self.beta = new_beta
