"""Robustness sweeps: specs refused by entry, plants drawn reproducibly, a sweep on Dask resumed after a kill."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

from dcsteer_bench.sweep import SweepError, parse_spec

TESTS = ("sine_linear", "dlc_low_speed")
SPEC: dict[str, Any] = {
    "seed": 7, "plants": 3, "tests": ["sine_linear"], "laws": ["arc2", "pid"], "duration_s": 1.5,
    "parameters": {"bulk_modulus_factor": {"uniform": [0.6, 1.4]}, "pump_leakage_factor": {"loguniform": [0.5, 3.0]}},
}


@pytest.mark.parametrize(("change", "message"), [
    ({"colour": 1}, "unknown key(s) colour; allowed: seed, plants"),
    ({"tests": ["sine_lineer"]}, "tests sine_lineer unknown; allowed: sine_linear, dlc_low_speed"),
    ({"laws": ["lqr"]}, "laws lqr unknown; allowed: arc2, arc1, pid"),
    ({"laws": []}, "laws must be a non-empty list of names"),
    ({"plants": 0}, "plants = 0 must be a whole number in [1, 1000000]"),
    ({"parameters": {"oil_colour": {"uniform": [0, 1]}}}, "parameters.oil_colour is no parameter of the plant; "
                                                          "allowed: bulk_modulus_factor"),
    ({"parameters": {"bulk_modulus_factor": {"uniform": [1.4, 0.6]}}}, "[1.4, 0.6] is empty or inverted"),
    ({"parameters": {"bulk_modulus_factor": {"uniform": [1.0, 1.0]}}}, "[1, 1] is empty or inverted"),
    ({"parameters": {"bulk_modulus_factor": {"uniform": [0.01, 2.0]}}}, "leaves the parameter's range [0.1, 10]"),
    ({"parameters": {"bulk_modulus_factor": {"normal": [1.0, 0.1]}}}, "DISTRIBUTION one of uniform, loguniform"),
    ({"parameters": {"pump_leakage_factor": {"loguniform": [0.0, 3.0]}}}, "needs LOW > 0"),
    ({"duration_s": -1}, "duration_s = -1 must be a number of seconds in [0, 600]"),
])
def test_a_bad_spec_is_refused_naming_the_entry_and_what_is_allowed(change: dict[str, Any], message: str) -> None:
    with pytest.raises(SweepError) as refused:
        parse_spec({**SPEC, **change}, "spec.yaml", TESTS)
    assert str(refused.value).startswith("spec.yaml: ") and message in str(refused.value), str(refused.value)


def test_a_plant_is_the_same_whatever_the_number_of_plants_and_inside_its_ranges() -> None:
    few, many = parse_spec(SPEC, "a", TESTS), parse_spec(SPEC, "b", TESTS, plants=50)
    assert [few.perturbation(i, 1000.0) for i in range(3)] == [many.perturbation(i, 1000.0) for i in range(3)]
    plants = [many.perturbation(i, 1000.0) for i in range(50)]
    assert len({p.bulk_modulus_factor for p in plants}) == 50
    assert all(0.6 <= p.bulk_modulus_factor <= 1.4 and 0.5 <= p.pump_leakage_factor <= 3.0 for p in plants)
    assert all(p.equivalent_mass_factor == 1.0 and p.engine_speed_start_rpm == 1000.0 for p in plants)  # nominal
    other_seed = parse_spec({**SPEC, "seed": 8}, "c", TESTS)
    assert other_seed.perturbation(0, 1000.0) != few.perturbation(0, 1000.0)
    assert many.run_ids()[:2] == ["p00000-sine_linear-arc2", "p00000-sine_linear-pid"]


def _sweep(spec: Path, out: Path, *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "dcsteer_bringup.cli", "sweep", str(spec), "--workers", "2",
                             "--out", str(out), *extra], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)


def test_a_sweep_on_a_two_worker_cluster_killed_and_resumed_redoes_only_the_missing_runs(tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(SPEC))
    out = tmp_path / "out"
    first = _sweep(spec, out)
    try:
        deadline = time.monotonic() + 120.0
        while not list((out / "runs").glob("*.parquet")) and first.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert list((out / "runs").glob("*.parquet")), "no run finished"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(first.pid, signal.SIGKILL)  # the command, its scheduler and its workers
        first.wait(timeout=30)
    done_before = len(list((out / "runs").glob("*.parquet")))
    resumed = _sweep(spec, out, "--resume")
    output = resumed.communicate(timeout=300)[0]
    assert resumed.returncode == 0, output[-3000:]
    assert f"{6 - done_before} run(s) computed, {done_before} already done" in output, output[-2000:]
    rows = pq.read_table(out / "sweep.parquet").to_pylist()
    assert sorted(r["run"] for r in rows) == sorted(parse_spec(SPEC, "s", TESTS).run_ids())
    assert all(r["error"] is None and r["true_rms"] > 0.0 for r in rows), [r["error"] for r in rows]
    assert {r["seed"] for r in rows} == {7, 8, 9} and all(r["version"] for r in rows)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["groups"]["arc2/sine_linear"]["runs"] == 3
    report = (out / "report/report.html").read_text()
    worst = summary["groups"]["pid/sine_linear"]["worst_runs"][0]
    assert f"scripts/dcsteer sweep {spec} --rerun {worst}" in report and report.count("<img ") == 2
    # A row is reproduced exactly in this process.
    rerun = subprocess.run([sys.executable, "-m", "dcsteer_bringup.cli", "sweep", str(spec), "--rerun",
                            "p00001-sine_linear-pid"], capture_output=True, text=True, check=True)
    again = json.loads(rerun.stdout)
    recorded = next(r for r in rows if r["run"] == "p00001-sine_linear-pid")
    assert {k: v for k, v in again.items() if k != "wall_s"} == {k: v for k, v in recorded.items() if k != "wall_s"}
    # Without --resume a sweep never writes over another.
    refused = subprocess.run([sys.executable, "-m", "dcsteer_bringup.cli", "sweep", str(spec), "--out", str(out)],
                             capture_output=True, text=True, check=False)
    assert refused.returncode == 2 and "give --resume" in refused.stderr


def test_an_unreachable_scheduler_is_a_clear_error(tmp_path: Path) -> None:
    from dcsteer_plant.can_bus import free_port

    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(SPEC))
    result = subprocess.run([sys.executable, "-m", "dcsteer_bringup.cli", "sweep", str(spec), "--scheduler",
                             f"tcp://127.0.0.1:{free_port()}", "--out", str(tmp_path / "out")],
                            capture_output=True, text=True, check=False, timeout=60)
    assert result.returncode == 2 and "cannot reach the Dask scheduler within 10 s" in result.stderr, result.stderr
