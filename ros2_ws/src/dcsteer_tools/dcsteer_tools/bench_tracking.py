r"""Tracking benchmark of issue 4: ARC II, ARC I and PID on the nominal and the perturbed truck.

``main(["--json", FILE])`` runs every test of ``config/bench_tracking.yaml``
with every steering law on the nominal plant and on the perturbed one
(:func:`dcsteer_tools.batch_sim.perturb_plant`, the pump speed swept), in the
ROS-free lockstep loop (:func:`dcsteer_tools.batch_sim.run_closed_loop`) with
sensor noise at a fixed seed, prints one table with the dissertation's
figure beside each row, checks the targets of issue 4 on the perturbed
plant and writes everything as JSON.

Figures of a run, after the start-up (``startup_s``), with the error
:math:`z_1 = x_1 - x_{1,d}` as the controller measured it (what the
dissertation's plots show); the same figures of the true error are in the
JSON (``true``):

- ``transient_max``: largest :math:`|z_1|` where the desired position moved
  within the last ``steady_window_s``;
- ``steady_max``: largest :math:`|z_1|` where it stayed within
  ``steady_tolerance_m`` (None if it never did);
- ``rms``: root mean square of :math:`z_1`;
- ``feedforward_share``: :math:`\sum|\beta_a| / (\sum|\beta_a| + \sum|\beta_s|)` (figure 5.19);
- ``peak_valve_v``: largest :math:`|v_{sv}|`;
- ``eta_settle_s`` (ARC II): the time after which :math:`\hat\eta_1` stays
  within 10 % of its final value (the mean of the last 5 % of the run);
- ``failsafe_worst_mode``: the worst mode of the fail-safe supervisor, which
  runs in every run but whose commands do not reach the truck here (a lost
  front would otherwise change the steering law's figures).
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dcsteer_common.config import share_path
from dcsteer_common.spec import build, choice, flatten, integer, parse_yaml, quantity, text
from dcsteer_control.steering import CONTROLLERS
from dcsteer_failsafe.supervisor import FRONT_LOST_MODES, Mode
from dcsteer_plant.driver import KINDS, OPEN_LOOP, Scenario
from dcsteer_plant.parameters import fl60_parameters
from dcsteer_tools.batch_sim import (
    ClosedLoopRun,
    PlantPerturbation,
    controller_parameters,
    perturb_plant,
    run_closed_loop,
    sweep_engine,
)

PLANTS = ("nominal", "perturbed")
#: Share of the run whose mean is eta_1's final value.
_FINAL_SHARE = 0.05
#: Band around the final value within which eta_1 counts as settled (issue 4: 10 %).
_SETTLE_BAND = 0.1


@dataclass(frozen=True)
class BenchSettings:
    """Seed, start-up and steady-state rules, perturbation (key ``bench``)."""

    perturbation: PlantPerturbation
    seed: int = integer(0, 2**31 - 1, "1", "seed of the sensor noise")
    startup_s: float = quantity(0.0, 10.0, "s", "errors are taken after this")
    steady_window_s: float = quantity(0.01, 10.0, "s", "the desired position settled for this long: steady state")
    steady_tolerance_m: float = quantity(0.0, 0.01, "m", "how far it may move in that window")
    nominal_engine_speed_rpm: float = quantity(300.0, 3000.0, "rev/min", "engine speed of the nominal runs")


@dataclass(frozen=True)
class TrackingTest:
    """One row group of the table: a scenario on one actuator."""

    figure: str = text("the dissertation's figure")
    dissertation: str = text("what the dissertation reports for it")
    title: str = text("what the test is")
    actuator: str = choice(("single_rack", "linear"), "actuator configuration")
    kind: str = choice(KINDS, "driver scenario")
    unit: str = choice(("mm", "deg"), "error unit: piston mm, or rotary output degrees")
    speed_m_s: float = quantity(0.0, 35.0, "m/s", "truck speed")
    amplitude_m: float = quantity(0.0, 0.5, "m", "piston amplitude of an open-loop profile")
    frequency_hz: float = quantity(0.0, 10.0, "Hz", "frequency of an open-loop profile")
    path_size_m: float = quantity(0.0, 100.0, "m", "lane offset of a lane change")
    duration_s: float = quantity(1.0, 600.0, "s", "simulated time")


def load_bench(path: Path | None = None) -> tuple[BenchSettings, dict[str, TrackingTest]]:
    """The settings and the tests of a benchmark file (default: the installed bench_tracking.yaml)."""
    document = parse_yaml((path or share_path("dcsteer_tools", "config/bench_tracking.yaml")).read_text())
    settings = build(BenchSettings, flatten(document["bench"]))
    tests = {name: build(TrackingTest, flatten(entry)) for name, entry in document["tests"].items()}
    return settings, tests


def scenario_for(test: TrackingTest, engine_speed_rpm: float) -> Scenario:
    """The driver's scenario: an open-loop piston amplitude becomes the handwheel's through the ratio in use."""
    handwheel = controller_parameters(test.actuator).handwheel
    travel_per_rad_m = handwheel.linkage.pitch_radius_m * handwheel.linkage.linkage_ratio
    ratio = handwheel.steering_ratio(test.speed_m_s)
    amplitude_rad = test.amplitude_m / travel_per_rad_m * ratio if test.kind in OPEN_LOOP else 0.0
    return Scenario(test.kind, test.speed_m_s, engine_speed_rpm, test.path_size_m, amplitude_rad, test.frequency_hz)


def simulate(settings: BenchSettings, test: TrackingTest, controller: str, plant: str) -> ClosedLoopRun:
    """One run of ``test`` with ``controller`` on the ``plant`` (nominal or perturbed)."""
    params = fl60_parameters(test.actuator)
    scenario = scenario_for(test, settings.nominal_engine_speed_rpm)
    if plant == "perturbed":
        params = perturb_plant(params, settings.perturbation)
        scenario = sweep_engine(scenario, settings.perturbation, test.duration_s)
    # The supervisor decides but does not act: a false trip would change the steering law's figures.
    return run_closed_loop(
        params, scenario, controller_parameters(test.actuator, controller), test.duration_s, settings.seed,
        supervise=False,
    )


def _max_or_none(values: np.ndarray) -> float | None:
    return float(np.max(np.abs(values))) if values.size else None


def error_figures(run: ClosedLoopRun, error: np.ndarray, settings: BenchSettings, scale: float) -> dict[str, Any]:
    """Transient, steady-state and RMS error (times ``scale``: to mm or deg) after the start-up."""
    dt_s = float(run.time_s[1] - run.time_s[0])
    window = max(1, round(settings.steady_window_s / dt_s))
    desired = run.position_desired_m
    # Spread of the desired position over the trailing window, by a running max and min.
    padded = np.concatenate((np.full(window, desired[0]), desired))
    views = np.lib.stride_tricks.sliding_window_view(padded, window + 1)[: desired.size]
    steady = (views.max(axis=1) - views.min(axis=1)) <= settings.steady_tolerance_m
    after = run.time_s >= settings.startup_s
    scaled = error * scale
    return {
        "transient_max": _max_or_none(scaled[after & ~steady]),
        "steady_max": _max_or_none(scaled[after & steady]),
        "rms": float(np.sqrt(np.mean(scaled[after] ** 2))),
        "startup_max": _max_or_none(scaled[~after]),
    }


def eta_settle_s(run: ClosedLoopRun) -> float | None:
    """Time after which ARC II's eta_1 estimate stays within 10 % of its final value (None if no eta_1)."""
    eta = run.estimates.get("eta_1_m_s")
    if eta is None:
        return None
    final = float(np.nanmean(eta[-max(1, round(_FINAL_SHARE * eta.size)) :]))
    outside = np.flatnonzero(~(np.abs(eta - final) <= _SETTLE_BAND * abs(final)))
    return 0.0 if outside.size == 0 else float(run.time_s[min(outside[-1] + 1, eta.size - 1)])


def figures(settings: BenchSettings, test: TrackingTest, run: ClosedLoopRun) -> dict[str, Any]:
    """Every figure of one run (the error in the test's unit)."""
    scale = 1e3 if test.unit == "mm" else np.degrees(1.0) / fl60_parameters(test.actuator).actuator.pitch_radius_m
    ff, fb = np.abs(run.beta_feedforward), np.abs(run.beta_feedback)
    return {
        **error_figures(run, run.error_measured_m, settings, scale),
        "true": error_figures(run, run.error_true_m, settings, scale),
        "feedforward_share": float(ff.sum() / (ff.sum() + fb.sum())),
        "peak_valve_v": float(np.max(np.abs(run.valve_voltage_v))),
        "saturated_share": float(np.mean(run.saturated)),
        "eta_settle_s": eta_settle_s(run),
        "failsafe_worst_mode": Mode(int(np.max(run.failsafe_mode))).name,
    }


def _row(job: tuple[BenchSettings, str, TrackingTest, str, str]) -> dict[str, Any]:
    settings, name, test, controller, plant = job
    start = time.perf_counter()
    run = simulate(settings, test, controller, plant)
    wall_s = time.perf_counter() - start
    return {"test": name, "controller": controller, "plant": plant, "wall_s": wall_s, **figures(settings, test, run)}


def _check(name: str, value: float | None, limit: float, detail: str) -> dict[str, Any]:
    passed = value is not None and value <= limit
    return {"target": name, "value": value, "limit": limit, "pass": passed, "detail": detail}


def targets(rows: list[dict[str, Any]], tests: dict[str, TrackingTest]) -> list[dict[str, Any]]:
    """Issue 4's targets, on the perturbed plant."""

    def row(test: str, controller: str) -> dict[str, Any]:
        return next(
            r for r in rows if r["test"] == test and r["controller"] == controller and r["plant"] == "perturbed"
        )

    checks = [
        _check("ARC II DLC transient < 0.5 mm", row("dlc_low_speed", "arc2")["transient_max"], 0.5, "fig. 5.17"),
        _check("ARC II dry park transient < 0.5 mm", row("dry_park", "arc2")["transient_max"], 0.5, "fig. 5.18"),
    ]
    for test in ("dlc_low_speed", "dry_park"):
        checks.append(_check(f"ARC II {test} steady state < 0.1 mm", row(test, "arc2")["steady_max"], 0.1, "mm"))
    sine = row("sine_single_rack", "arc2")
    checks.append(_check("ARC II single-rack sinusoid < 0.25 deg", sine["transient_max"], 0.25, "fig. 5.11, max"))
    for test in tests:
        ratio = row(test, "arc2")["rms"] / row(test, "pid")["rms"]
        checks.append(_check(f"ARC II RMS <= PID RMS / 2, {test}", ratio, 0.5, "ratio of RMS errors"))
        settle = row(test, "arc2")["eta_settle_s"]
        checks.append(_check(f"eta_1 within 10 % of final by 2 s, {test}", settle, 2.0, "settling time, s"))
    return checks


def _fmt(value: float | None, digits: int = 3) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


def table(rows: list[dict[str, Any]], tests: dict[str, TrackingTest]) -> str:
    """The benchmark table as text."""
    header = (
        f"{'test':<19}{'fig':>5} {'unit':<4} {'plant':<9} {'law':<5}{'trans max':>10}{'steady max':>11}{'rms':>8}"
        f"{'true max':>9}{'ff share':>9}{'peak V':>7}{'eta1 s':>7}  dissertation"
    )
    lines = [header, "-" * len(header)]
    for r in rows:
        test = tests[r["test"]]
        true_max = max(v for v in (r["true"]["transient_max"], r["true"]["steady_max"]) if v is not None)
        lines.append(
            f"{r['test']:<19}{test.figure:>5} {test.unit:<4} {r['plant']:<9} {r['controller']:<5}"
            f"{_fmt(r['transient_max']):>10}{_fmt(r['steady_max']):>11}{_fmt(r['rms']):>8}{_fmt(true_max):>9}"
            f"{_fmt(r['feedforward_share'], 2):>9}{_fmt(r['peak_valve_v'], 1):>7}{_fmt(r['eta_settle_s'], 2):>7}"
            f"  {test.dissertation}"
        )
    return "\n".join(lines)


def machine() -> dict[str, str]:
    """Where and on what the benchmark ran."""
    try:
        commit = subprocess.run(
            ["git", "describe", "--always", "--dirty"], capture_output=True, text=True, check=False,
            cwd=Path(__file__).resolve().parent,
        ).stdout.strip()
    except OSError:
        commit = ""
    cpu = next(
        (line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
         if line.startswith("model name")),
        platform.processor(),
    ) if Path("/proc/cpuinfo").exists() else platform.processor()
    return {"platform": platform.platform(), "cpu": cpu, "python": platform.python_version(), "commit": commit}


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``bench_tracking [--json FILE] [--jobs N] [--tests NAME ...]``."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", type=Path, help="write the rows, the targets and the machine here")
    parser.add_argument("--jobs", type=int, default=1, help="runs in parallel (processes)")
    parser.add_argument("--tests", nargs="*", help="only these tests (the targets then cover only them)")
    args = parser.parse_args(argv)
    settings, tests = load_bench()
    if args.tests:
        tests = {name: tests[name] for name in args.tests}
    jobs = [
        (settings, name, test, law, plant) for name, test in tests.items() for plant in PLANTS for law in CONTROLLERS
    ]
    start = time.perf_counter()
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as pool:
            rows = list(pool.map(_row, jobs))
    else:
        rows = [_row(job) for job in jobs]
    wall_s = time.perf_counter() - start
    host = machine()
    simulated_s = sum(tests[r["test"]].duration_s for r in rows)
    print(f"machine: {host['platform']}, {host['cpu']}, Python {host['python']}, commit {host['commit']}")
    print(
        f"baseline: the dissertation's measured figures (right); ROS-free lockstep loop at 1 kHz, seed "
        f"{settings.seed}, sensor noise on; {simulated_s:.0f} s simulated in {wall_s:.0f} s of wall time"
    )
    print("errors: measured position minus desired, after the first "
          f"{settings.startup_s:g} s; 'true max' uses the true piston position")
    print(table(rows, tests))
    lost = [f"{r['test']}/{r['controller']}/{r['plant']}: {r['failsafe_worst_mode']}" for r in rows
            if Mode[r["failsafe_worst_mode"]] in FRONT_LOST_MODES]
    print(f"fail-safe supervisor (decides, does not act): front lost in {len(lost)} of {len(rows)} runs"
          + (f": {', '.join(lost)}" if lost else ""))
    checks = targets(rows, tests) if len(tests) == len(load_bench()[1]) else []
    for c in checks:
        verdict = "PASS" if c["pass"] else "FAIL"
        print(f"{verdict}  {c['target']}: {_fmt(c['value'])} (limit {c['limit']:g}, {c['detail']})")
    if args.json is not None:
        document = {
            "machine": host,
            "settings": asdict(settings),
            "tests": {name: asdict(test) for name, test in tests.items()},
            "wall_s": wall_s,
            "rows": rows,
            "targets": checks,
        }
        args.json.write_text(json.dumps(document, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
