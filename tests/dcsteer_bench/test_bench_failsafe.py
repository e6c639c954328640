"""The false-alarm rows of `bench failsafe`: what they count is the supervisor's own verdict."""

from __future__ import annotations

import dataclasses

import pytest

from dcsteer_bench.bench_failsafe import (
    FALSE_ALARM_SCENARIOS,
    MATRIX_DETECTION_TARGET_S,
    MATRIX_FAULTS,
    MatrixFault,
    false_alarm_row,
    fault_matrix_row,
    with_sensor_noise,
)
from dcsteer_plant.faults import PUMP_LOSS, Fault
from dcsteer_plant.truck_parameters import fl60_parameters


def test_the_noise_factor_scales_every_channels_noise_and_nothing_else() -> None:
    nominal = fl60_parameters("single_rack")
    noisy = with_sensor_noise(nominal, 2.0)
    for field in dataclasses.fields(nominal.sensors):
        before, after = getattr(nominal.sensors, field.name), getattr(noisy.sensors, field.name)
        assert after.noise_std == pytest.approx(2.0 * before.noise_std)
        assert dataclasses.replace(after, noise_std=before.noise_std) == before
    assert dataclasses.replace(noisy, sensors=nominal.sensors) == nominal


def test_a_healthy_figure_eight_raises_no_alarm_and_a_lost_pump_does() -> None:
    """The 10 m/s figure eight's first turn holds the swash plate at its stop against the relief: the charge
    pressure must hold, so the supervisor stays NORMAL; the same run with the pump lost is an alarm."""
    name = "figure eight 10 m/s"
    assert name in FALSE_ALARM_SCENARIOS
    healthy = false_alarm_row(name, 1)
    assert healthy["alarm_at_s"] is None
    assert healthy["worst_mode"] == "NORMAL"
    lost = false_alarm_row(name, 1, faults=[Fault(PUMP_LOSS, "", 0.0, True, 2.0)])
    assert lost["alarm_at_s"] is not None and 2.0 <= lost["alarm_at_s"] < 2.2
    assert lost["worst_mode"] in ("REAR_AXLE", "CLUTCH", "DIFFERENTIAL_BRAKING", "SAFE_STOP")


def test_a_position_sensor_lost_at_speed_is_caught_at_once_and_the_truck_keeps_its_lane() -> None:
    """The controllers hold zero flow once the sensor is gone: the lost front stays where it was while the rear
    axle steers (a held beta stroked it 3.9 deg and put the truck 6.7 m off its lane)."""
    (fault,) = [f for f in MATRIX_FAULTS if f.label == "sensor_dropout:piston_position"]
    row = fault_matrix_row("lane keeping 25 m/s", fault, 1)
    assert row["detected_after_s"] is not None and row["detected_after_s"] <= MATRIX_DETECTION_TARGET_S
    assert row["named_right"] is True and "controller_holding" in row["named"]
    assert (row["worst_mode"], row["expected_mode"]) == ("REAR_AXLE", "REAR_AXLE")
    assert row["lateral_offset_max_m"] < 0.5


def test_a_lost_wheel_speed_in_a_lane_change_degrades_and_the_driver_keeps_steering() -> None:
    """The speed only schedules the steering ratio: without it the setpoint keeps following the handwheel (it
    froze the setpoint before, and the truck left the 10 m/s lane change's path by 9.8 m)."""
    (fault,) = [f for f in MATRIX_FAULTS if f.label == "sensor_dropout:vehicle_speed"]
    row = fault_matrix_row("double lane change 10 m/s", fault, 1)
    assert (row["worst_mode"], row["named"]) == ("DEGRADED", ["vehicle_state_missing"])
    assert row["lateral_offset_max_m"] < 0.5


def test_a_matrix_fault_named_by_no_name_the_supervisor_reports_is_refused() -> None:
    with pytest.raises(ValueError, match="fault pump_loss: pump_speed_lo is no name the supervisor reports"):
        MatrixFault("pump_loss", PUMP_LOSS, names=("pump_speed_lo",))


@pytest.mark.parametrize(("scenario", "label"), [("figure eight 10 m/s", "sensor_stuck:piston_position"),
                                                 ("lane keeping 25 m/s", "sensor_drift:piston_position:0.1")])
def test_a_position_reading_that_contradicts_the_pumps_flow_loses_the_front_by_name(scenario: str,
                                                                                    label: str) -> None:
    """The controllers track the wrong reading, so the tracking error stays small; the piston's motion
    against the flow the swash plate, the pump speed and the pressures imply is what tells."""
    (fault,) = [f for f in MATRIX_FAULTS if f.label == label]
    row = fault_matrix_row(scenario, fault, 1)
    assert row["named"] == ["piston_not_following_flow"] and row["named_right"] is True
    assert (row["worst_mode"], row["expected_mode"]) == ("REAR_AXLE", "REAR_AXLE")
    assert row["detected_after_s"] is not None and row["detected_after_s"] < 1.0


def test_pulling_over_after_a_lost_pump_the_rear_axle_stands_on_the_shoulder_and_braking_alone_does_not() -> None:
    from dcsteer_bench.bench_failsafe import pull_over_row
    from dcsteer_plant.scenario_presets import road, scenario_presets

    assert scenario_presets()["pull_over"]["path_size_m"] == pytest.approx(road().shoulder_centre_m)  # one road
    rear = pull_over_row(15.0, "rear_axle")
    assert rear["on_shoulder"] and not rear["crossed_left_line"] and rear["stood_at_s"] is not None
    assert rear["final_mode"] == "CLUTCH"  # slowing, below the rear axle's speed the clutch has it
    braking = pull_over_row(15.0, "braking")
    assert not braking["on_shoulder"] and braking["final_mode"] == "SAFE_STOP"
