"""The simulated driver's paths: lane keeping's road against its closed form, a truck that keeps its lane, and
pulling over onto the shoulder and braking to a stand there."""

from __future__ import annotations

import math

import numpy as np

from dcsteer_bench.ros_free_loop import controller_parameters, run_closed_loop
from dcsteer_plant.driver import (
    LANE_KEEP_STRAIGHT_M,
    Driver,
    Scenario,
    distance_to_path_m,
    lane_keep_path,
    pull_over_geometry_m,
    pull_over_path,
)
from dcsteer_plant.truck_parameters import fl60_parameters


def test_the_lane_keeping_road_is_straight_then_an_arc_of_its_radius_tangent_to_it() -> None:
    path = lane_keep_path(250.0, 600.0)
    straight = path[path[:, 0] <= LANE_KEEP_STRAIGHT_M]
    assert np.all(straight[:, 1] == 0.0)
    curve = path[len(straight):]
    # Every point of the curve is 250 m from the centre (100, 250) and to the left of the straight.
    assert np.allclose(np.hypot(curve[:, 0] - LANE_KEEP_STRAIGHT_M, curve[:, 1] - 250.0), 250.0)
    assert np.all(curve[:, 1] > 0.0)
    steps = np.hypot(*np.diff(path, axis=0).T)
    assert np.allclose(steps, 0.5, atol=1e-3)  # evenly spaced, no jump where the arc begins
    assert np.all(lane_keep_path(0.0, 300.0)[:, 1] == 0.0)


def test_the_distance_to_a_path_is_the_distance_to_its_nearest_segment() -> None:
    path = lane_keep_path(250.0, 600.0)
    assert np.allclose(distance_to_path_m(path, np.array([50.0, 50.0]), np.array([0.3, -1.2])), [0.3, 1.2])
    # On the arc's centre line through 30 degrees: the radial distance to the circle.
    angle = math.radians(30.0)
    for radius in (249.0, 251.5):
        x, y = LANE_KEEP_STRAIGHT_M + radius * math.sin(angle), 250.0 - radius * math.cos(angle)
        assert abs(distance_to_path_m(path, np.array([x]), np.array([y]))[0] - abs(radius - 250.0)) < 1e-3


def test_the_truck_keeps_the_centre_of_a_straight_lane() -> None:
    truck = fl60_parameters("single_rack")
    scenario = Scenario("lane_keep", 25.0, 1400.0, 0.0, 0.0, 0.0)
    run = run_closed_loop(truck, scenario, controller_parameters("single_rack", "arc2"), 8.0, seed=1)
    assert np.max(run.x_m) > 190.0  # it drove on at 25 m/s
    assert np.max(np.abs(run.lateral_position_m)) < 0.05


def test_the_pull_over_path_moves_onto_the_shoulder_by_half_a_cosine_and_the_driver_brakes_once_there() -> None:
    path = pull_over_path(3.355, 100.0, 125.0, 400.0)
    x, y = path[:, 0], path[:, 1]
    assert np.all(y[x <= 100.0] == 0.0) and np.allclose(y[x >= 225.0], -3.355)
    assert np.all(np.diff(y) <= 0.0)  # only ever to the right
    assert abs(np.interp(162.5, x, y) + 0.5 * 3.355) < 1e-9  # half way at half the move
    params = fl60_parameters("single_rack")
    scenario = Scenario("pull_over", 25.0, 1400.0, 3.355, 0.0, 0.0)
    start_m, shift_m = pull_over_geometry_m(scenario, params.driver)
    assert (start_m, shift_m) == (25.0 * params.driver.pull_over_start_s, 25.0 * params.driver.pull_over_shift_s)
    driver = Driver(scenario, params.driver, params.vehicle)
    assert driver.deceleration_m_s2(start_m + shift_m - 0.01) == 0.0
    assert driver.deceleration_m_s2(start_m + shift_m) == params.driver.pull_over_deceleration_m_s2
    lane_keep = Driver(Scenario("lane_keep", 25.0, 1400.0, 0.0, 0.0, 0.0), params.driver, params.vehicle)
    assert lane_keep.deceleration_m_s2(1e6) == 0.0


def test_the_truck_pulls_over_and_stands_on_the_shoulders_line_where_the_braking_distance_says() -> None:
    truck = fl60_parameters("single_rack")
    scenario = Scenario("pull_over", 15.0, 1400.0, 3.355, 0.0, 0.0)
    run = run_closed_loop(truck, scenario, controller_parameters("single_rack", "arc2"), 20.0, seed=1)
    start_m, shift_m = pull_over_geometry_m(scenario, truck.driver)
    braking_m = 15.0**2 / (2.0 * truck.driver.pull_over_deceleration_m_s2)
    assert run.speed_m_s[-1] == 0.0 and abs(run.lateral_position_m[-1] + 3.355) < 0.05
    assert abs(run.x_m[-1] - (start_m + shift_m + braking_m)) < 0.5  # braked from the end of the move
    assert np.max(run.lateral_position_m) < 0.05  # never left of the lane's centre
