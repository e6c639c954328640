"""Closed-circuit pressure build-up and steering actuator mechanics, solved together.

Pressures (4.7-4.10) and piston motion (4.16) are one stiff system: the
check valves alone have time constants of tens of microseconds against a
1 ms control period. They are integrated by BDF2 (backward Euler on the
first step and after a stick), with every valve a piecewise-linear
conductance whose branch is found by re-solving until it is consistent:

.. math::

    C_{H,A}\\dot p_A &= -Q_p + A_A\\dot x - Q_{s,i} - Q_{r,A} + Q_{ch,A} + Q_{cav,A} - Q_{burst,A}\\\\
    C_{H,B}\\dot p_B &= \\phantom{-}Q_p - A_B\\dot x + Q_{s,i} - Q_{r,B} + Q_{ch,B} + Q_{cav,B} - Q_{burst,B}\\\\
    C_c\\dot p_c &= Q_{cp} - Q_{sv} - Q_{r,c} - Q_{ch,A} - Q_{ch,B} + Q_{cav,c}\\\\
    m_{eq}\\ddot x &= -b\\dot x - F_f - A_A p_A + A_B p_B + F_{ext} + F_{stop}

with :math:`C_{H,A} = ((H/2 - x)A_A + V_{dead} + V_{L,A})/K` (4.8) and
:math:`C_{H,B}` likewise (4.10). The pump delivers :math:`Q_p` from port A
to port B, so :math:`\\beta > 0` moves the piston to positive :math:`x`, the
sign of (5.8). The four unknowns of the step are reduced to the piston
velocity: the pressures are affine in it, and the momentum balance becomes
:math:`M v = R + F_f`. Coulomb friction is then the set-valued law of
implicit time stepping: the piston sticks (:math:`v = 0`) while
:math:`|R|` stays below the breakaway force, otherwise it slides with
:math:`F_f = F_c \\operatorname{sign}(R)`. There is no sign() chatter, and a
load below breakaway holds the piston exactly.
"""

from __future__ import annotations

from dcsteer_plant.parameters import ActuatorParameters, ChargeParameters, CircuitParameters

_MAX_BRANCH_ITERATIONS = 6


class SteeringCylinder:
    """Chamber, charge line and piston states of the steering actuator."""

    def __init__(
        self,
        actuator: ActuatorParameters,
        circuit: CircuitParameters,
        charge: ChargeParameters,
        equivalent_mass_kg: float,
    ) -> None:
        self.actuator = actuator
        self.circuit = circuit
        self.charge = charge
        self.equivalent_mass_kg = equivalent_mass_kg
        self.area_a_m2 = actuator.area_a_m2
        self.area_b_m2 = actuator.area_b_m2
        self.half_stroke_m = 0.5 * actuator.stroke_m
        self.tank_pa = circuit.tank_pressure_pa
        self.relief_pa = circuit.tank_pressure_pa + circuit.relief_above_tank_pa
        self.charge_relief_pa = circuit.tank_pressure_pa + charge.relief_above_tank_pa
        self.charge_capacitance_m3_pa = charge.line_volume_m3 / circuit.bulk_modulus_pa
        self.reset(0.0)

    def reset(self, position_m: float) -> None:
        """Piston at rest at ``position_m``, all volumes at charge pressure."""
        self.position_m = position_m
        self.velocity_m_s = 0.0
        self.pressure_a_pa = self.charge_relief_pa
        self.pressure_b_pa = self.charge_relief_pa
        self.pressure_charge_pa = self.charge_relief_pa
        self.stuck = True
        self._history: tuple[float, float, float, float, float, float] | None = None
        self.pump_flow_m3_s = 0.0
        self.relief_flow_m3_s = 0.0
        self.leakage_flow_m3_s = 0.0

    def capacitances(self, position_m: float) -> tuple[float, float]:
        """:math:`C_{H,A}, C_{H,B}` at ``position_m`` (4.8, 4.10), m^3/Pa."""
        a = self.actuator
        half = self.half_stroke_m
        x = min(half, max(-half, position_m))
        volume_a = (half - x) * self.area_a_m2 + a.dead_volume_m3 + a.line_volume_a_m3
        volume_b = (half + x) * self.area_b_m2 + a.dead_volume_m3 + a.line_volume_b_m3
        return volume_a / self.circuit.bulk_modulus_pa, volume_b / self.circuit.bulk_modulus_pa

    def step(
        self,
        step_s: float,
        *,
        pump_flow_m3_s: float,
        pump_conductance_m3_s_pa: float,
        charge_flow_m3_s: float,
        control_flow_m3_s: float,
        external_force_n: float,
        external_stiffness_n_m: float,
        external_damping_n_s_m: float,
        burst_a: bool,
        burst_b: bool,
    ) -> None:
        """Advance one step.

        ``pump_flow_m3_s`` is the pump's effective flow A to B at the present
        pressure difference and ``pump_conductance_m3_s_pa`` its slope, so the
        pump leakage is implicit too. The external force (load, clutch) is
        linearized as ``F + k (x_k - x) - c v``.
        """
        act, cir, chg = self.actuator, self.circuit, self.charge
        x_k, v_k = self.position_m, self.velocity_m_s
        pa_k, pb_k, pc_k = self.pressure_a_pa, self.pressure_b_pa, self.pressure_charge_pa
        history = self._history
        if history is not None and history[0] == step_s:
            # BDF2 written as backward Euler of step 2h/3 from the extrapolated point.
            h = step_s * (2.0 / 3.0)
            _, x_p, v_p, pa_p, pb_p, pc_p = history
            x_s = (4.0 * x_k - x_p) / 3.0
            v_s = (4.0 * v_k - v_p) / 3.0
            pa_s = (4.0 * pa_k - pa_p) / 3.0
            pb_s = (4.0 * pb_k - pb_p) / 3.0
            pc_s = (4.0 * pc_k - pc_p) / 3.0
        else:
            h = step_s
            x_s, v_s, pa_s, pb_s, pc_s = x_k, v_k, pa_k, pb_k, pc_k
        cap_a, cap_b = self.capacitances(x_k)
        area_a, area_b = self.area_a_m2, self.area_b_m2
        tank = self.tank_pa
        g_leak = act.internal_leakage_m3_s_pa + pump_conductance_m3_s_pa
        dp_k = pb_k - pa_k
        # Pump flow at the new pressures: Q_p = q0 - g_pump (dp - dp_k); q_const = q0 + g_pump dp_k.
        q_const = pump_flow_m3_s + pump_conductance_m3_s_pa * dp_k
        g_relief, g_check, g_cav = (
            cir.relief_conductance_m3_s_pa,
            chg.check_conductance_m3_s_pa,
            cir.cavitation_conductance_m3_s_pa,
        )
        g_burst = cir.hose_burst_conductance_m3_s_pa
        crack = chg.check_cracking_pa
        mass = self.equivalent_mass_kg
        limit = self.half_stroke_m
        stiff_stop, damp_stop = act.end_stop_stiffness_n_m, act.end_stop_damping_n_s_m
        breakaway = act.breakaway_friction_n if self.stuck else act.coulomb_friction_n
        pa, pb, pc, x_new = pa_k, pb_k, pc_k, x_k
        v = 0.0
        stuck = False
        for _ in range(_MAX_BRANCH_ITERATIONS):
            relief_a, relief_b = pa > self.relief_pa, pb > self.relief_pa
            check_a, check_b = pc - pa > crack, pc - pb > crack
            cav_a, cav_b, cav_c = pa < tank, pb < tank, pc < tank
            relief_c = pc > self.charge_relief_pa
            stop_high, stop_low = x_new > limit, x_new < -limit
            # Symmetric conductance matrix of (p_A, p_B, p_c) and the two right-hand sides.
            a11 = cap_a / h + g_leak
            a22 = cap_b / h + g_leak
            a33 = self.charge_capacitance_m3_pa / h
            a12 = -g_leak
            a13 = 0.0
            a23 = 0.0
            r1 = cap_a / h * pa_s - q_const
            r2 = cap_b / h * pb_s + q_const
            r3 = self.charge_capacitance_m3_pa / h * pc_s + charge_flow_m3_s - control_flow_m3_s
            if relief_a:
                a11 += g_relief
                r1 += g_relief * self.relief_pa
            if relief_b:
                a22 += g_relief
                r2 += g_relief * self.relief_pa
            if check_a:
                a11 += g_check
                a33 += g_check
                a13 -= g_check
                r1 -= g_check * crack
                r3 += g_check * crack
            if check_b:
                a22 += g_check
                a33 += g_check
                a23 -= g_check
                r2 -= g_check * crack
                r3 += g_check * crack
            if cav_a:
                a11 += g_cav
                r1 += g_cav * tank
            if cav_b:
                a22 += g_cav
                r2 += g_cav * tank
            if cav_c:
                a33 += g_cav
                r3 += g_cav * tank
            if relief_c:
                a33 += chg.relief_conductance_m3_s_pa
                r3 += chg.relief_conductance_m3_s_pa * self.charge_relief_pa
            if burst_a:
                a11 += g_burst
                r1 += g_burst * tank
            if burst_b:
                a22 += g_burst
                r2 += g_burst * tank
            c11 = a22 * a33 - a23 * a23
            c12 = a13 * a23 - a12 * a33
            c13 = a12 * a23 - a13 * a22
            c22 = a11 * a33 - a13 * a13
            c23 = a12 * a13 - a11 * a23
            c33 = a11 * a22 - a12 * a12
            inv_det = 1.0 / (a11 * c11 + a12 * c12 + a13 * c13)
            # p = p0 + p1 v with M p0 = r and M p1 = (A_A, -A_B, 0).
            p0a = (c11 * r1 + c12 * r2 + c13 * r3) * inv_det
            p0b = (c12 * r1 + c22 * r2 + c23 * r3) * inv_det
            p0c = (c13 * r1 + c23 * r2 + c33 * r3) * inv_det
            p1a = (c11 * area_a - c12 * area_b) * inv_det
            p1b = (c12 * area_a - c22 * area_b) * inv_det
            p1c = (c13 * area_a - c23 * area_b) * inv_det
            m_eff = (
                mass / h
                + act.viscous_damping_n_s_m
                + external_damping_n_s_m
                + external_stiffness_n_m * h
                + area_a * p1a
                - area_b * p1b
            )
            rest = (
                mass / h * v_s - area_a * p0a + area_b * p0b + external_force_n - external_stiffness_n_m * (x_s - x_k)
            )
            if stop_high:
                m_eff += stiff_stop * h + damp_stop
                rest -= stiff_stop * (x_s - limit)
            elif stop_low:
                m_eff += stiff_stop * h + damp_stop
                rest -= stiff_stop * (x_s + limit)
            if abs(rest) <= breakaway:
                v, stuck = 0.0, True
                x_new = x_k
            else:
                v = (rest - (act.coulomb_friction_n if rest > 0.0 else -act.coulomb_friction_n)) / m_eff
                stuck = False
                x_new = x_s + h * v
            pa, pb, pc = p0a + p1a * v, p0b + p1b * v, p0c + p1c * v
            if (
                relief_a == (pa > self.relief_pa)
                and relief_b == (pb > self.relief_pa)
                and check_a == (pc - pa > crack)
                and check_b == (pc - pb > crack)
                and cav_a == (pa < tank)
                and cav_b == (pb < tank)
                and cav_c == (pc < tank)
                and relief_c == (pc > self.charge_relief_pa)
                and stop_high == (x_new > limit)
                and stop_low == (x_new < -limit)
            ):
                break
        # Absolute pressure never below tank, whatever the last branch iteration left.
        pa, pb, pc = max(pa, tank), max(pb, tank), max(pc, tank)
        self._history = None if stuck else (step_s, x_k, v_k, pa_k, pb_k, pc_k)
        self.stuck = stuck
        self.position_m, self.velocity_m_s = x_new, v
        self.pressure_a_pa, self.pressure_b_pa, self.pressure_charge_pa = pa, pb, pc
        self.pump_flow_m3_s = q_const - pump_conductance_m3_s_pa * (pb - pa)
        self.leakage_flow_m3_s = act.internal_leakage_m3_s_pa * (pa - pb)
        self.relief_flow_m3_s = g_relief * (max(0.0, pa - self.relief_pa) + max(0.0, pb - self.relief_pa))
