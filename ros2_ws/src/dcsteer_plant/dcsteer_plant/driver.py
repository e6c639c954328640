"""The simulated driver: paths, pure pursuit on the handwheel, open-loop handwheel profiles.

Closed loop (double lane change after ISO 3888-1's layout, figure 8, lane
keeping on a straight road or into a curve, pulling over onto the right
shoulder and braking to a stand there), the driver looks ahead along
the path from the middle of the tandem and asks for the wheel angle that puts the truck on pure pursuit's arc to the
lookahead point at steady state,

.. math:: \\delta = \\arctan\\left(\\frac{\\delta_1}{\\kappa}(v_x)\\,\\frac{2\\sin\\alpha}{l_d}\\right),
   \\qquad l_d = l_{min} + v_x t_{preview}

with :math:`\\delta_1/\\kappa = L_{eff} + K_{us}v_x^2` from (6.7) at s = 0
(:func:`dcsteer_plant.vehicle.steer_per_curvature_m`: the kinematic
:math:`2L\\sin\\alpha/l_d` at a crawl, and the understeer a driver of the
truck has learnt at speed), times the steering ratio he expects, at the
handwheel. Open loop, the
handwheel target is a sinusoid, a square wave or (dry park, at standstill)
a triangle wave. The hands pull the rim toward the target through an
impedance (:class:`dcsteer_plant.truck_parameters.HandwheelParameters`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dcsteer_plant.truck_parameters import DriverParameters, VehicleParameters
from dcsteer_plant.vehicle import steer_per_curvature_m

CLOSED_LOOP = ("double_lane_change", "figure_eight", "lane_keep", "pull_over")
OPEN_LOOP = ("sinusoid", "square", "dry_park")
KINDS = CLOSED_LOOP + OPEN_LOOP

# ISO 3888-1 double lane change sections along the path, m: entry, out, side lane, back.
_DLC_ENTRY_M, _DLC_OUT_M, _DLC_SIDE_M, _DLC_BACK_M = 15.0, 30.0, 25.0, 25.0
_PATH_SPACING_M = 0.5
# Points ahead of the last nearest one among which the driver looks for the next.
_NEAREST_WINDOW_POINTS = 60


@dataclass(frozen=True)
class Scenario:
    """What the driver does and how fast the truck goes.

    ``path_size_m`` is the lane offset of the double lane change, the loop
    radius of the figure 8, the radius of lane keeping's curve (0: a
    straight road), or how far right of the lane's centre pulling over
    ends (the shoulder's centre line); ``amplitude_rad`` and ``frequency_hz`` shape the
    open-loop handwheel profiles. The engine runs at ``engine_speed_rpm``;
    with ``engine_sweep_s`` > 0 it ramps linearly from there to
    ``engine_speed_end_rpm`` over that time and stays there (the pump speed
    sweep of the robustness runs).
    """

    kind: str
    speed_m_s: float
    engine_speed_rpm: float
    path_size_m: float
    amplitude_rad: float
    frequency_hz: float
    engine_speed_end_rpm: float = 0.0
    engine_sweep_s: float = 0.0

    def engine_speed_at(self, time_s: float) -> float:
        """Engine speed at ``time_s``, rev/min: constant, or the linear sweep."""
        if self.engine_sweep_s <= 0.0:
            return self.engine_speed_rpm
        fraction = min(1.0, max(0.0, time_s / self.engine_sweep_s))
        return self.engine_speed_rpm + fraction * (self.engine_speed_end_rpm - self.engine_speed_rpm)

    def check(self) -> None:
        """Raise ValueError for an unknown kind or a value out of range."""
        if self.kind not in KINDS:
            raise ValueError(f"scenario {self.kind!r} is not one of {', '.join(KINDS)}")
        values = (
            self.speed_m_s,
            self.engine_speed_rpm,
            self.path_size_m,
            self.amplitude_rad,
            self.frequency_hz,
            self.engine_speed_end_rpm,
            self.engine_sweep_s,
        )
        if not all(math.isfinite(v) and v >= 0.0 for v in values):
            raise ValueError(f"scenario values must be finite and >= 0: {self}")
        if not 0.0 <= self.speed_m_s <= 35.0:
            raise ValueError(f"scenario speed {self.speed_m_s} m/s is outside 0..35 m/s")


def double_lane_change_path(lane_offset_m: float, length_m: float) -> np.ndarray:
    """Centre line of the ISO 3888-1 layout, cosine transitions, as (N, 2) points."""
    s = np.arange(-20.0, length_m, _PATH_SPACING_M)
    out_start = _DLC_ENTRY_M
    side_start = out_start + _DLC_OUT_M
    back_start = side_start + _DLC_SIDE_M
    back_end = back_start + _DLC_BACK_M
    y = np.zeros_like(s)
    rising = (s > out_start) & (s < side_start)
    y[rising] = 0.5 * lane_offset_m * (1.0 - np.cos(np.pi * (s[rising] - out_start) / _DLC_OUT_M))
    y[(s >= side_start) & (s <= back_start)] = lane_offset_m
    falling = (s > back_start) & (s < back_end)
    y[falling] = 0.5 * lane_offset_m * (1.0 + np.cos(np.pi * (s[falling] - back_start) / _DLC_BACK_M))
    return np.column_stack((s, y))


@dataclass(frozen=True)
class Gate:
    """A lane of cones of the ISO 3888-1 layout: from ``x_start_m`` to ``x_end_m``, centred on ``y_m``."""

    x_start_m: float
    x_end_m: float
    y_m: float
    width_m: float


def double_lane_change_gates(lane_offset_m: float, vehicle_width_m: float) -> tuple[Gate, Gate, Gate]:
    """The entry, side and exit lanes of :func:`double_lane_change_path` (ISO 3888-1 widths).

    ISO 3888-1 widens the lanes with the vehicle: 1.1 w + 0.25 m, 1.2 w + 0.25 m
    and 1.3 w + 0.25 m for the entry, side and exit lanes.
    """
    side_start = _DLC_ENTRY_M + _DLC_OUT_M
    exit_start = side_start + _DLC_SIDE_M + _DLC_BACK_M
    return (
        Gate(0.0, _DLC_ENTRY_M, 0.0, 1.1 * vehicle_width_m + 0.25),
        Gate(side_start, side_start + _DLC_SIDE_M, lane_offset_m, 1.2 * vehicle_width_m + 0.25),
        Gate(exit_start, exit_start + _DLC_OUT_M, 0.0, 1.3 * vehicle_width_m + 0.25),
    )


#: Points whose distances to a path are computed at once (a 20 s run against a 1,600-segment path would
#: otherwise hold arrays of about 0.5 GB).
_DISTANCE_CHUNK_POINTS = 500
#: Lane keeping: the straight lane before the curve begins, m.
LANE_KEEP_STRAIGHT_M = 100.0


def lane_keep_path(curve_radius_m: float, length_m: float) -> np.ndarray:
    """A lane's centre line: straight for LANE_KEEP_STRAIGHT_M, then a left curve of ``curve_radius_m`` (a
    straight road if 0), ``length_m`` long in all, as (N, 2) points."""
    s = np.arange(-20.0, length_m, _PATH_SPACING_M)
    if curve_radius_m <= 0.0:
        return np.column_stack((s, np.zeros_like(s)))
    arc = np.maximum(s - LANE_KEEP_STRAIGHT_M, 0.0) / curve_radius_m  # the angle turned so far
    x = np.where(s <= LANE_KEEP_STRAIGHT_M, s, LANE_KEEP_STRAIGHT_M + curve_radius_m * np.sin(arc))
    y = np.where(s <= LANE_KEEP_STRAIGHT_M, 0.0, curve_radius_m * (1.0 - np.cos(arc)))
    return np.column_stack((x, y))


def pull_over_path(shoulder_offset_m: float, start_m: float, shift_m: float, length_m: float) -> np.ndarray:
    """A straight lane's centre line, then half a cosine over ``shift_m`` from ``start_m`` to
    ``shoulder_offset_m`` to the right, then the shoulder's centre line, ``length_m`` long in all, (N, 2)."""
    s = np.arange(-20.0, length_m, _PATH_SPACING_M)
    fraction = np.clip((s - start_m) / shift_m, 0.0, 1.0)
    return np.column_stack((s, -shoulder_offset_m * 0.5 * (1.0 - np.cos(np.pi * fraction))))


def distance_to_path_m(path: np.ndarray, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
    """Each point's distance to the polyline ``path`` (N, 2), m: to its nearest segment."""
    start, end = path[:-1], path[1:]
    along = end - start
    length2 = np.maximum(np.sum(along**2, axis=1), 1e-12)
    all_points = np.column_stack((x_m, y_m))
    out = np.empty(len(all_points))
    for first in range(0, len(all_points), _DISTANCE_CHUNK_POINTS):  # points x segments arrays stay small
        points = all_points[first:first + _DISTANCE_CHUNK_POINTS, None, :]
        t = np.clip(np.sum((points - start) * along, axis=2) / length2, 0.0, 1.0)
        nearest = start + t[..., None] * along
        out[first:first + len(points)] = np.min(np.linalg.norm(points - nearest, axis=2), axis=1)
    return out


def figure_eight_path(radius_m: float, laps: int) -> np.ndarray:
    """Two tangent circles through the origin (left loop, then right loop), ``laps`` times."""
    count = max(16, int(2.0 * math.pi * radius_m / _PATH_SPACING_M))
    angle = -0.5 * math.pi + np.linspace(0.0, 2.0 * math.pi, count, endpoint=False)
    left = np.column_stack((radius_m * np.cos(angle), radius_m + radius_m * np.sin(angle)))
    right = np.column_stack((radius_m * np.cos(angle), -radius_m - radius_m * np.sin(angle)))
    return np.vstack([np.vstack((left, right))] * laps)


def pull_over_geometry_m(scenario: Scenario, driver: DriverParameters) -> tuple[float, float]:
    """Where pulling over starts along the road and how long its move onto the shoulder is, m (from the
    driver's times at the scenario's start speed)."""
    speed_m_s = max(scenario.speed_m_s, 1.0)
    return speed_m_s * driver.pull_over_start_s, speed_m_s * driver.pull_over_shift_s


class Driver:
    """Handwheel target of the scenario's driver."""

    def __init__(self, scenario: Scenario, driver: DriverParameters, vehicle: VehicleParameters) -> None:
        scenario.check()
        self.scenario = scenario
        self.params = driver
        self.tandem_x_m = 0.5 * (vehicle.drive_axle_x_m + vehicle.rear_axle_x_m)
        # The driver knows how the truck understeers at the scenario's (constant) speed.
        self.steer_per_curvature_m = steer_per_curvature_m(vehicle, scenario.speed_m_s)
        self._brake_from_x_m = math.inf  # the driver brakes only to pull over
        if scenario.kind == "double_lane_change":
            length = 40.0 * max(scenario.speed_m_s, 1.0) + 200.0
            points = double_lane_change_path(scenario.path_size_m, length)
        elif scenario.kind == "figure_eight":
            points = figure_eight_path(scenario.path_size_m, laps=5)
        elif scenario.kind == "lane_keep":
            points = lane_keep_path(scenario.path_size_m, 40.0 * max(scenario.speed_m_s, 1.0) + 200.0)
        elif scenario.kind == "pull_over":
            start_m, shift_m = pull_over_geometry_m(scenario, driver)
            self._brake_from_x_m = start_m + shift_m
            points = pull_over_path(scenario.path_size_m, start_m, shift_m, 40.0 * max(scenario.speed_m_s, 1.0) + 200.0)
        else:
            points = np.zeros((0, 2))
        # Python floats: the search below runs point by point, compiled (dcsteer_plant/setup.py).
        self._path_x: list[float] = points[:, 0].tolist()
        self._path_y: list[float] = points[:, 1].tolist()
        self._index = 0

    def reset(self) -> None:
        """Back to the start of the path."""
        self._index = 0

    def deceleration_m_s2(self, x_m: float) -> float:
        """The driver's own braking at ``x_m`` along the road: pulling over, once on the shoulder; else none."""
        return self.params.pull_over_deceleration_m_s2 if x_m >= self._brake_from_x_m else 0.0

    def handwheel_target_rad(
        self, time_s: float, x_m: float, y_m: float, heading_rad: float, speed_m_s: float
    ) -> float:
        """Handwheel angle the driver wants now."""
        s = self.scenario
        if s.kind in CLOSED_LOOP:
            return self.params.steering_ratio * self._pure_pursuit_rad(x_m, y_m, heading_rad, speed_m_s)
        phase = s.frequency_hz * time_s
        if s.kind == "sinusoid":
            return s.amplitude_rad * math.sin(2.0 * math.pi * phase)
        if s.kind == "square":
            return s.amplitude_rad if math.sin(2.0 * math.pi * phase) >= 0.0 else -s.amplitude_rad
        # Dry park: triangle wave from the centre, lock toward lock.
        fraction = (phase + 0.25) % 1.0
        return s.amplitude_rad * (4.0 * fraction - 1.0 if fraction < 0.5 else 3.0 - 4.0 * fraction)

    def _pure_pursuit_rad(self, x_m: float, y_m: float, heading_rad: float, speed_m_s: float) -> float:
        cos_h, sin_h = math.cos(heading_rad), math.sin(heading_rad)
        rx, ry = x_m + self.tandem_x_m * cos_h, y_m + self.tandem_x_m * sin_h
        px, py = self._path_x, self._path_y
        last = len(px) - 1
        lookahead = self.params.lookahead_min_m + self.params.lookahead_time_s * speed_m_s
        radius2 = lookahead * lookahead
        # Nearest point in a window searched forward from the last one (the path is driven in order);
        # the first on a tie.
        best, best_d2 = self._index, math.inf
        for i in range(self._index, min(last, self._index + _NEAREST_WINDOW_POINTS) + 1):
            ex, ey = px[i] - rx, py[i] - ry
            d2 = ex * ex + ey * ey
            if d2 < best_d2:
                best, best_d2 = i, d2
        self._index = best
        # Lookahead point: the first from the nearest at or beyond the lookahead circle, the last point if none.
        target = best
        while target < last:
            ex, ey = px[target] - rx, py[target] - ry
            if ex * ex + ey * ey >= radius2:
                break
            target += 1
        dx, dy = px[target] - rx, py[target] - ry
        alpha = math.atan2(-sin_h * dx + cos_h * dy, cos_h * dx + sin_h * dy)
        # Pure pursuit's arc to the lookahead point, steered with the truck's steady-state gain.
        curvature_1_m = 2.0 * math.sin(alpha) / lookahead
        return math.atan(self.steer_per_curvature_m * curvature_1_m)
