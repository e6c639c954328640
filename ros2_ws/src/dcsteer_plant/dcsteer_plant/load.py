"""External load on the steering actuator: kingpin moments (4.17-4.22) and dry-park scrub.

Sign convention: a moment is positive when it steers the wheels to positive
(left) angles, the sign of the road wheel angle and of :math:`M_L` in (4.16).
With it the aligning moment of a positive side force is negative; the seed's
(4.19) and (4.20) are written with the opposite sign of the tire force and of
the traction difference.
"""

from __future__ import annotations

import math

from dcsteer_plant.parameters import SteeringGeometryParameters
from dcsteer_plant.vehicle import GRAVITY_M_S2


class KingpinLoad:
    """Kingpin moment of the front axle, with the tire twist state of a dry park."""

    def __init__(self, params: SteeringGeometryParameters, front_axle_load_n: float, mass_kg: float) -> None:
        self.params = params
        p = params
        self.front_axle_load_n = front_axle_load_n
        self.mass_kg = mass_kg
        self.axis_factor = math.cos(math.sqrt(p.kingpin_inclination_rad**2 + p.caster_rad**2))
        self.trail_m = math.tan(p.caster_rad) * p.tire_radius_m
        self._sin_inclination = math.sin(p.kingpin_inclination_rad)
        self._sin_caster = math.sin(p.caster_rad)
        self.twist_limit_rad = (
            p.scrub_friction_coefficient * front_axle_load_n * p.scrub_lever_m / p.scrub_torsional_stiffness_nm_rad
        )
        self.twist_rad = 0.0
        self.moment_nm = 0.0

    def reset(self) -> None:
        """No twist in the contact patches."""
        self.twist_rad = 0.0
        self.moment_nm = 0.0

    def moment(
        self,
        wheel_angle_rad: float,
        *,
        lateral_force_n: float,
        lateral_force_slope_n_rad: float,
        force_limit_n: float,
        lateral_acceleration_m_s2: float,
        traction_difference_n: float,
    ) -> tuple[float, float]:
        """Kingpin moment (4.21) plus the scrub moment, and its stiffness -dM/d(delta).

        .. math::

            M_{1,z} &= -(F_{z,L} + F_{z,R})\\,d\\sin\\lambda\\sin\\delta_w
                       + (F_{z,L} - F_{z,R})\\,d\\sin\\nu\\cos\\delta_w\\\\
            M_{2,z} &= -(F_{y,L} + F_{y,R})(l_{pt} + l_{mech}),\\qquad l_{mech} = r_{tire}\\tan\\nu\\\\
            M_{3,z} &= (F_{x,R} - F_{x,L})\\,d\\\\
            M_{kp} &= (M_{1,z} + M_{2,z} + M_{3,z})\\cos\\sqrt{\\lambda^2 + \\nu^2} - k_{tw}\\,\\theta_{tw}

        The load difference :math:`F_{z,L} - F_{z,R}` is the lateral load transfer
        of the front axle. The pneumatic trail shrinks with the tire's slope
        :math:`dF_y/d\\alpha` (no trail when the patch slides). ``traction_difference_n``
        is :math:`F_{x,R} - F_{x,L}` (differential braking).
        """
        p = self.params
        load = self.front_axle_load_n
        transfer = load * lateral_acceleration_m_s2 * p.cg_height_m / (GRAVITY_M_S2 * p.front_track_m)
        sin_d, cos_d = math.sin(wheel_angle_rad), math.cos(wheel_angle_rad)
        d = p.kingpin_offset_m
        m1 = -load * d * self._sin_inclination * sin_d - 2.0 * transfer * d * self._sin_caster * cos_d
        trail = p.pneumatic_trail_m * (1.0 - (lateral_force_n / force_limit_n) ** 2) + self.trail_m
        m2 = -lateral_force_n * trail
        m3 = traction_difference_n * d
        twist_stiffness = p.scrub_torsional_stiffness_nm_rad if abs(self.twist_rad) < self.twist_limit_rad else 0.0
        self.moment_nm = (m1 + m2 + m3) * self.axis_factor - p.scrub_torsional_stiffness_nm_rad * self.twist_rad
        stiffness = (
            load * d * self._sin_inclination * cos_d + lateral_force_slope_n_rad * trail
        ) * self.axis_factor + twist_stiffness
        return self.moment_nm, max(stiffness, 0.0)

    def update_twist(self, wheel_angle_change_rad: float, speed_m_s: float, step_s: float) -> None:
        """Elasto-plastic contact patch: twists with the wheel, slides at the limit, relaxes rolling."""
        relaxed = self.twist_rad * math.exp(-abs(speed_m_s) * step_s / self.params.scrub_relaxation_length_m)
        twist = relaxed + wheel_angle_change_rad
        self.twist_rad = max(-self.twist_limit_rad, min(self.twist_limit_rad, twist))
