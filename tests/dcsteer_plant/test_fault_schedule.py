"""Fault schedules as users write them: parsed, or refused saying what is wrong, the magnitude's unit included."""

from __future__ import annotations

import pytest

from dcsteer_plant.fault_schedule import parse_fault, parse_schedule
from dcsteer_plant.faults import SENSOR_TARGETS, SENSOR_UNITS, Fault


def test_a_schedule_parses_each_fault_with_its_target_magnitude_and_time() -> None:
    assert parse_schedule("pump_loss@5; sensor_drift:piston_position:0.001@3;-sensor_stuck:beta@9") == [
        Fault("pump_loss", "", 0.0, True, 5.0),
        Fault("sensor_drift", "piston_position", 0.001, True, 3.0),
        Fault("sensor_stuck", "beta", 0.0, False, 9.0),
    ]


@pytest.mark.parametrize(("spec", "said"), [
    ("sensor_drift:piston_position@1", "sensor_drift needs a magnitude, the drift rate, per second, in the unit of "
     "the sensor's reading (piston_position: rad on the single rack (the Pitman arm's tilt sensor), m on the linear "
     "cylinder): write sensor_drift:piston_position:MAGNITUDE@1"),
    ("sensor_noise:yaw_rate@2", "the extra noise's standard deviation in the unit of the sensor's reading "
     "(yaw_rate: rad/s)"),
    ("pump_loss", "has no time"),
    ("sensor_noise:yaw_rate:x@2", "magnitude 'x' is not a number"),
])
def test_a_fault_that_cannot_do_what_it_says_is_refused_by_name(spec: str, said: str) -> None:
    with pytest.raises(ValueError) as refused:
        parse_fault(spec)
    assert said in str(refused.value)


def test_every_sensor_channel_of_the_truck_is_a_target_with_a_unit() -> None:
    from dcsteer_common.config import share_path
    from dcsteer_plant.driver import Scenario
    from dcsteer_plant.truck import Truck
    from dcsteer_plant.truck_parameters import load_truck_parameters

    config = share_path("dcsteer_plant", "config")
    scenario = Scenario("sinusoid", speed_m_s=5.0, engine_speed_rpm=2500.0, path_size_m=0.0, amplitude_rad=1.0,
                        frequency_hz=1.0)
    for actuator in ("single_rack", "linear"):
        params = load_truck_parameters(config / "fl60_truck.yaml", config / f"actuator_{actuator}.yaml")
        truck = Truck(params, scenario, seed=1)
        assert set(truck.channels) == set(SENSOR_TARGETS) == set(SENSOR_UNITS), actuator
