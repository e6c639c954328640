"""Parameter sets of the control cores, read from the YAML files in the source tree."""

from __future__ import annotations

from pathlib import Path

import pytest

from dcsteer_common.limits import SteeringLimits
from dcsteer_common.spec import load_yaml
from dcsteer_control.handwheel_feedback import HandwheelFeedbackParameters
from dcsteer_control.steering import SteeringControllerParameters
from dcsteer_control.swash_plate_control import SwashPlateParameters

SRC = Path(__file__).resolve().parents[2] / "ros2_ws/src"
CONFIG = SRC / "dcsteer_control/config"


@pytest.fixture(scope="session")
def limits() -> SteeringLimits:
    return load_yaml(SteeringLimits, SRC / "dcsteer_common/config/limits_single_rack.yaml", "/**", prefix="limits.")


@pytest.fixture(scope="session")
def steering_parameters() -> SteeringControllerParameters:
    return load_yaml(SteeringControllerParameters, CONFIG / "arc_controller.yaml", "steering_controller")


@pytest.fixture(scope="session")
def swash_parameters() -> SwashPlateParameters:
    return load_yaml(SwashPlateParameters, CONFIG / "swash_plate_controller.yaml", "swash_plate_controller")


@pytest.fixture(scope="session")
def handwheel_parameters() -> HandwheelFeedbackParameters:
    return load_yaml(HandwheelFeedbackParameters, CONFIG / "handwheel_feedback.yaml", "handwheel_feedback")
