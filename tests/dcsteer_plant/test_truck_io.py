"""The truck's side of the graph: its readings and commands are exactly the fields of the graph's messages."""

from __future__ import annotations

from dataclasses import fields, replace

from dcsteer_common.streams import STREAMS, TRUCK_COMMANDS, TRUCK_SENSORS
from dcsteer_plant.driver import Scenario
from dcsteer_plant.truck import IDLE_COMMANDS, Truck, TruckCommands
from dcsteer_plant.truck_io import APPLY, READINGS, apply_commands, readings, sensor_topics_at
from dcsteer_plant.truck_parameters import fl60_parameters

SINE = Scenario("sinusoid", speed_m_s=10.0, engine_speed_rpm=1500.0, path_size_m=0.0, amplitude_rad=1.0,
                frequency_hz=0.5)


def _message_fields(topic: str) -> set[str]:
    return set(STREAMS[topic].msg_type.get_fields_and_field_types()) - {"header"}


def test_each_sensor_topic_gets_every_field_of_its_message_and_no_other() -> None:
    params = fl60_parameters("single_rack")
    reading = Truck(params, SINE, seed=1).measure()
    assert tuple(READINGS) == TRUCK_SENSORS
    for topic, values in readings(reading, params.actuator.piston_per_wheel_m_rad, TRUCK_SENSORS).items():
        assert set(values) == _message_fields(topic), topic
        STREAMS[topic].msg_type(**values)  # the message takes them as they are (types checked by rosidl)


def test_the_vehicle_topics_come_every_vehicle_period_the_others_every_step() -> None:
    assert sensor_topics_at(0, 10) == TRUCK_SENSORS
    assert sensor_topics_at(20, 10) == TRUCK_SENSORS
    assert sensor_topics_at(7, 10) == ("actuator/state", "pump/state", "handwheel/state")


def test_each_command_sets_only_truck_commands_and_is_read_from_its_message() -> None:
    assert tuple(APPLY) == tuple(name for name, _ in TRUCK_COMMANDS)
    command_fields = {f.name for f in fields(TruckCommands)}
    for name, topic in TRUCK_COMMANDS:
        msg = STREAMS[topic].msg_type()
        changes = APPLY[name](msg)
        assert changes and set(changes) <= command_fields, name


def test_received_commands_set_the_truck_and_the_missing_ones_are_held() -> None:
    valve = STREAMS["pump/valve_command"].msg_type(voltage_v=4.5)
    brake = STREAMS["brake/yaw_request"].msg_type(yaw_moment_nm=900.0, active=False)
    held = replace(IDLE_COMMANDS, charge_pump_speed_rpm=1200.0)
    commands = apply_commands(held, {"valve": valve, "charge_pump": None, "yaw_request": brake})
    assert commands.valve_voltage_v == 4.5
    assert commands.charge_pump_speed_rpm == held.charge_pump_speed_rpm  # not received: held
    assert commands.yaw_moment_request_nm == 0.0  # an inactive request brakes nothing
    assert apply_commands(held, {}) is held
