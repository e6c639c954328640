"""Shared test helpers: where the repo is, and a private ROS domain per run."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
SRC = REPO_ROOT / "ros2_ws" / "src"


def source_config(package: str, name: str) -> Path:
    """A parameter file as it is in the source tree (what colcon installs)."""
    return SRC / package / "config" / name


@pytest.fixture(scope="session", autouse=True)
def _private_ros_domain() -> object:
    """Every test session gets a ROS_DOMAIN_ID no other run on this machine holds."""
    from dcsteer_common.domain import reserve_domain_id

    reservation = reserve_domain_id()
    os.environ["ROS_DOMAIN_ID"] = str(reservation.domain_id)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    yield reservation
    reservation.release()
