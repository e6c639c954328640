"""Parameter sets: every value comes from YAML, and bad ones are refused by name."""

from __future__ import annotations

from dataclasses import FrozenInstanceError, dataclass
from pathlib import Path

import pytest

from dcsteer_common.limits import SteeringLimits
from dcsteer_common.spec import ParameterError, build, choice, field_specs, flag, integer, load_yaml, quantity

REPO = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Inner:
    bulk_modulus_pa: float = quantity(1e8, 2e9, "Pa", "effective bulk modulus")
    steps: int = integer(1, 10, "1", "substeps")


@dataclass(frozen=True)
class Outer:
    inner: Inner
    enabled: bool = flag("switch")
    mode: str = choice(("arc2", "pid"), "controller")


GOOD = {"inner.bulk_modulus_pa": 1.2e9, "inner.steps": 4, "enabled": True, "mode": "arc2"}


def test_build_nested_dotted_names() -> None:
    params = build(Outer, GOOD)
    assert params.inner.bulk_modulus_pa == 1.2e9
    assert params.inner.steps == 4
    assert [name for name, _ in field_specs(Outer)] == ["inner.bulk_modulus_pa", "inner.steps", "enabled", "mode"]
    with pytest.raises(FrozenInstanceError):
        params.enabled = False  # type: ignore[misc]


@pytest.mark.parametrize(
    ("name", "value", "expected"),
    [
        ("inner.bulk_modulus_pa", 5e9, r"'inner.bulk_modulus_pa' = 5e\+09 is outside its range \[1e\+08, 2e\+09\] Pa"),
        ("inner.bulk_modulus_pa", float("nan"), "not finite"),
        ("inner.bulk_modulus_pa", "stiff", "must be a number"),
        ("inner.steps", 2.5, "whole number"),
        ("enabled", 1, "true or false"),
        ("mode", "lqr", "one of 'arc2', 'pid'"),
    ],
)
def test_bad_values_name_parameter_value_and_range(name: str, value: object, expected: str) -> None:
    with pytest.raises(ParameterError, match=expected):
        build(Outer, {**GOOD, name: value})


def test_missing_and_unknown_parameters_are_refused() -> None:
    missing = dict(GOOD)
    del missing["inner.steps"]
    with pytest.raises(ParameterError, match=r"'inner.steps' is missing; expected int in \[1, 10\]"):
        build(Outer, missing)
    with pytest.raises(ParameterError, match=r"unknown parameter.*inner.stepz"):
        build(Outer, {**GOOD, "inner.stepz": 3})


def test_load_yaml_reads_ros2_parameter_files(tmp_path: Path) -> None:
    path = tmp_path / "p.yaml"
    path.write_text(
        "/**:\n  ros__parameters:\n    mode: pid\n"
        "ctrl:\n  ros__parameters:\n    enabled: false\n    mode: arc2\n    inner: {bulk_modulus_pa: 1.0e9, steps: 2}\n"
    )
    params = load_yaml(Outer, path, "ctrl")
    assert params == Outer(Inner(1.0e9, 2), False, "arc2")
    with pytest.raises(ParameterError, match=r"p.yaml: parameter 'inner.bulk_modulus_pa' is missing"):
        load_yaml(Outer, path, "other")


def test_shipped_limit_files_are_complete_and_in_range() -> None:
    for actuator in ("single_rack", "linear"):
        path = REPO / "ros2_ws/src/dcsteer_common/config" / f"limits_{actuator}.yaml"
        limits = load_yaml(SteeringLimits, path, "/**", prefix="limits.")
        assert 0 < limits.piston_position_max_m < 0.5
        assert limits.valve_voltage_max_v <= 10.0


def test_load_yaml_refuses_a_misspelt_parameter(tmp_path: Path) -> None:
    path = tmp_path / "p.yaml"
    path.write_text("ctrl:\n  ros__parameters:\n    enabled: true\n    mode: pid\n"
                    "    inner: {bulk_modulus_pa: 1.0e9, stepz: 2, steps: 2}\n")
    with pytest.raises(ParameterError, match=r"unknown parameter\(s\) inner.stepz"):
        load_yaml(Outer, path, "ctrl")
