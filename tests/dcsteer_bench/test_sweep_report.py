"""The sweep's report: the empirical CDF against its closed form, the worst plants in order, failures listed."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dcsteer_bench.sweep_report import WORST_SHOWN, ecdf, worst_runs, write_sweep_report

SPEC: dict[str, Any] = {"seed": 3, "plants": 25, "tests": ["dry_park"], "laws": ["arc2", "pid"], "duration_s": 0,
                        "parameters": {"bulk_modulus_factor": {"uniform": [0.6, 1.4]}}}


def _rows() -> list[dict[str, Any]]:
    """25 plants a law: the error grows with the drawn bulk modulus factor; plant 7 of PID raised, 8 gave NaN."""
    rows = []
    for law, scale in (("arc2", 1.0), ("pid", 2.0)):
        for plant in range(25):
            factor = 0.6 + 0.8 * plant / 24
            row = {"run": f"p{plant:05d}-dry_park-{law}", "plant": plant, "test": "dry_park", "law": law,
                   "drawn_bulk_modulus_factor": factor, "true_rms": scale * factor, "error": None}
            if law == "pid" and plant == 7:
                row.update(true_rms=None, error="RuntimeError: the plant diverged")
            if law == "pid" and plant == 8:
                row.update(true_rms=math.nan, error="NaN in true_rms")
            rows.append(row)
    return rows


def test_the_empirical_cdf_is_i_over_n_at_the_sorted_values() -> None:
    x, p = ecdf([3.0, 1.0, 2.0, 2.0])
    assert x.tolist() == [1.0, 2.0, 2.0, 3.0]
    assert p.tolist() == [0.25, 0.5, 0.75, 1.0]
    values = np.random.default_rng(1).uniform(0.0, 1.0, 2000)
    x, p = ecdf(values)
    assert np.max(np.abs(p - x)) < 0.05  # the uniform CDF F(x) = x


def test_the_worst_plants_are_the_largest_errors_first_and_failures_are_left_out() -> None:
    worst = worst_runs(_rows(), "pid", "dry_park")
    assert len(worst) == WORST_SHOWN
    assert [r["plant"] for r in worst] == list(range(24, 24 - WORST_SHOWN, -1))
    assert worst_runs(_rows(), "arc1", "dry_park") == []


def test_the_report_holds_every_plot_the_worst_plants_with_their_command_and_the_failures(tmp_path: Path) -> None:
    rows = _rows()
    summary = {"rows": len(rows), "groups": {
        "arc2/dry_park": {"runs": 25, "failed": 0, "true_rms_p50": 1.0, "true_rms_p95": 1.36, "true_rms_max": 1.4},
        "pid/dry_park": {"runs": 25, "failed": 2, "true_rms_p50": 2.0, "true_rms_p95": 2.72, "true_rms_max": 2.8}}}
    page = write_sweep_report(rows, SPEC, summary, {"dry_park": "mm"}, tmp_path / "report",
                              spec_path=Path("sweep.yaml")).read_text()
    assert sorted(p.name for p in (tmp_path / "report").glob("*.png")) == [
        "distribution_dry_park.png", "sensitivity_dry_park.png"]
    assert page.count("<img ") == 2
    assert "scripts/dcsteer sweep sweep.yaml --rerun p00024-dry_park-pid" in page
    # The worst PID plant comes before the next one, and a failed run is listed with its error, not ranked.
    assert page.index("p00024-dry_park-pid") < page.index("p00023-dry_park-pid")
    assert "RuntimeError: the plant diverged" in page and "NaN in true_rms" in page
    assert "<td>pid</td><td>dry_park</td><td>25</td><td>2</td><td>2</td><td>2.72</td><td>2.8</td><td>mm</td>" in page
    assert "50 runs, 2 failed" in page


@pytest.mark.parametrize("empty_law", ["arc2", "pid"])
def test_a_law_without_a_finished_run_still_gets_its_report(tmp_path: Path, empty_law: str) -> None:
    rows = [dict(r, error="KeyError: x", true_rms=None) if r["law"] == empty_law else r for r in _rows()]
    groups = {f"{law}/dry_park": {"runs": 25, "failed": 25 if law == empty_law else 0, "true_rms_p50": None,
                                  "true_rms_p95": None, "true_rms_max": None} for law in ("arc2", "pid")}
    page = write_sweep_report(rows, SPEC, {"rows": 50, "groups": groups}, {"dry_park": "mm"},
                              tmp_path / "r").read_text()
    assert f"Worst plants: {empty_law}" not in page
    assert "scripts/dcsteer sweep SPEC.yaml --rerun" in page
