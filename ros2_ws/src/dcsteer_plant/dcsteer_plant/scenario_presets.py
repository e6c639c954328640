"""The scenarios of ``scripts/dcsteer sim`` and the road they are driven on: ``config/scenarios.yaml``, read here."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import yaml

from dcsteer_common.config import share_path
from dcsteer_plant.driver import Scenario


def _document() -> dict[str, Any]:
    return dict(yaml.safe_load(share_path("dcsteer_plant", "config/scenarios.yaml").read_text()))


def scenario_presets() -> dict[str, dict[str, Any]]:
    """Each scenario's preset (kind, speed, duration, path size, engine speed, handwheel profile), by name."""
    return dict(_document()["scenarios"])


def preset_scenario(name: str, speed_m_s: float | None = None) -> Scenario:
    """The driver's :class:`Scenario` of preset ``name``, at ``speed_m_s`` if given; ValueError names the presets."""
    presets = scenario_presets()
    if name not in presets:
        raise ValueError(f"scenario {name!r} is not one of {', '.join(presets)}")
    p = presets[name]
    return Scenario(p["kind"], p["speed_m_s"] if speed_m_s is None else speed_m_s, p["engine_speed_rpm"],
                    p["path_size_m"], p["amplitude_rad"], p["frequency_hz"])


@dataclass(frozen=True)
class Road:
    """The road the scenarios are driven on: lane and shoulder widths, and the truck's width, m."""

    lane_width_m: float
    shoulder_width_m: float
    vehicle_width_m: float

    @property
    def shoulder_centre_m(self) -> float:
        """How far right of the lane's centre the shoulder's centre line is."""
        return 0.5 * (self.lane_width_m + self.shoulder_width_m)

    @property
    def lane_margin_m(self) -> float:
        """How far the truck's centre line may stray from the lane's with its body within the lane's lines."""
        return 0.5 * (self.lane_width_m - self.vehicle_width_m)


def road() -> Road:
    """The road of scenarios.yaml."""
    document = _document()
    return Road(document["lane_width_m"], document["shoulder_width_m"], document["vehicle_width_m"])
