"""The shipped Foxglove layout plots fields that the contract has."""

from __future__ import annotations

import importlib
import json
from pathlib import Path

LAYOUT = Path(__file__).resolve().parents[2] / "ros2_ws/src/dcsteer_tools/config/dcsteer.foxglove-layout.json"
TOPIC_TYPES = {
    "/steering/setpoint": "SteeringSetpoint", "/actuator/state": "ActuatorState", "/sim/ground_truth": "GroundTruth",
    "/steering/controller_state": "ControllerState", "/pump/swash_plate_command": "SwashPlateCommand",
    "/pump/state": "PumpState", "/vehicle/state": "VehicleState", "/rear_axle/command": "RearAxleCommand",
    "/rear_axle/state": "RearAxleState", "/pump/valve_command": "ValveCommand", "/failsafe/status": "FailSafeStatus",
}


def _paths(node: object) -> list[str]:
    if isinstance(node, dict):
        return [v for k, v in node.items() if k == "value" and isinstance(v, str)] + [
            p for v in node.values() for p in _paths(v)]
    if isinstance(node, list):
        return [p for v in node for p in _paths(v)]
    return []


def test_every_layout_path_names_a_field_of_the_contract() -> None:
    layout = json.loads(LAYOUT.read_text())
    paths = _paths(layout["configById"])
    assert len(paths) >= 15
    contract = importlib.import_module("dcsteer_msgs.msg")
    for path in paths:
        topic, _, field = path.partition(".")
        fields = getattr(contract, TOPIC_TYPES[topic]).get_fields_and_field_types()
        assert field in fields, path


def test_layout_places_every_panel() -> None:
    layout = json.loads(LAYOUT.read_text())
    placed = set()

    def walk(node: object) -> None:
        if isinstance(node, str):
            placed.add(node)
        elif isinstance(node, dict):
            walk(node["first"])
            walk(node["second"])

    walk(layout["layout"])
    assert placed == set(layout["configById"])
