"""The supervisor's parameters and the limits, read from the YAML files in the source tree."""

from __future__ import annotations

from pathlib import Path

import pytest

from dcsteer_common.limits import SteeringLimits
from dcsteer_common.spec import load_yaml
from dcsteer_failsafe.supervisor import SupervisorParameters

SRC = Path(__file__).resolve().parents[2] / "ros2_ws/src"


@pytest.fixture(scope="session")
def limits() -> SteeringLimits:
    return load_yaml(SteeringLimits, SRC / "dcsteer_common/config/limits_single_rack.yaml", "/**", prefix="limits.")


@pytest.fixture(scope="session")
def supervisor_parameters() -> SupervisorParameters:
    return load_yaml(
        SupervisorParameters, SRC / "dcsteer_failsafe/config/failsafe_supervisor.yaml", "failsafe_supervisor"
    )
