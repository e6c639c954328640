"""The plant core against stored runs: a speed-up must not change the results beyond round-off.

Each case drives a truck open loop for 2 s, reading the sensors every step as
the plant node does, through the branches that matter (clutch, rear axle,
yaw moment, substeps, a refused command, every fault kind), and compares the
true state and the readings every 50 steps with ``data/reference_runs.json``,
recorded from the core before its optimization. Regenerate it (only for an
intended change of the model) with
``python tests/dcsteer_plant/test_reference_runs.py --write``.
"""

from __future__ import annotations

import json
import math
import os
import sys
from dataclasses import fields, replace
from pathlib import Path

import pytest

from dcsteer_plant import faults
from dcsteer_plant.driver import Scenario
from dcsteer_plant.truck import IDLE_COMMANDS, Truck, TruckCommands
from dcsteer_plant.truck_parameters import TruckParameters, load_truck_parameters

# The parameter files as they were when the reference was recorded: tuning the shipped ones must not
# look like a change of the code's results.
CONFIG = Path(__file__).resolve().parent / "data"
REFERENCE = Path(__file__).resolve().parent / "data/reference_runs.json"
DT_S = 1e-3
STEPS = 2000
RECORD_EVERY = 50
RELATIVE_TOLERANCE = 1e-9

SCENARIOS = {
    "dlc": Scenario("double_lane_change", 15.0, 2500.0, 3.5, 0.0, 0.0),
    "figure_eight_sweep": Scenario("figure_eight", 8.0, 1200.0, 20.0, 0.0, 0.0, 2500.0, 1.5),
    "dry_park": Scenario("dry_park", 0.0, 2500.0, 0.0, 6.0, 0.5),
    "square": Scenario("square", 20.0, 2500.0, 0.0, 0.5, 2.0),
}

# (case, actuator, scenario, substeps, faults)
CASES = {
    "single_rack_dlc_sensor_faults": (
        "single_rack",
        "dlc",
        1,
        [
            faults.Fault(faults.SENSOR_NOISE, "beta", 0.01, True, 0.3),
            faults.Fault(faults.SENSOR_DRIFT, "yaw_rate", 0.05, True, 0.4),
            faults.Fault(faults.SENSOR_STUCK, "pressure_a", 0.0, True, 0.5),
            faults.Fault(faults.SENSOR_DROPOUT, "handwheel_torque", 0.0, True, 0.6),
            faults.Fault(faults.SENSOR_STUCK, "pressure_a", 0.0, False, 1.0),
            faults.Fault(faults.SENSOR_STUCK, "piston_position", 0.0, True, 1.2),
            faults.Fault(faults.SENSOR_STUCK, "piston_position", 0.0, False, 1.4),
            faults.Fault(faults.HOSE_BURST, "a", 0.0, True, 1.7),
        ],
    ),
    "linear_figure_eight_substeps": (
        "linear",
        "figure_eight_sweep",
        4,
        [
            faults.Fault(faults.REAR_ACTUATOR_UNAVAILABLE, "", 0.0, True, 1.0),
            faults.Fault(faults.SENSOR_DRIFT, "piston_position", 0.002, True, 0.5),
        ],
    ),
    "single_rack_dry_park_clutch_pump_loss": (
        "single_rack",
        "dry_park",
        1,
        [
            faults.Fault(faults.PUMP_LOSS, "", 0.0, True, 1.0),
            faults.Fault(faults.VALVE_STUCK, "", 0.0, True, 1.3),
            faults.Fault(faults.SWASH_PLATE_STUCK, "", 0.0, True, 1.5),
            faults.Fault(faults.HOSE_BURST, "ab", 0.0, True, 1.8),
        ],
    ),
    "linear_square_hose_b": (
        "linear",
        "square",
        2,
        [faults.Fault(faults.HOSE_BURST, "b", 0.0, True, 1.2), faults.Fault(faults.PUMP_LOSS, "", 0.0, True, 1.6)],
    ),
}


def parameters(actuator: str, substeps: int) -> TruckParameters:
    base = load_truck_parameters(CONFIG / "fl60_truck.yaml", CONFIG / f"actuator_{actuator}.yaml")
    return replace(base, integrator=replace(base.integrator, substeps=substeps))


def commands(k: int, clutch_from_step: int) -> TruckCommands:
    """Step k: a valve sine, the rear axle and the yaw moment busy, the clutch in from ``clutch_from_step``."""
    t = k * DT_S
    return replace(
        IDLE_COMMANDS,
        valve_voltage_v=2.0 * math.sin(2.0 * math.pi * 1.5 * t),
        charge_pump_speed_rpm=4562.0,
        rear_wheel_angle_command_rad=0.05 * math.sin(2.0 * math.pi * 0.7 * t),
        rear_axle_active=k > 300,
        clutch_engaged=k >= clutch_from_step,
        yaw_moment_request_nm=2000.0 * math.sin(2.0 * math.pi * 0.5 * t),
        handwheel_torque_command_nm=1.5 * math.cos(2.0 * math.pi * 0.8 * t),
    )


def record(case: str) -> list[dict[str, object]]:
    """Samples of the true state and the readings of ``case``."""
    actuator, scenario, substeps, fault_list = CASES[case]
    truck = Truck(parameters(actuator, substeps), SCENARIOS[scenario], seed=11)
    for fault in fault_list:
        truck.inject(fault)
    clutch_from_step = 400 if scenario == "dry_park" else 1500
    samples = []
    for k in range(STEPS):
        reading = truck.measure()
        if k == 900:
            truck.step(replace(commands(k, clutch_from_step), valve_voltage_v=math.nan), DT_S)
        else:
            truck.step(commands(k, clutch_from_step), DT_S)
        if k % RECORD_EVERY == 0 or k == STEPS - 1:
            state = truck.true_state()
            sample: dict[str, object] = {"step": k}
            sample.update({f"state.{f.name}": getattr(state, f.name) for f in fields(state)})
            sample.update({f"reading.{f.name}": getattr(reading, f.name) for f in fields(reading)})
            sample["state.active_faults"] = list(state.active_faults)
            samples.append(sample)
    return samples


def scale_of(samples: list[dict[str, object]], key: str) -> float:
    """Largest finite magnitude of a float field over the run (the round-off floor near zero)."""
    values = [abs(s[key]) for s in samples if isinstance(s[key], float) and math.isfinite(s[key])]
    return max(values, default=0.0)


@pytest.fixture(scope="module")
def reference() -> dict[str, list[dict[str, object]]]:
    return json.loads(REFERENCE.read_text())


@pytest.mark.parametrize("case", sorted(CASES))
def test_run_matches_the_stored_reference(case: str, reference: dict[str, list[dict[str, object]]]) -> None:
    expected = reference[case]
    actual = record(case)
    assert len(actual) == len(expected)
    for key in expected[0]:
        floor = RELATIVE_TOLERANCE * scale_of(expected, key)
        for want, got in zip(expected, actual, strict=True):
            where = f"{case} step {want['step']} {key}"
            if isinstance(want[key], float) and not isinstance(want[key], bool):
                if math.isnan(want[key]):
                    assert math.isnan(got[key]), where
                else:
                    assert got[key] == pytest.approx(want[key], rel=RELATIVE_TOLERANCE, abs=floor), where
            else:
                assert got[key] == want[key], where


def test_the_state_stays_in_python_floats() -> None:
    """A numpy scalar leaking into the state (e.g. from scipy's expm) makes every step about twice as slow."""
    truck = Truck(parameters("single_rack", 1), SCENARIOS["dlc"], seed=1)
    for k in range(20):
        truck.measure()
        truck.step(commands(k, 10), DT_S)
    state, reading = truck.true_state(), truck.measure()
    leaked = [
        f"{what}.{f.name}"
        for what, values in (("state", state), ("reading", reading))
        for f in fields(values)
        if isinstance(getattr(values, f.name), float) and type(getattr(values, f.name)) is not float
    ]
    assert not leaked


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        raise SystemExit("usage: test_reference_runs.py --write   (records data/reference_runs.json anew)")
    REFERENCE.parent.mkdir(exist_ok=True)
    REFERENCE.write_text(json.dumps({case: record(case) for case in sorted(CASES)}, indent=0) + "\n")


def test_the_plant_core_runs_compiled_unless_built_interpreted() -> None:
    """bench plant's speed rests on mypyc (dcsteer_plant/setup.py); DCSTEER_PURE_PYTHON=1 builds it interpreted."""
    import dcsteer_plant.cylinder
    import dcsteer_plant.truck

    expected = ".py" if os.environ.get("DCSTEER_PURE_PYTHON") == "1" else ".so"
    for module in (dcsteer_plant.truck, dcsteer_plant.cylinder):
        assert Path(module.__file__ or "").suffix == expected, module.__file__
