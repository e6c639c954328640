"""Closed-circuit pressure build-up and steering actuator mechanics, solved together.

Pressures (4.7-4.10) and piston motion (4.16) are one stiff system: the
check valves alone have time constants of tens of microseconds against a
1 ms control period. They are integrated by BDF2 (backward Euler on the
first step and after a stick), with every valve a piecewise-linear
conductance whose branch is found by re-solving until it is consistent
(at most ``_MAX_BRANCH_ITERATIONS`` solves):

.. math::

    C_{H,A}\\dot p_A &= -Q_p + A_A\\dot x - Q_{s,i} - Q_{by} - Q_{r,A} + Q_{ch,A} + Q_{cav,A} - Q_{burst,A}\\\\
    C_{H,B}\\dot p_B &= \\phantom{-}Q_p - A_B\\dot x + Q_{s,i} + Q_{by} - Q_{r,B} + Q_{ch,B} + Q_{cav,B}
                        - Q_{burst,B}\\\\
    C_c\\dot p_c &= Q_{cp} - Q_{sv} - Q_{r,c} - Q_{ch,A} - Q_{ch,B} + Q_{r,A} + Q_{r,B} + Q_{cav,c}\\\\
    m_{eq}\\ddot x &= -b\\dot x - F_f - A_A p_A + A_B p_B + F_{ext} + F_{stop}

with :math:`C_{H,A} = ((H/2 - x)A_A + V_{dead} + V_{L,A})/K` (4.8),
:math:`Q_{by} = G_{by}(p_A - p_B)` the bypass valve the clutch opens (section 6.1), and
:math:`C_{H,B}` likewise (4.10). The high-pressure reliefs :math:`Q_{r,A}, Q_{r,B}` (4.7's
:math:`Q_r`) open at a pressure over the low side and pass their flow into it (the charge
gallery), as the combined check and relief valves of a closed-circuit pump do; only the charge
relief :math:`Q_{r,c}` returns oil to the tank. The pump delivers :math:`Q_p` from port A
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

from dataclasses import replace

from dcsteer_plant.truck_parameters import ActuatorParameters, ChargeParameters, CircuitParameters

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
        self.relief_over_low_side_pa = circuit.relief_above_low_side_pa
        self.charge_relief_pa = circuit.tank_pressure_pa + charge.relief_above_tank_pa
        self.charge_capacitance_m3_pa = charge.line_volume_m3 / circuit.bulk_modulus_pa
        # Valve conductances and their constant flows (conductance times pressure), used every branch solve.
        self._conductances = (
            circuit.relief_conductance_m3_s_pa,
            charge.check_conductance_m3_s_pa,
            circuit.cavitation_conductance_m3_s_pa,
            circuit.hose_burst_conductance_m3_s_pa,
            charge.relief_conductance_m3_s_pa,
        )
        self._crack_pa = charge.check_cracking_pa
        self._relief_flow_m3_s = circuit.relief_conductance_m3_s_pa * self.relief_over_low_side_pa
        self._crack_flow_m3_s = charge.check_conductance_m3_s_pa * charge.check_cracking_pa
        self._cavitation_flow_m3_s = circuit.cavitation_conductance_m3_s_pa * self.tank_pa
        self._burst_flow_m3_s = circuit.hose_burst_conductance_m3_s_pa * self.tank_pa
        self._charge_relief_flow_m3_s = charge.relief_conductance_m3_s_pa * self.charge_relief_pa
        self._stop_stiffness_n_m = actuator.end_stop_stiffness_n_m
        self._stop_damping_n_s_m = actuator.end_stop_damping_n_s_m
        self.reset(0.0)

    def change_bulk_modulus(self, bulk_modulus_pa: float) -> None:
        """From now on the oil's effective bulk modulus is ``bulk_modulus_pa`` (oil that warms, air it takes
        in); the pressures stay what they are (4.7, 4.8 take the new capacitance from the next step)."""
        if not bulk_modulus_pa > 0.0:
            raise ValueError(f"bulk modulus {bulk_modulus_pa!r} Pa must be > 0")
        self.circuit = replace(self.circuit, bulk_modulus_pa=bulk_modulus_pa)
        self.charge_capacitance_m3_pa = self.charge.line_volume_m3 / bulk_modulus_pa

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

    def step(  # noqa: C901  (one compiled pass over the valves' and end stops' branches: the plant's hot loop)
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
        bypass_conductance_m3_s_pa: float,
    ) -> None:
        """Advance one step.

        ``pump_flow_m3_s`` is the pump's effective flow A to B at the present
        pressure difference and ``pump_conductance_m3_s_pa`` its slope, so the
        pump leakage is implicit too. The external force (load, clutch) is
        linearized as ``F + k (x_k - x) - c v``. ``bypass_conductance_m3_s_pa``
        joins A and B as the internal leakage does (0 while the bypass is closed).
        """
        act = self.actuator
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
        tank, relief, charge_relief = self.tank_pa, self.relief_over_low_side_pa, self.charge_relief_pa
        g_relief, g_check, g_cav, g_burst, g_charge_relief = self._conductances
        g_leak = act.internal_leakage_m3_s_pa + pump_conductance_m3_s_pa + bypass_conductance_m3_s_pa
        dp_k = pb_k - pa_k
        # Pump flow at the new pressures: Q_p = q0 - g_pump (dp - dp_k); q_const = q0 + g_pump dp_k.
        q_const = pump_flow_m3_s + pump_conductance_m3_s_pa * dp_k
        crack = self._crack_pa
        limit = self.half_stroke_m
        stop_stiffness = self._stop_stiffness_n_m
        stop_m_eff = stop_stiffness * h + self._stop_damping_n_s_m
        coulomb = act.coulomb_friction_n
        breakaway = act.breakaway_friction_n if self.stuck else coulomb
        # What does not depend on the valve branches: the matrix and right-hand sides without
        # the valves, and the piston's inertia, damping and load terms.
        cap_a_h, cap_b_h, cap_c_h = cap_a / h, cap_b / h, self.charge_capacitance_m3_pa / h
        a11_0, a22_0 = cap_a_h + g_leak, cap_b_h + g_leak
        r1_0, r2_0 = cap_a_h * pa_s - q_const, cap_b_h * pb_s + q_const
        r3_0 = cap_c_h * pc_s + charge_flow_m3_s - control_flow_m3_s
        mass_h = self.equivalent_mass_kg / h
        m_eff_0 = mass_h + act.viscous_damping_n_s_m + external_damping_n_s_m + external_stiffness_n_m * h
        inertia_force = mass_h * v_s
        spring_force = external_stiffness_n_m * (x_s - x_k)
        pa, pb, pc, x_new = pa_k, pb_k, pc_k, x_k
        v = 0.0
        stuck = False
        branch: tuple[bool, ...] | None = None
        previous_branch: tuple[bool, ...] | None = None
        previous_solution = (pa, pb, pc, x_new, v, stuck)
        for iteration in range(_MAX_BRANCH_ITERATIONS + 1):
            new_branch = (
                pa - pc > relief,
                pb - pc > relief,
                pc - pa > crack,
                pc - pb > crack,
                pa < tank,
                pb < tank,
                pc < tank,
                pc > charge_relief,
                x_new > limit,
                x_new < -limit,
            )
            if new_branch == branch or iteration == _MAX_BRANCH_ITERATIONS:
                break
            if new_branch == previous_branch:
                # Two branches alternating (a valve at its threshold to round-off): the iteration
                # would swap them until its limit and end on the solution its parity gives; take
                # that one now instead of solving both again and again.
                if iteration % 2 == 1:
                    pa, pb, pc, x_new, v, stuck = previous_solution
                break
            previous_branch, branch = branch, new_branch
            previous_solution = (pa, pb, pc, x_new, v, stuck)
            relief_a, relief_b, check_a, check_b, cav_a, cav_b, cav_c, relief_c, stop_high, stop_low = branch
            # Symmetric conductance matrix of (p_A, p_B, p_c) and the two right-hand sides.
            a11, a22, a33 = a11_0, a22_0, cap_c_h
            a12 = -g_leak
            a13 = 0.0
            a23 = 0.0
            r1, r2, r3 = r1_0, r2_0, r3_0
            # A relief passes g (p - p_c - setting) from its chamber into the charge gallery.
            if relief_a:
                a11 += g_relief
                a33 += g_relief
                a13 -= g_relief
                r1 += self._relief_flow_m3_s
                r3 -= self._relief_flow_m3_s
            if relief_b:
                a22 += g_relief
                a33 += g_relief
                a23 -= g_relief
                r2 += self._relief_flow_m3_s
                r3 -= self._relief_flow_m3_s
            if check_a:
                a11 += g_check
                a33 += g_check
                a13 -= g_check
                r1 -= self._crack_flow_m3_s
                r3 += self._crack_flow_m3_s
            if check_b:
                a22 += g_check
                a33 += g_check
                a23 -= g_check
                r2 -= self._crack_flow_m3_s
                r3 += self._crack_flow_m3_s
            if cav_a:
                a11 += g_cav
                r1 += self._cavitation_flow_m3_s
            if cav_b:
                a22 += g_cav
                r2 += self._cavitation_flow_m3_s
            if cav_c:
                a33 += g_cav
                r3 += self._cavitation_flow_m3_s
            if relief_c:
                a33 += g_charge_relief
                r3 += self._charge_relief_flow_m3_s
            if burst_a:
                a11 += g_burst
                r1 += self._burst_flow_m3_s
            if burst_b:
                a22 += g_burst
                r2 += self._burst_flow_m3_s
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
            m_eff = m_eff_0 + area_a * p1a - area_b * p1b
            rest = inertia_force - area_a * p0a + area_b * p0b + external_force_n - spring_force
            if stop_high:
                m_eff += stop_m_eff
                rest -= stop_stiffness * (x_s - limit)
            elif stop_low:
                m_eff += stop_m_eff
                rest -= stop_stiffness * (x_s + limit)
            if abs(rest) <= breakaway:
                v, stuck = 0.0, True
                x_new = x_k
            else:
                v = (rest - (coulomb if rest > 0.0 else -coulomb)) / m_eff
                stuck = False
                x_new = x_s + h * v
            pa, pb, pc = p0a + p1a * v, p0b + p1b * v, p0c + p1c * v
        # Absolute pressure never below tank, whatever the last branch iteration left.
        pa, pb, pc = max(pa, tank), max(pb, tank), max(pc, tank)
        self._history = None if stuck else (step_s, x_k, v_k, pa_k, pb_k, pc_k)
        self.stuck = stuck
        self.position_m, self.velocity_m_s = x_new, v
        self.pressure_a_pa, self.pressure_b_pa, self.pressure_charge_pa = pa, pb, pc
        self.pump_flow_m3_s = q_const - pump_conductance_m3_s_pa * (pb - pa)
        self.leakage_flow_m3_s = act.internal_leakage_m3_s_pa * (pa - pb)
        self.relief_flow_m3_s = g_relief * (max(0.0, pa - pc - relief) + max(0.0, pb - pc - relief))
