r"""Fail-safe benchmark: the ISO double lane change with the front steering lost (chapter 6).

``main(["--json", FILE])`` drives the ISO 3888-1 double lane change of
``scripts/dcsteer sim`` in the ROS-free lockstep loop
(:func:`dcsteer_bench.ros_free_loop.run_closed_loop`, the supervisor's core as in
the graph) with the pump lost at ``--fault-at`` seconds, before the first
lane change, so the whole manoeuvre is steered by the fallback:

- ``front``: no fault, the DC steer-by-wire steers (the baseline);
- ``none``: the pump lost and no supervisor (the rear axle held straight, no
  clutch): what the truck does without a fail-safe;
- ``rear_axle``: the supervisor's rear-axle steering, (6.16) plus the yaw-rate
  feedback (6.26);
- ``rear_axle_ff``: the same with :math:`k_{yr} = 0`, the feedforward (6.16) alone;
- ``clutch``: the rear actuator unavailable too, the driver on the mechanical gear (6.1);
- ``braking``: as ``clutch`` on a truck without the clutch path, differential braking (6.3);
- ``castered``: both hoses burst instead of the pump lost, so the front wheels
  pivot freely; the supervisor finds them castered and steers the rear as
  configured (``castered_front_filter``: the locked front's 6.16) plus (6.26);
- ``castered_6_24``: the same with (6.24) instead of (6.16).

Two last tables judge the detection: false alarms (healthy runs of each
kind of driving with every sensor's noise doubled, where the supervisor must
stay NORMAL once armed), and the fault matrix (every fault kind of
MATRIX_FAULTS in lane keeping, a lane change, a figure eight and a dry park,
three seeds: when the supervisor left NORMAL after the fault, what it named,
the worst mode against the expected, the true error then, the offset after).

A second table tracks the yaw rate (6.12) in gentle steering, a 0.3 Hz
handwheel sinusoid at 0.05 and 0.1 g of the desired lateral acceleration
(within the rear axle's angle limit from 10 m/s), the pump lost (front
locked) or both hoses burst (front castered), with either filter: the RMS
of the yaw-rate error over the RMS of the desired yaw rate.

Figures: the worst cone clearance of the three ISO lanes (the truck's
centre offset plus half its width minus half the lane; > 0 touches a cone),
the largest lateral offset from the path, the RMS of the yaw rate minus the
yaw rate (6.12) the driver's command asks for (after the fault), when the
supervisor left NORMAL for the mode it ended in, whether it took the front for
castered, the peak rear wheel angle and braking yaw moment.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dcsteer_bench.bench_tracking import flow_residual_ratio_max, machine
from dcsteer_bench.ros_free_loop import (
    ClosedLoopRun,
    ControllerParameters,
    controller_parameters,
    run_closed_loop,
    with_sensor_noise,
)
from dcsteer_failsafe.supervisor import FRONT_FAULT_NAMES, REPORTED_CONDITION_NAMES, Mode
from dcsteer_plant.driver import (
    Gate,
    Scenario,
    distance_to_path_m,
    double_lane_change_gates,
    double_lane_change_path,
    lane_keep_path,
)
from dcsteer_plant.faults import (
    HOSE_BURST,
    PUMP_LOSS,
    REAR_ACTUATOR_UNAVAILABLE,
    SENSOR_DRIFT,
    SENSOR_DROPOUT,
    SENSOR_NOISE,
    SENSOR_STUCK,
    SWASH_PLATE_STUCK,
    VALVE_STUCK,
    Fault,
)
from dcsteer_plant.scenario_presets import road
from dcsteer_plant.truck_parameters import TruckParameters, fl60_parameters

CASES = ("front", "none", "rear_axle", "rear_axle_ff", "clutch", "braking", "castered", "castered_6_24")
#: The lane change of `dcsteer sim` (simulation.yaml): ISO 3888-1, 3.5 m offset, 10 s.
LANE_OFFSET_M = 3.5
DURATION_S = 10.0
ENGINE_SPEED_RPM = 1400.0


#: The fallbacks :func:`fallback_setup` forces (rear_axle_ff: the rear axle without its yaw-rate feedback).
FALLBACK_CASES = ("rear_axle", "rear_axle_ff", "clutch", "braking")


def fallback_setup(fallback: str, lost: Fault) -> tuple[ControllerParameters, list[Fault]]:
    """The controllers and faults under which the supervisor answers the lost front ``lost`` with ``fallback``:
    the rear axle is its own choice; the clutch, with the rear actuator lost at the same time; differential
    braking, with no clutch fitted either."""
    if fallback not in FALLBACK_CASES:
        raise ValueError(f"fallback {fallback!r} is not one of {', '.join(FALLBACK_CASES)}")
    controllers = controller_parameters("single_rack")
    failsafe = controllers.failsafe
    if fallback == "rear_axle_ff":
        failsafe = dataclasses.replace(failsafe, yaw_rate_gain_s=0.0)
    if fallback == "braking":
        failsafe = dataclasses.replace(failsafe, clutch_installed=False)
    faults = [lost]
    if fallback in ("clutch", "braking"):
        faults.append(Fault(REAR_ACTUATOR_UNAVAILABLE, "", 0.0, True, lost.time_s))
    return dataclasses.replace(controllers, failsafe=failsafe), faults


def case_setup(case: str, fault_at_s: float) -> tuple[ControllerParameters, list[Fault], bool]:
    """The controllers, the faults and whether the supervisor runs, for ``case`` with its fault at
    ``fault_at_s`` (the pump lost; the castered cases: both hoses burst; none for ``front``)."""
    if case not in CASES:
        raise ValueError(f"case {case!r} is not one of {', '.join(CASES)}")
    pump_lost = Fault(PUMP_LOSS, "", 0.0, True, fault_at_s)
    if case in ("front", "none"):
        return controller_parameters("single_rack"), [] if case == "front" else [pump_lost], case == "front"
    if not case.startswith("castered"):
        return (*fallback_setup(case, pump_lost), True)
    controllers, faults = fallback_setup("rear_axle", Fault(HOSE_BURST, "ab", 0.0, True, fault_at_s))
    if case == "castered_6_24":
        controllers = dataclasses.replace(
            controllers, failsafe=dataclasses.replace(controllers.failsafe, castered_front_filter="castered"))
    return controllers, faults, True


def run_case(case: str, speed_m_s: float, fault_at_s: float, seed: int = 1) -> ClosedLoopRun:
    """One lane change of ``case`` at ``speed_m_s``, its fault at ``fault_at_s`` (case_setup)."""
    controllers, faults, supervise = case_setup(case, fault_at_s)
    scenario = Scenario("double_lane_change", speed_m_s, ENGINE_SPEED_RPM, LANE_OFFSET_M, 0.0, 0.0)
    return run_closed_loop(
        fl60_parameters("single_rack"), scenario, controllers, DURATION_S, seed, faults=faults,
        supervise=supervise,
    )


#: Lane keeping after a loss: the roads (lane_keep's curve radius, m; 0 straight), speeds, fallbacks and targets.
LANE_KEEP_ROADS_M = {"straight": 0.0, "curve 250 m": 250.0}
LANE_KEEP_SPEEDS_M_S = (15.0, 25.0)
LANE_KEEP_CASES = ("front", "rear_axle", "clutch", "braking")
LANE_KEEP_FAULT_AT_S = 2.0
LANE_KEEP_DURATION_S = 20.0
#: Largest distance of the front axle from the lane centre after the loss, m (the fail-safe's acceptance).
LANE_KEEP_TARGETS_M = {"rear_axle": 0.5, "clutch": 1.0}


def lane_keep_row(road: str, speed_m_s: float, case: str, seed: int = 1) -> dict[str, Any]:
    """Lane keeping on ``road`` at ``speed_m_s`` with ``case``'s loss at LANE_KEEP_FAULT_AT_S: how far the front
    axle strays from the lane centre after it, and the mode the supervisor ended in."""
    controllers, faults, supervise = case_setup(case, LANE_KEEP_FAULT_AT_S)
    radius_m = LANE_KEEP_ROADS_M[road]
    scenario = Scenario("lane_keep", speed_m_s, ENGINE_SPEED_RPM, radius_m, 0.0, 0.0)
    truck = fl60_parameters("single_rack")
    run = run_closed_loop(truck, scenario, controllers, LANE_KEEP_DURATION_S, seed, faults=faults,
                          supervise=supervise)
    offset = front_axle_path_offset_m(truck, scenario, run, run.time_s >= LANE_KEEP_FAULT_AT_S)
    return {"road": road, "speed_m_s": speed_m_s, "case": case, "front_axle_offset_max_m": offset,
            "target_m": LANE_KEEP_TARGETS_M.get(case), "final_mode": Mode(int(run.failsafe_mode[-1])).name,
            "rear_wheel_angle_peak_rad": float(np.max(np.abs(run.rear_wheel_angle_rad)))}


def lane_keep_table(rows: list[dict[str, Any]]) -> str:
    """The lane-keeping table as text."""
    header = f"{'road':<13}{'speed':>6} {'case':<11}{'front axle off m':>17}{'target m':>9}  {'final mode':<21}"
    return _text_table(header, (
        f"{r['road']:<13}{r['speed_m_s']:>6.1f} {r['case']:<11}{r['front_axle_offset_max_m']:>17.3f}"
        f"{_fmt(r['target_m'], 1):>9}  {r['final_mode']:<21}" for r in rows))


#: Pulling over after a loss: speeds and fallbacks (the lane-keeping ones, the loss at the same time).
PULL_OVER_SPEEDS_M_S = (15.0, 25.0)
PULL_OVER_DURATION_S = 30.0


def pull_over_row(speed_m_s: float, case: str, seed: int = 1) -> dict[str, Any]:
    """Pulling over at ``speed_m_s`` with ``case``'s loss at LANE_KEEP_FAULT_AT_S: whether the truck stands on the
    shoulder, body within its lines, and never crossed its own lane's left line (the body's edges from the centre
    of gravity and its half width; the heading is small)."""
    controllers, faults, supervise = case_setup(case, LANE_KEEP_FAULT_AT_S)
    lines = road()
    half_m = 0.5 * lines.vehicle_width_m
    scenario = Scenario("pull_over", speed_m_s, ENGINE_SPEED_RPM, lines.shoulder_centre_m, 0.0, 0.0)
    run = run_closed_loop(fl60_parameters("single_rack"), scenario, controllers, PULL_OVER_DURATION_S, seed,
                          faults=faults, supervise=supervise)
    y = run.lateral_position_m
    standing = run.speed_m_s == 0.0
    final_y = float(y[-1])
    on_shoulder = bool(standing[-1]) and (-0.5 * lines.lane_width_m - lines.shoulder_width_m + half_m <= final_y
                                          <= -0.5 * lines.lane_width_m - half_m)
    left_margin = 0.5 * lines.lane_width_m - float(np.max(y + half_m))
    return {"speed_m_s": speed_m_s, "case": case, "stood_at_s": float(run.time_s[np.argmax(standing)])
            if standing.any() else None, "final_lateral_m": final_y, "on_shoulder": on_shoulder,
            "left_line_margin_m": left_margin, "crossed_left_line": left_margin < 0.0,
            "final_mode": Mode(int(run.failsafe_mode[-1])).name}


def pull_over_table(rows: list[dict[str, Any]]) -> str:
    """The pull-over table as text."""
    header = (f"{'speed':>6} {'case':<11}{'stood at s':>11}{'final y m':>10}{'on shoulder':>12}"
              f"{'left line margin m':>19}  {'final mode':<21}")
    return _text_table(header, (
        f"{r['speed_m_s']:>6.1f} {r['case']:<11}{_fmt(r['stood_at_s'], 1):>11}{r['final_lateral_m']:>10.2f}"
        f"{'yes' if r['on_shoulder'] else 'no':>12}{r['left_line_margin_m']:>19.2f}  {r['final_mode']:<21}"
        for r in rows))


#: The gentle steering of the yaw-tracking table: speeds, desired lateral accelerations, the handwheel frequency.
YAW_SPEEDS_M_S = (10.0, 15.0, 20.0, 25.0)
YAW_ACCELERATIONS_G = (0.05, 0.1)
YAW_FREQUENCY_HZ = 0.3
YAW_DURATION_S = 12.0
YAW_SETTLE_S = 2.0  # the error counts from here (the fault at 0.5 s, the hand-over after it)
#: Front (what is lost) and the castered front's filter of each yaw-tracking run.
YAW_CASES = (("locked", "locked"), ("castered", "locked"), ("castered", "castered"))
#: Large steering (figure 6.11): where the tires or the rear axle's angle saturate; feedforward alone against
#: feedforward and feedback (6.26), front locked.
YAW_LARGE_G = 0.3
GRAVITY_M_S2 = 9.81


def yaw_tracking_row(speed_m_s: float, acceleration_g: float, front: str, castered_front_filter: str,
                     seed: int = 1, *, feedback: bool = True) -> dict[str, Any]:
    """One sinusoid with the front lost at 0.5 s (``locked``: the pump; ``castered``: both hoses), the
    handwheel sized so the desired yaw rate (6.12) peaks at ``acceleration_g`` of lateral acceleration; without
    ``feedback``, the feedforward alone (6.26's gain 0)."""
    base = controller_parameters("single_rack")
    failsafe = dataclasses.replace(base.failsafe, castered_front_filter=castered_front_filter,
                                   yaw_rate_gain_s=base.failsafe.yaw_rate_gain_s if feedback else 0.0)
    controllers = dataclasses.replace(base, failsafe=failsafe)
    steady_yaw_gain = failsafe.vehicle.steady_yaw_gains(speed_m_s)[0]
    front_angle_rad = acceleration_g * GRAVITY_M_S2 / speed_m_s / steady_yaw_gain
    handwheel_rad = front_angle_rad * base.handwheel.steering_ratio(speed_m_s)
    lost = Fault(HOSE_BURST, "ab", 0.0, True, 0.5) if front == "castered" else Fault(PUMP_LOSS, "", 0.0, True, 0.5)
    scenario = Scenario("sinusoid", speed_m_s, ENGINE_SPEED_RPM, 0.0, handwheel_rad, YAW_FREQUENCY_HZ)
    run = run_closed_loop(fl60_parameters("single_rack"), scenario, controllers, YAW_DURATION_S, seed, faults=[lost])
    after = run.time_s >= YAW_SETTLE_S
    error = run.yaw_rate_rad_s[after] - run.desired_yaw_rate_rad_s[after]
    desired = run.desired_yaw_rate_rad_s[after]
    return {
        "speed_m_s": speed_m_s, "acceleration_g": acceleration_g, "front": front, "feedback": feedback,
        "filter": "6.24" if front == "castered" and castered_front_filter == "castered" else "6.16",
        "taken_for_castered": bool(np.any(run.front_castered)),
        "yaw_rate_error_share": float(np.sqrt(np.mean(error**2)) / np.sqrt(np.mean(desired**2))),
        "rear_wheel_angle_peak_rad": float(np.max(np.abs(run.rear_wheel_angle_rad))),
        "front_wheel_angle_range_rad": float(np.ptp(run.front_wheel_angle_rad[after])),
    }


def yaw_table(rows: list[dict[str, Any]]) -> str:
    """The yaw-tracking table as text."""
    header = (f"{'speed':>6} {'g':>5}  {'front':<9}{'filter':<7}{'taken for':<10}{'yaw err/desired':>16}"
              f"{'rear deg':>9}{'front range deg':>16}")
    return _text_table(header, (
        f"{r['speed_m_s']:>6.1f} {r['acceleration_g']:>5.2f}  {r['front']:<9}{r['filter']:<7}"
        f"{'castered' if r['taken_for_castered'] else 'locked':<10}{r['yaw_rate_error_share']:>16.3f}"
        f"{np.degrees(r['rear_wheel_angle_peak_rad']):>9.2f}{np.degrees(r['front_wheel_angle_range_rad']):>16.2f}"
        for r in rows))


def yaw_large_rows(seed: int = 1) -> list[dict[str, Any]]:
    """YAW_LARGE_G at every yaw-tracking speed, front locked: 6.16 alone and with 6.26, and the share of the
    feedforward's RMS error the feedback leaves."""
    rows = []
    for speed in YAW_SPEEDS_M_S:
        alone, both = (yaw_tracking_row(speed, YAW_LARGE_G, "locked", "locked", seed, feedback=f)
                       for f in (False, True))
        rows.append({"speed_m_s": speed, "acceleration_g": YAW_LARGE_G,
                     "feedforward_error_share": alone["yaw_rate_error_share"],
                     "with_feedback_error_share": both["yaw_rate_error_share"],
                     "feedback_over_feedforward": both["yaw_rate_error_share"] / alone["yaw_rate_error_share"],
                     "rear_wheel_angle_peak_rad": both["rear_wheel_angle_peak_rad"]})
    return rows


def yaw_large_table(rows: list[dict[str, Any]]) -> str:
    """The large-steering table as text."""
    header = f"{'speed':>6} {'g':>5}{'ff err/desired':>15}{'ff+fb err/desired':>18}{'fb/ff':>7}{'rear deg':>9}"
    return _text_table(header, (
        f"{r['speed_m_s']:>6.1f} {r['acceleration_g']:>5.2f}{r['feedforward_error_share']:>15.3f}"
        f"{r['with_feedback_error_share']:>18.3f}{r['feedback_over_feedforward']:>7.2f}"
        f"{np.degrees(r['rear_wheel_angle_peak_rad']):>9.2f}" for r in rows))


#: False alarms: healthy runs of every kind of driving (the sim's scenarios), each sensor's noise at
#: FALSE_ALARM_NOISE_FACTOR times the nominal, seeds 1..FALSE_ALARM_SEEDS; 20 runs in all.
FALSE_ALARM_SCENARIOS = {
    "double lane change 10 m/s": Scenario("double_lane_change", 10.0, ENGINE_SPEED_RPM, LANE_OFFSET_M, 0.0, 0.0),
    "double lane change 20 m/s": Scenario("double_lane_change", 20.0, ENGINE_SPEED_RPM, LANE_OFFSET_M, 0.0, 0.0),
    "figure eight 10 m/s": Scenario("figure_eight", 10.0, 1000.0, 25.0, 0.0, 0.0),
    "lane keeping, 250 m curve, 25 m/s": Scenario("lane_keep", 25.0, ENGINE_SPEED_RPM, 250.0, 0.0, 0.0),
    "dry park": Scenario("dry_park", 0.0, 2500.0, 0.0, 6.0, 0.5),
}
FALSE_ALARM_SEEDS = 4
FALSE_ALARM_NOISE_FACTOR = 2.0
FALSE_ALARM_DURATION_S = 10.0


def false_alarm_row(name: str, seed: int, faults: Sequence[Fault] = ()) -> dict[str, Any]:
    """One run of FALSE_ALARM_SCENARIOS[``name``] with ``faults`` (none: healthy): when the supervisor, once
    armed (every input heard for ``arm_after_s``), first left NORMAL, and the worst mode it reached."""
    controllers = controller_parameters("single_rack")
    truck = with_sensor_noise(fl60_parameters("single_rack"), FALSE_ALARM_NOISE_FACTOR)
    run = run_closed_loop(truck, FALSE_ALARM_SCENARIOS[name], controllers, FALSE_ALARM_DURATION_S, seed,
                          faults=faults)
    armed = run.time_s >= controllers.failsafe.arm_after_s
    alarms = np.flatnonzero(armed & (run.failsafe_mode != Mode.NORMAL))
    return {"scenario": name, "seed": seed, "alarm_at_s": float(run.time_s[alarms[0]]) if alarms.size else None,
            "worst_mode": Mode(int(np.max(run.failsafe_mode[armed]))).name,
            "flow_residual_ratio_max": flow_residual_ratio_max(run, controllers.failsafe)}


def false_alarm_table(rows: list[dict[str, Any]]) -> str:
    """The false-alarm runs as text."""
    header = f"{'scenario':<36}{'seed':>5}  {'first alarm s':>13}  {'worst mode':<20}  {'flow residual':>13}"
    return _text_table(header, (f"{r['scenario']:<36}{r['seed']:>5}  {_fmt(r['alarm_at_s']):>13}  {r['worst_mode']:<20}"
                                f"  {r['flow_residual_ratio_max']:>13.2f}" for r in rows))


@dataclasses.dataclass(frozen=True)
class MatrixFault:
    """A fault of the matrix: what is injected, and what the supervisor should make of it.

    ``front`` faults lose the front on the move (REAR_AXLE) and only degrade it at standstill; the others
    degrade. ``names`` are the supervisor's fault names that identify the cause; empty where no detector that
    could name it exists (a stuck pump-speed or a noisy position reading).
    """

    label: str
    kind: str
    target: str = ""
    magnitude: float = 0.0
    front: bool = True
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        unknown = sorted(set(self.names) - FRONT_FAULT_NAMES - REPORTED_CONDITION_NAMES)
        if unknown:
            raise ValueError(f"fault {self.label}: {', '.join(unknown)} is no name the supervisor reports "
                             f"({', '.join(sorted(FRONT_FAULT_NAMES | REPORTED_CONDITION_NAMES))})")


MATRIX_FAULTS = (
    MatrixFault("pump_loss", PUMP_LOSS, names=("pump_speed_low",)),
    MatrixFault("swash_plate_stuck", SWASH_PLATE_STUCK, names=("swash_plate_not_following",)),
    MatrixFault("valve_stuck", VALVE_STUCK, names=("swash_plate_not_following",)),
    MatrixFault("hose_burst:a", HOSE_BURST, "a", names=("charge_pressure_low",)),
    MatrixFault("sensor_stuck:piston_position", SENSOR_STUCK, "piston_position", names=("piston_not_following_flow",)),
    MatrixFault("sensor_drift:piston_position:0.1", SENSOR_DRIFT, "piston_position", 0.1,
                names=("piston_not_following_flow",)),
    MatrixFault("sensor_dropout:piston_position", SENSOR_DROPOUT, "piston_position", names=("controller_holding",)),
    MatrixFault("sensor_stuck:pump_speed", SENSOR_STUCK, "pump_speed", front=False),
    MatrixFault("sensor_noise:piston_position:0.01", SENSOR_NOISE, "piston_position", 0.01, front=False),
    MatrixFault("sensor_dropout:vehicle_speed", SENSOR_DROPOUT, "vehicle_speed", front=False,
                names=("vehicle_state_missing",)),
    MatrixFault("rear_actuator_unavailable", REAR_ACTUATOR_UNAVAILABLE, front=False,
                names=("rear_axle_unavailable",)),
)
#: The matrix's driving (four manoeuvres): name, scenario, and the path whose distance is the lateral offset.
MATRIX_SCENARIOS = {
    "lane keeping 25 m/s": Scenario("lane_keep", 25.0, ENGINE_SPEED_RPM, 0.0, 0.0, 0.0),
    "double lane change 10 m/s": Scenario("double_lane_change", 10.0, ENGINE_SPEED_RPM, LANE_OFFSET_M, 0.0, 0.0),
    "figure eight 10 m/s": FALSE_ALARM_SCENARIOS["figure eight 10 m/s"],
    "dry park": FALSE_ALARM_SCENARIOS["dry park"],
}
MATRIX_SEEDS = (1, 2, 3)
MATRIX_FAULT_AT_S = 2.0
MATRIX_DURATION_S = 6.0
#: Detection within this of the fault (an upper bound of the time from its first effect on a measured signal).
MATRIX_DETECTION_TARGET_S = 0.05


def scenario_path(scenario: Scenario, run: ClosedLoopRun) -> np.ndarray | None:
    """The path ``scenario``'s driver follows, long enough for ``run`` (None: the driver follows none)."""
    length_m = float(np.max(run.x_m)) + 50.0
    if scenario.kind == "lane_keep":
        return lane_keep_path(scenario.path_size_m, length_m + scenario.path_size_m)
    if scenario.kind == "double_lane_change":
        return double_lane_change_path(scenario.path_size_m, length_m)
    return None


def _path_offset_m(scenario: Scenario, run: ClosedLoopRun, after: np.ndarray) -> float | None:
    """The centre of gravity's largest distance from the scenario's path after the fault (None: no path)."""
    path = scenario_path(scenario, run)
    if path is None:
        return None
    return float(np.max(distance_to_path_m(path, run.x_m[after], run.lateral_position_m[after])))


def front_axle_path_offset_m(truck: TruckParameters, scenario: Scenario, run: ClosedLoopRun,
                             after: np.ndarray) -> float:
    """The front axle's largest distance from the scenario's path over the steps ``after``; ValueError for a
    scenario whose driver follows no path."""
    path = scenario_path(scenario, run)
    if path is None:
        raise ValueError(f"scenario {scenario.kind!r} follows no path: no lane to measure the offset from")
    front_x = run.x_m + truck.vehicle.front_axle_x_m * np.cos(run.heading_rad)
    front_y = run.lateral_position_m + truck.vehicle.front_axle_x_m * np.sin(run.heading_rad)
    return float(np.max(distance_to_path_m(path, front_x[after], front_y[after])))


def fault_matrix_row(scenario_name: str, fault: MatrixFault, seed: int) -> dict[str, Any]:
    """One fault of the matrix in one scenario: when the supervisor left NORMAL after it and what it named,
    the worst mode against the expected, the true tracking error then and the lateral offset after it."""
    scenario = MATRIX_SCENARIOS[scenario_name]
    injected = Fault(fault.kind, fault.target, fault.magnitude, True, MATRIX_FAULT_AT_S)
    run = run_closed_loop(fl60_parameters("single_rack"), scenario, controller_parameters("single_rack"),
                          MATRIX_DURATION_S, seed, faults=[injected])
    standstill = scenario.speed_m_s == 0.0
    expected = Mode.REAR_AXLE if fault.front and not standstill else Mode.DEGRADED
    after = run.time_s >= MATRIX_FAULT_AT_S
    detection = next(((t, mode, names) for t, mode, names in run.failsafe_changes
                      if t >= MATRIX_FAULT_AT_S and mode != Mode.NORMAL.name), None)
    worst = Mode(int(np.max(run.failsafe_mode[after])))
    row: dict[str, Any] = {
        "scenario": scenario_name, "fault": fault.label, "seed": seed, "expected_mode": expected.name,
        "worst_mode": worst.name, "detected_after_s": None, "named": [], "named_right": None,
        "true_error_at_detection_m": None, "lateral_offset_max_m": _path_offset_m(scenario, run, after),
    }
    if detection is not None:
        at = int(np.searchsorted(run.time_s, detection[0]))
        row.update(detected_after_s=detection[0] - MATRIX_FAULT_AT_S, named=list(detection[2]),
                   true_error_at_detection_m=float(abs(run.error_true_m[at])),
                   named_right=bool(set(fault.names) & set(detection[2])) if fault.names else None)
    return row


def fault_matrix_table(rows: list[dict[str, Any]]) -> str:
    """The matrix as text, one row a run."""
    header = (f"{'scenario':<27}{'fault':<35}{'seed':>4} {'detected s':>10} {'worst mode':<11}{'expected':<10}"
              f"{'err mm':>7} {'offset m':>8}  named")
    def error_mm(r: dict[str, Any]) -> str:
        return _fmt(None if r["true_error_at_detection_m"] is None else 1e3 * r["true_error_at_detection_m"], 2)

    return _text_table(header, (
        f"{r['scenario']:<27}{r['fault']:<35}{r['seed']:>4} {_fmt(r['detected_after_s']):>10} {r['worst_mode']:<11}"
        f"{r['expected_mode']:<10}{error_mm(r):>7} {_fmt(r['lateral_offset_max_m'], 2):>8}  "
        f"{', '.join(r['named']) or '-'}" for r in rows))


def _text_table(header: str, lines: Iterable[str]) -> str:
    return "\n".join([header, "-" * len(header), *lines])


def cone_clearance_m(run: ClosedLoopRun, gates: Sequence[Gate], vehicle_width_m: float) -> float:
    """Worst of the lanes: centre offset from the lane's middle plus half the truck minus half the lane, m."""
    worst = -np.inf
    for gate in gates:
        inside = (run.x_m >= gate.x_start_m) & (run.x_m <= gate.x_end_m)
        if inside.any():
            offset = np.abs(run.lateral_position_m[inside] - gate.y_m)
            worst = max(worst, float(np.max(offset)) + 0.5 * (vehicle_width_m - gate.width_m))
    return float(worst)


def figures(run: ClosedLoopRun, fault_at_s: float, vehicle_width_m: float) -> dict[str, Any]:
    """The figures of one run (see the module's text)."""
    path = double_lane_change_path(LANE_OFFSET_M, float(run.x_m[-1]) + 10.0)
    path_y = np.interp(run.x_m, path[:, 0], path[:, 1])
    after = run.time_s >= fault_at_s
    yaw_error = run.yaw_rate_rad_s[after] - run.desired_yaw_rate_rad_s[after]
    modes = run.failsafe_mode
    left_normal = np.flatnonzero(modes != Mode.NORMAL)
    final = Mode(int(modes[-1]))
    reached = np.flatnonzero(modes == final)
    return {
        "cone_clearance_m": cone_clearance_m(run, double_lane_change_gates(LANE_OFFSET_M, vehicle_width_m),
                                             vehicle_width_m),
        "path_offset_max_m": float(np.max(np.abs(run.lateral_position_m - path_y))),
        "yaw_rate_error_rms_rad_s": float(np.sqrt(np.mean(yaw_error**2))),
        "final_mode": final.name,
        "left_normal_after_fault_s": float(run.time_s[left_normal[0]] - fault_at_s) if left_normal.size else None,
        "final_mode_after_fault_s": float(run.time_s[reached[0]] - fault_at_s) if final is not Mode.NORMAL else None,
        "front_castered": bool(np.any(run.front_castered)),
        "front_wheel_angle_after_fault_rad": float(np.ptp(run.front_wheel_angle_rad[after])),
        "rear_wheel_angle_peak_rad": float(np.max(np.abs(run.rear_wheel_angle_rad))),
        "yaw_moment_peak_nm": float(np.max(np.abs(run.yaw_moment_request_nm))),
    }


def _fmt(value: float | str | None, digits: int = 3) -> str:
    if value is None:
        return "n/a"
    return value if isinstance(value, str) else f"{value:.{digits}f}"


def table(rows: list[dict[str, Any]]) -> str:
    """The benchmark table as text."""
    header = (f"{'speed':>6} {'case':<19}{'cone m':>8}{'path max m':>11}{'yaw rms':>9}  {'final mode':<21}"
              f"{'t mode s':>9} {'front':<9}{'rear deg':>9}{'Mz kNm':>8}")
    return _text_table(header, (
        f"{r['speed_m_s']:>6.1f} {r['case']:<19}{_fmt(r['cone_clearance_m'], 2):>8}"
        f"{_fmt(r['path_offset_max_m'], 2):>11}{_fmt(r['yaw_rate_error_rms_rad_s'], 4):>9}  "
        f"{r['final_mode'] + ('' if r['case'] != 'none' else ' *'):<21}{_fmt(r['final_mode_after_fault_s'], 2):>9}"
        f" {'castered' if r['front_castered'] else 'locked':<9}"
        f"{np.degrees(r['rear_wheel_angle_peak_rad']):>9.2f}{r['yaw_moment_peak_nm'] / 1e3:>8.2f}"
        for r in rows))


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``bench_failsafe [--json FILE] [--speeds M_S ...] [--fault-at S]``."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", type=Path, help="write the rows and the machine here")
    parser.add_argument("--speeds", type=float, nargs="+", default=[10.0, 20.0], metavar="M_S")
    parser.add_argument("--fault-at", type=float, default=0.5, metavar="SECONDS",
                        help="when the pump is lost (before the first lane change at 0.5 s)")
    args = parser.parse_args(argv)
    width = road().vehicle_width_m
    start = time.perf_counter()
    rows = []
    for speed in args.speeds:
        for case in CASES:
            run = run_case(case, speed, args.fault_at)
            rows.append({"speed_m_s": speed, "case": case, **figures(run, args.fault_at, width)})
    yaw_rows = [yaw_tracking_row(speed, g, front, castered_filter) for speed in YAW_SPEEDS_M_S
                for g in YAW_ACCELERATIONS_G for front, castered_filter in YAW_CASES]
    large_rows = yaw_large_rows()
    lane_rows = [lane_keep_row(road, speed, case) for road in LANE_KEEP_ROADS_M for speed in LANE_KEEP_SPEEDS_M_S
                 for case in LANE_KEEP_CASES]
    pull_rows = [pull_over_row(speed, case) for speed in PULL_OVER_SPEEDS_M_S for case in LANE_KEEP_CASES]
    alarm_rows = [false_alarm_row(name, seed) for name in FALSE_ALARM_SCENARIOS
                  for seed in range(1, FALSE_ALARM_SEEDS + 1)]
    matrix_rows = [fault_matrix_row(name, fault, seed) for name in MATRIX_SCENARIOS for fault in MATRIX_FAULTS
                   for seed in MATRIX_SEEDS]
    wall_s = time.perf_counter() - start
    host = machine()
    print(f"machine: {host['platform']}, {host['cpu']}, Python {host['python']}, commit {host['commit']}")
    print(f"baseline: 'front', the DC steer-by-wire without a fault; ISO 3888-1 lane change, {LANE_OFFSET_M} m, "
          f"pump lost (castered: both hoses burst) at {args.fault_at:g} s; ROS-free lockstep at 1 kHz, seed 1; "
          f"{wall_s:.0f} s of wall time")
    print("cone m: worst clearance of the three lanes (> 0 touches a cone); yaw rms: yaw rate minus eq. 6.12, rad/s;"
          " t mode: fault to final mode; front: as the supervisor takes it; * decided, not applied")
    print(table(rows))
    print(f"\nyaw tracking: a {YAW_FREQUENCY_HZ:g} Hz handwheel sinusoid, the desired yaw rate (6.12) at the given "
          f"lateral acceleration; the front lost at 0.5 s (locked: the pump; castered: both hoses burst); "
          f"RMS of yaw rate minus desired over RMS of desired after {YAW_SETTLE_S:g} s")
    print(yaw_table(yaw_rows))
    print(f"\nlarge steering (figure 6.11): {YAW_LARGE_G:g} g, front locked; the feedforward (6.16) alone and with "
          "the yaw-rate feedback (6.26); fb/ff: the share of the feedforward's error the feedback leaves")
    print(yaw_large_table(large_rows))
    print(f"\nlane keeping: the driver holds the lane centre, the front lost at {LANE_KEEP_FAULT_AT_S:g} s (the pump;"
          " clutch and braking: the rear actuator too); front axle off: its largest distance from the lane "
          "centre after the loss")
    print(lane_keep_table(lane_rows))
    print(f"\npulling over: from lane keeping onto the right shoulder, then braking to a stand, the front lost at "
          f"{LANE_KEEP_FAULT_AT_S:g} s as above; on shoulder: standing with the body between the shoulder's lines; "
          "left line margin: from the lane's left line to the body's left side at its closest (< 0 crossed)")
    print(pull_over_table(pull_rows))
    alarms = sum(r["alarm_at_s"] is not None for r in alarm_rows)
    print(f"\nfalse alarms: healthy runs, every sensor's noise x{FALSE_ALARM_NOISE_FACTOR:g}, "
          f"{FALSE_ALARM_DURATION_S:g} s; the supervisor leaving NORMAL once armed: {alarms} of {len(alarm_rows)} "
          "(target 0); flow residual: the largest share of its threshold once armed (1 is a fault)")
    print(false_alarm_table(alarm_rows))
    print(f"\nfault matrix: each fault at {MATRIX_FAULT_AT_S:g} s, {MATRIX_DURATION_S:g} s runs; detected: the "
          f"supervisor leaving NORMAL after it (target {MATRIX_DETECTION_TARGET_S * 1e3:g} ms); expected: REAR_AXLE "
          "for a front fault on the move, DEGRADED at standstill and for the rest; err: true tracking error then; "
          "offset: from the path after the fault")
    print(fault_matrix_table(matrix_rows))
    if args.json is not None:
        document = {"machine": host, "fault_at_s": args.fault_at, "vehicle_width_m": width, "wall_s": wall_s,
                    "rows": rows, "yaw_tracking_rows": yaw_rows, "yaw_large_rows": large_rows,
                    "lane_keep_rows": lane_rows, "pull_over_rows": pull_rows, "false_alarm_rows": alarm_rows,
                    "fault_matrix_rows": matrix_rows,
                    "fault_matrix_detection_target_s": MATRIX_DETECTION_TARGET_S,
                    "false_alarm_noise_factor": FALSE_ALARM_NOISE_FACTOR}
        args.json.write_text(json.dumps(document, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
