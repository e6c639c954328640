"""External load on the steering actuator: kingpin moments (4.17-4.22) and dry-park scrub.

The dissertation gives no model of the tires' moment at standstill. The
contact patches are a brush model of pure spin (Pacejka, *Tyre and Vehicle
Dynamics*, ch. 3): bristles at radius r twist with the wheel, each sliding
once its force reaches the friction limit, so the outer ones slide first
and the moment bends smoothly from the twist stiffness to the limiting bore
moment (Sharp and Granger, "On car steering torques at parking speeds": the
stick-to-slide transition is smooth). The patch is cut into
``scrub_patch_rings`` rings, each an elastic ring that slides at its own
twist (an Iwan model: a reversal unloads every ring elastically, the
hysteresis of a lock-to-lock dry park). One ring is the elasto-plastic
patch with a hard slide limit.

Sign convention: a moment is positive when it steers the wheels to positive
(left) angles, the sign of the road wheel angle and of :math:`M_L` in (4.16).
With it the aligning moment of a positive side force is negative; the seed's
(4.19) and (4.20) are written with the opposite sign of the tire force and of
the traction difference.
"""

from __future__ import annotations

import math

from dcsteer_plant.truck_parameters import SteeringGeometryParameters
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
        self.ring_stiffness_nm_rad, self.ring_slide_rad = patch_rings(
            p.scrub_patch_rings, p.scrub_torsional_stiffness_nm_rad,
            p.scrub_friction_coefficient * front_axle_load_n * p.scrub_lever_m)
        self.ring_twist_rad = [0.0] * p.scrub_patch_rings
        self.moment_nm = 0.0

    def reset(self) -> None:
        """No twist in the contact patches."""
        self.ring_twist_rad = [0.0] * len(self.ring_twist_rad)
        self.moment_nm = 0.0

    @property
    def scrub_moment_nm(self) -> float:
        """The patches' moment on the wheels, :math:`-\\sum_i k_i \\theta_i` (opposes their twist)."""
        return -sum(k * t for k, t in zip(self.ring_stiffness_nm_rad, self.ring_twist_rad, strict=True))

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
            M_{kp} &= (M_{1,z} + M_{2,z} + M_{3,z})\\cos\\sqrt{\\lambda^2 + \\nu^2} - \\sum_i k_i\\,\\theta_i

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
        twist_stiffness = sum(k for k, t, limit in zip(self.ring_stiffness_nm_rad, self.ring_twist_rad,
                                                       self.ring_slide_rad, strict=True) if abs(t) < limit)
        self.moment_nm = (m1 + m2 + m3) * self.axis_factor + self.scrub_moment_nm
        stiffness = (
            load * d * self._sin_inclination * cos_d + lateral_force_slope_n_rad * trail
        ) * self.axis_factor + twist_stiffness
        return self.moment_nm, max(stiffness, 0.0)

    def update_twist(self, wheel_angle_change_rad: float, speed_m_s: float, step_s: float) -> None:
        """Each ring twists with the wheel and slides at its limit; rolling relaxes the twist."""
        relax = math.exp(-abs(speed_m_s) * step_s / self.params.scrub_relaxation_length_m)
        self.ring_twist_rad = [max(-limit, min(limit, t * relax + wheel_angle_change_rad))
                               for t, limit in zip(self.ring_twist_rad, self.ring_slide_rad, strict=True)]


def patch_rings(count: int, stiffness_nm_rad: float, limit_moment_nm: float) -> tuple[list[float], list[float]]:
    """The rings of a brush model of a circular patch twisted about its centre: (stiffness, slide twist) of each.

    A bristle at radius :math:`r` of a patch of radius :math:`a` under uniform
    pressure :math:`p` resists the twist :math:`\\theta` with :math:`c\\,r\\theta`
    per area and slides at :math:`\\mu p`, so a ring of width :math:`dr` has the
    stiffness :math:`2\\pi c\\,r^3 dr` and the limit moment
    :math:`2\\pi\\mu p\\,r^2 dr`. Cut at the mid radii
    :math:`r_i = (i + 1/2)\\,a / N`, the rings are scaled so that they sum to
    the patch's twist stiffness :math:`k` and limiting moment :math:`M_{max}`
    exactly:

    .. math::

        k_i = k\\,\\frac{r_i^3}{\\sum_j r_j^3}, \\qquad
        \\theta_{s,i} = \\frac{M_{max}}{k_i}\\,\\frac{r_i^2}{\\sum_j r_j^2}

    As :math:`N` grows the moment tends to the closed form of the continuous
    patch: :math:`M = k\\theta` up to :math:`\\theta_s = \\tfrac34 M_{max}/k`,
    then :math:`M_{max}\\,(1 - (\\theta_s/\\theta)^3/4)`.

    Parameters
    ----------
    count : int
        Rings, >= 1 (1: one elasto-plastic patch sliding at :math:`M_{max}/k`).
    stiffness_nm_rad : float
        Twist stiffness :math:`k` of the patches, N m/rad, > 0.
    limit_moment_nm : float
        Limiting bore moment :math:`M_{max}`, N m, >= 0.
    """
    if count < 1 or stiffness_nm_rad <= 0.0 or limit_moment_nm < 0.0:
        raise ValueError(f"patch rings: count = {count} (>= 1), stiffness = {stiffness_nm_rad} N m/rad (> 0), "
                         f"limit moment = {limit_moment_nm} N m (>= 0)")
    radii = [(i + 0.5) / count for i in range(count)]
    cubes, squares = sum(r**3 for r in radii), sum(r**2 for r in radii)
    stiffness = [stiffness_nm_rad * r**3 / cubes for r in radii]
    slide = [limit_moment_nm * r**2 / squares / k for r, k in zip(radii, stiffness, strict=True)]
    return stiffness, slide
