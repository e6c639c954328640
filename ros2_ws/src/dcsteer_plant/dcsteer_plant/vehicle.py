"""Three-axle bicycle model with front and rear steering (eqs. 4.24-4.29, 6.1-6.2)."""

from __future__ import annotations

import math

from dcsteer_plant.tire import lateral_force_n
from dcsteer_plant.truck_parameters import RearAxleParameters, VehicleParameters

GRAVITY_M_S2 = 9.80665
#: Speed at which the steady-state steering per curvature is taken when the truck stands (the limit of v -> 0).
_CRAWL_M_S = 0.1


class Vehicle:
    """Lateral velocity, yaw rate and world pose of the truck.

    .. math::

        \\dot v_y &= \\frac{1}{m_v}\\left(F_1\\cos\\delta_1 + F_2 + F_3\\cos\\delta_3\\right) - v_x\\dot\\psi\\\\
        \\ddot\\psi &= \\frac{1}{I_v}\\left(x_1F_1\\cos\\delta_1 + x_2F_2 + x_3F_3\\cos\\delta_3
                       + M_{z,brake}\\right)\\\\
        F_i &= F_{tire}\\left(\\delta_i - \\arctan\\frac{v_y + x_i\\dot\\psi}{\\max(v_x, v_{min})}\\right)

    with the saturating tire of :mod:`dcsteer_plant.tire`. Below
    :math:`v_{min}` the slip uses :math:`v_{min}` and the side forces fade
    linearly to zero at standstill (a standing wheel makes no side force from
    its steer angle; its scrub is in :mod:`dcsteer_plant.load`), so nothing
    divides by zero. Integrated by Heun's method (RK2).
    """

    def __init__(self, params: VehicleParameters) -> None:
        self.params = params
        p = params
        tandem_load = 0.5 * (p.mass_kg * GRAVITY_M_S2 - p.front_axle_load_n)
        self.force_limits_n = (
            p.road_friction_coefficient * p.front_axle_load_n,
            p.road_friction_coefficient * max(tandem_load, 1.0),
            p.road_friction_coefficient * max(tandem_load, 1.0),
        )
        self.reset(0.0, 0.0, 0.0)

    def reset(self, x_m: float, y_m: float, heading_rad: float) -> None:
        """At rest at the given pose."""
        self.lateral_velocity_m_s = 0.0
        self.yaw_rate_rad_s = 0.0
        self.heading_rad = heading_rad
        self.x_m = x_m
        self.y_m = y_m
        self.lateral_acceleration_m_s2 = 0.0
        self.front_force_n = 0.0
        self.front_force_slope_n_rad = self.params.front_cornering_stiffness_n_rad
        self.front_slip_rad = 0.0

    def _derivatives(
        self, vy: float, r: float, *, delta1: float, delta3: float, yaw_moment_nm: float, vx: float
    ) -> tuple[float, float, float, float, float, float]:
        p = self.params
        speed = max(vx, p.low_speed_limit_m_s)
        fade = min(1.0, vx / p.low_speed_limit_m_s)
        lim1, lim2, lim3 = self.force_limits_n
        slip1 = delta1 - math.atan((vy + p.front_axle_x_m * r) / speed)
        slip2 = -math.atan((vy + p.drive_axle_x_m * r) / speed)
        slip3 = delta3 - math.atan((vy + p.rear_axle_x_m * r) / speed)
        f1, slope1 = lateral_force_n(p.front_cornering_stiffness_n_rad, lim1, slip1)
        f2, _ = lateral_force_n(p.drive_cornering_stiffness_n_rad, lim2, slip2)
        f3, _ = lateral_force_n(p.rear_cornering_stiffness_n_rad, lim3, slip3)
        f1 *= fade
        f2 *= fade
        f3 *= fade
        fy1, fy3 = f1 * math.cos(delta1), f3 * math.cos(delta3)
        side = fy1 + f2 + fy3
        dvy = side / p.mass_kg - vx * r
        dr = (
            p.front_axle_x_m * fy1 + p.drive_axle_x_m * f2 + p.rear_axle_x_m * fy3 + yaw_moment_nm
        ) / p.yaw_inertia_kg_m2
        return dvy, dr, f1, slope1 * fade, slip1, side / p.mass_kg

    def step(self, step_s: float, delta1_rad: float, delta3_rad: float, yaw_moment_nm: float, vx_m_s: float) -> None:
        """Advance one step with the wheel angles, braking yaw moment and speed held."""
        vy, r, psi = self.lateral_velocity_m_s, self.yaw_rate_rad_s, self.heading_rad
        dvy1, dr1, _, _, _, _ = self._derivatives(
            vy, r, delta1=delta1_rad, delta3=delta3_rad, yaw_moment_nm=yaw_moment_nm, vx=vx_m_s
        )
        vy_e, r_e = vy + step_s * dvy1, r + step_s * dr1
        dvy2, dr2, force, slope, slip, ay = self._derivatives(
            vy_e, r_e, delta1=delta1_rad, delta3=delta3_rad, yaw_moment_nm=yaw_moment_nm, vx=vx_m_s
        )
        vy_new = vy + 0.5 * step_s * (dvy1 + dvy2)
        r_new = r + 0.5 * step_s * (dr1 + dr2)
        psi_new = psi + 0.5 * step_s * (r + r_new)
        heading_avg = 0.5 * (psi + psi_new)
        vy_avg = 0.5 * (vy + vy_new)
        cos_h, sin_h = math.cos(heading_avg), math.sin(heading_avg)
        self.x_m += step_s * (vx_m_s * cos_h - vy_avg * sin_h)
        self.y_m += step_s * (vx_m_s * sin_h + vy_avg * cos_h)
        self.heading_rad = psi_new
        self.lateral_velocity_m_s, self.yaw_rate_rad_s = vy_new, r_new
        self.lateral_acceleration_m_s2 = ay
        self.front_force_n, self.front_force_slope_n_rad, self.front_slip_rad = force, slope, slip


def yaw_rate_transfer(params: VehicleParameters, speed_m_s: float, s: complex, axle: str) -> complex:
    """Yaw rate per wheel angle of the front (6.12) or rear (6.13) axle, eq. 6.7.

    .. math::

        \\frac{r}{\\delta_i} = \\frac{C_i v_x (s x_i m_v v_x + x_i C_a - C_b)}
        {s^2 m_v v_x^2 I_v + s v_x (m_v C_c + I_v C_a) + C_a C_c - C_b^2 - C_b m_v v_x^2}

    ("I" in the seed's 6.7 is :math:`I_v`, see the errata).
    """
    p = params
    c1, c2, c3 = p.front_cornering_stiffness_n_rad, p.drive_cornering_stiffness_n_rad, p.rear_cornering_stiffness_n_rad
    x1, x2, x3 = p.front_axle_x_m, p.drive_axle_x_m, p.rear_axle_x_m
    ca = c1 + c2 + c3
    cb = x1 * c1 + x2 * c2 + x3 * c3
    cc = x1 * x1 * c1 + x2 * x2 * c2 + x3 * x3 * c3
    m, inertia, v = p.mass_kg, p.yaw_inertia_kg_m2, speed_m_s
    ci, xi = (c1, x1) if axle == "front" else (c3, x3)
    numerator = ci * v * (s * xi * m * v + xi * ca - cb)
    denominator = s * s * m * v * v * inertia + s * v * (m * cc + inertia * ca) + ca * cc - cb * cb - cb * m * v * v
    return complex(numerator / denominator)


def steer_per_curvature_m(params: VehicleParameters, speed_m_s: float) -> float:
    """Front wheel angle per unit path curvature at steady state, rad m: the inverse of (6.7) at s = 0 over v.

    .. math:: \\frac{\\delta_1}{\\kappa} = \\frac{v_x}{r/\\delta_1(0)} = L_{eff} + K_{us} v_x^2

    The kinematic wheelbase at a crawl, more with the understeer at speed.
    Below 0.1 m/s it is taken at 0.1 m/s, where the understeer is nil.
    """
    speed = max(speed_m_s, _CRAWL_M_S)
    return speed / yaw_rate_transfer(params, speed, 0j, "front").real


class RearAxle:
    """Rear-axle steering: a position servo with a rate limit (section 7.3.2).

    .. math:: \\dot\\delta_3 = \\operatorname{sat}_{\\dot\\delta_{max}}\\left(k(\\delta_{3,cmd} - \\delta_3)\\right)

    Inactive, it steers back to straight; unavailable, it holds its angle.
    """

    def __init__(self, params: RearAxleParameters) -> None:
        self.params = params
        self.angle_rad = 0.0

    def step(self, step_s: float, command_rad: float, active: bool, available: bool) -> None:
        """Advance one step toward the command."""
        if not available:
            return
        p = self.params
        target = command_rad if active else 0.0
        # Exact first-order step toward the target, then the motor's rate limit.
        change = (target - self.angle_rad) * (1.0 - math.exp(-p.bandwidth_rad_s * step_s))
        largest = p.rate_max_rad_s * step_s
        change = max(-largest, min(largest, change))
        self.angle_rad = max(-p.angle_max_rad, min(p.angle_max_rad, self.angle_rad + change))
