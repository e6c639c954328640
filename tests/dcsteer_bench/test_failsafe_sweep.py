"""Fail-safe sweeps: specs refused by entry, drives drawn reproducibly, a sweep on Dask with a row per fallback."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

from dcsteer_bench.failsafe_sweep import parse_failsafe_spec
from dcsteer_bench.sweep import SweepError, load_spec

SPEC: dict[str, Any] = {
    "kind": "failsafe", "seed": 5, "drives": 2, "manoeuvres": ["lane_keep"], "faults": ["pump_loss"],
    "fallbacks": ["rear_axle", "braking"], "speed_m_s": [15.0, 20.0], "fault_at_s": [1.0, 1.5], "duration_s": 6.0,
}


@pytest.mark.parametrize(("change", "message"), [
    ({"colour": 1}, "unknown key(s) colour; allowed: kind, seed, drives"),
    ({"fallbacks": ["parachute"]}, "fallbacks parachute unknown; allowed: rear_axle, clutch, braking"),
    ({"manoeuvres": ["figure8"]}, "manoeuvres figure8 unknown; allowed: lane_keep, lane_keep_curve"),
    ({"faults": ["pump_loss@2"]}, "faults entry 'pump_loss@2': the time is drawn (fault_at_s)"),
    ({"faults": ["pump_lost"]}, "faults entry 'pump_lost': fault 'pump_lost@0': kind 'pump_lost' is not one of"),
    ({"faults": []}, "faults must be a non-empty list"),
    ({"faults": ["sensor_stuck:pump_speed"]}, "'sensor_stuck:pump_speed' does not lose the front; allowed: hose_b"),
    ({"faults": ["-pump_loss"]}, "'-pump_loss' does not lose the front"),
    ({"speed_m_s": [25.0, 10.0]}, "speed_m_s = [25, 10] is empty or inverted"),
    ({"speed_m_s": [10.0, 50.0]}, "speed_m_s = [10, 50] leaves the allowed [1, 35]"),
    ({"speed_m_s": 20.0}, "speed_m_s = 20.0 must be [LOW, HIGH] within [1, 35]"),
    ({"fault_at_s": [1.0, 8.0]}, "fault_at_s up to 8 s leaves nothing of a 6 s run after the fault"),
    ({"drives": 0}, "drives = 0 must be a whole number in [1, 1000000]"),
    ({"duration_s": 0.1}, "duration_s = 0.1 must be a number of seconds in [1, 120]"),
])
def test_a_bad_failsafe_spec_is_refused_naming_the_entry_and_what_is_allowed(change: dict[str, Any],
                                                                              message: str) -> None:
    with pytest.raises(SweepError) as refused:
        parse_failsafe_spec({**SPEC, **change}, "spec.yaml")
    assert str(refused.value).startswith("spec.yaml: ") and message in str(refused.value), str(refused.value)


def test_a_spec_of_another_kind_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump({**SPEC, "kind": "monte_carlo"}))
    with pytest.raises(SweepError, match="kind = 'monte_carlo'; allowed: tracking, failsafe"):
        load_spec(path)


def test_a_drive_is_the_same_whatever_the_number_of_drives_and_inside_its_ranges() -> None:
    spec = {**SPEC, "manoeuvres": ["lane_keep", "double_lane_change"], "faults": ["pump_loss", "hose_burst:a"]}
    few, many = parse_failsafe_spec(spec, "a"), parse_failsafe_spec(spec, "b", drives=200)
    assert [few.drive(i) for i in range(2)] == [many.drive(i) for i in range(2)]
    drives = [many.drive(i) for i in range(200)]
    assert all(15.0 <= d.speed_m_s <= 20.0 and 1.0 <= d.fault_at_s <= 1.5 for d in drives)
    assert {d.manoeuvre for d in drives} == {"lane_keep", "double_lane_change"}
    assert {d.fault for d in drives} == {"pump_loss", "hose_burst:a"}
    assert many.run_ids()[:3] == ["d00000-rear_axle", "d00000-braking", "d00001-rear_axle"]
    assert parse_failsafe_spec({**spec, "seed": 6}, "c").drive(0) != few.drive(0)


def test_a_failsafe_sweep_on_a_two_worker_cluster_gives_each_fallback_its_rows(tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(SPEC))
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "dcsteer_bringup.cli", "sweep", str(spec), "--workers", "2",
                           "--out", str(out)], capture_output=True, text=True, check=False, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    rows = pq.read_table(out / "sweep.parquet").to_pylist()
    assert sorted(r["run"] for r in rows) == sorted(parse_failsafe_spec(SPEC, "s").run_ids())
    assert all(r["error"] is None for r in rows), [r["error"] for r in rows]
    by_run = {r["run"]: r for r in rows}
    for drive in (0, 1):
        rear, braking = by_run[f"d{drive:05d}-rear_axle"], by_run[f"d{drive:05d}-braking"]
        # The pump lost on a straight road: the rear axle keeps the lane (bench failsafe's lane keeping), and
        # every fallback was the one forced.
        assert rear["kept_lane"] and rear["front_axle_offset_max_m"] <= rear["lane_margin_m"], rear
        assert (rear["final_mode"], braking["final_mode"]) == ("REAR_AXLE", "DIFFERENTIAL_BRAKING")
        assert 0.0 <= rear["detected_after_s"] < 0.1
        assert rear["speed_m_s"] == braking["speed_m_s"] and rear["seed"] == 5 + drive
    summary = json.loads((out / "summary.json").read_text())
    assert summary["groups"]["rear_axle"]["kept_lane_share"] == 1.0
    assert summary["groups"]["braking"]["runs"] == 2
    assert "rear_axle" in done.stdout and "kept lane" in done.stdout
    report = (out / "report/report.html").read_text()
    assert f"scripts/dcsteer sweep {spec} --rerun d0000" in report and report.count("<img ") == 2
    rerun = subprocess.run([sys.executable, "-m", "dcsteer_bringup.cli", "sweep", str(spec), "--rerun",
                            "d00001-braking"], capture_output=True, text=True, check=True)
    again = json.loads(rerun.stdout)
    assert {k: v for k, v in again.items() if k != "wall_s"} == \
        {k: v for k, v in by_run["d00001-braking"].items() if k != "wall_s"}
