r"""Tracking benchmark: ARC II, ARC I and PID on the nominal and the perturbed truck, against chapter 5.

``main(["--json", FILE])`` runs every test of ``config/bench_tracking.yaml``
with every steering law on the nominal plant and on the perturbed one
(:func:`dcsteer_bench.ros_free_loop.perturb_plant`, the pump speed swept), in the
ROS-free lockstep loop (:func:`dcsteer_bench.ros_free_loop.run_closed_loop`) with
sensor noise at a fixed seed, prints one table with the dissertation's
figure beside each row, then the adaptation runs (a step change of the
plant mid-run, the pump speed held), checks the targets (:func:`targets`)
and writes everything as JSON.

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
- ``saturated_share``: the share of steps the law's command was saturated;
- ``failsafe_worst_mode``: the worst mode of the fail-safe supervisor, which
  runs in every run but whose commands do not reach the truck here (a lost
  front would otherwise change the steering law's figures).

Figures of an adaptation run (:func:`adaptation_figures`), the plant
stepped to the perturbation's leakage or bulk modulus at ``change_s``:

- ``before_max`` and ``after_max``: largest measured :math:`|z_1|` before
  the change (after the start-up) and after it;
- ``recovered_s``: the time after the change from which :math:`|z_1|`
  stays under the test's limit (None if it never does);
- ``settle_s`` of each estimate: the time after the change from which it
  stays within ``settle_band`` of the change it made (None if it never does).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from dcsteer_bench.ros_free_loop import (
    ClosedLoopRun,
    ControllerParameters,
    PlantPerturbation,
    controller_parameters,
    perturb_plant,
    run_closed_loop,
    sweep_engine,
)
from dcsteer_common.config import code_version, share_path
from dcsteer_common.spec import ParameterError, build, choice, flag, flatten, integer, parse_yaml, quantity, text
from dcsteer_control.steering import CONTROLLERS
from dcsteer_failsafe.supervisor import FRONT_LOST_MODES, Mode, SupervisorParameters
from dcsteer_plant.driver import KINDS, OPEN_LOOP, Scenario
from dcsteer_plant.truck_parameters import fl60_parameters

PLANTS = ("nominal", "perturbed")
#: The step changes of the plant the adaptation runs make, by the perturbation's factor they take.
CHANGES = ("pump_leakage_factor", "bulk_modulus_factor")
#: Simulated time before the change whose mean is an estimate's value before it, s.
_BEFORE_WINDOW_S = 0.5
#: The largest settling time of an estimate, and ARC II's RMS against PID's on the truck tests (perturbed).
SETTLE_MAX_S = 2.0
TRUCK_RMS_RATIO_MAX = 0.7
#: ARC I's largest share of saturated steps in any run.
ARC1_SATURATED_MAX = 0.05


@dataclass(frozen=True)
class AdaptationSettings:
    """The step change of the plant that ARC II's adaptation must follow (key ``bench.adaptation``)."""

    tests: str = text("the tests it is run on, comma separated")
    change_s: float = quantity(1.0, 600.0, "s", "simulated time of the change")
    duration_s: float = quantity(2.0, 600.0, "s", "simulated time of the run")
    final_window_s: float = quantity(0.1, 60.0, "s", "an estimate's final value is its mean over the last this")
    settle_band: float = quantity(0.01, 1.0, "1", "settled: within this share of the change the estimate made")

    @property
    def listed_tests(self) -> list[str]:
        """The tests of ``tests``."""
        return [t.strip() for t in self.tests.split(",") if t.strip()]


@dataclass(frozen=True)
class BenchSettings:
    """Seed, start-up and steady-state rules, perturbation, adaptation runs (key ``bench``)."""

    perturbation: PlantPerturbation
    adaptation: AdaptationSettings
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
    transient_limit: float = quantity(0.0, 100.0, "test unit", "largest measured error off steady state; 0: none")
    steady_limit: float = quantity(0.0, 100.0, "test unit", "largest measured error at steady state; 0: none")
    true_limit: float = quantity(0.0, 100.0, "test unit", "largest true error; 0: none")
    truck_test: bool = flag("a test of the truck: ARC II's RMS at most 0.7x PID's on the perturbed plant")

    @property
    def limit(self) -> float:
        """The limit the error is to return under after a change of the plant: the transient one, else the
        steady one."""
        return self.transient_limit or self.steady_limit


def load_bench(path: Path | None = None) -> tuple[BenchSettings, dict[str, TrackingTest]]:
    """The settings and the tests of a benchmark file (default: the installed bench_tracking.yaml)."""
    document = parse_yaml((path or share_path("dcsteer_bench", "config/bench_tracking.yaml")).read_text())
    settings = build(BenchSettings, flatten(document["bench"]))
    tests = {name: build(TrackingTest, flatten(entry)) for name, entry in document["tests"].items()}
    adaptation = settings.adaptation
    unknown = [t for t in adaptation.listed_tests if t not in tests]
    if unknown:
        raise ParameterError(f"parameter 'bench.adaptation.tests' names {', '.join(unknown)}; "
                             f"allowed: {', '.join(tests)}")
    if not adaptation.change_s < adaptation.duration_s:
        raise ParameterError(f"parameter 'bench.adaptation.change_s' = {adaptation.change_s:g} s must be before "
                             f"the end of the run, bench.adaptation.duration_s = {adaptation.duration_s:g} s")
    return settings, tests


def scenario_for(test: TrackingTest, engine_speed_rpm: float) -> Scenario:
    """The driver's scenario: an open-loop piston amplitude becomes the handwheel's through the ratio in use."""
    handwheel = controller_parameters(test.actuator).handwheel
    travel_per_rad_m = handwheel.linkage.pitch_radius_m * handwheel.linkage.linkage_ratio
    ratio = handwheel.steering_ratio(test.speed_m_s)
    amplitude_rad = test.amplitude_m / travel_per_rad_m * ratio if test.kind in OPEN_LOOP else 0.0
    return Scenario(test.kind, test.speed_m_s, engine_speed_rpm, test.path_size_m, amplitude_rad, test.frequency_hz)


def simulate(settings: BenchSettings, test: TrackingTest, controller: str, plant: str,
             controllers: ControllerParameters | None = None) -> ClosedLoopRun:
    """One run of ``test`` with ``controller`` on the ``plant`` (nominal or perturbed); ``controllers``:
    parameter sets other than the source tree's (:mod:`dcsteer_bench.tune_arc1`'s candidates)."""
    perturbation = settings.perturbation if plant == "perturbed" else None
    return simulate_plant(settings, test, controller, perturbation, seed=settings.seed, duration_s=test.duration_s,
                          controllers=controllers)


def simulate_plant(settings: BenchSettings, test: TrackingTest, controller: str,
                   perturbation: PlantPerturbation | None, *, seed: int, duration_s: float,
                   controllers: ControllerParameters | None = None) -> ClosedLoopRun:
    """``test`` with ``controller`` for ``duration_s`` on the nominal plant (``perturbation`` None) or on
    the plant ``perturbation`` makes, its pump speed swept over the test's duration; ``seed``: sensor noise;
    ``controllers``: the parameter sets (default: the source tree's for the test's actuator)."""
    params = fl60_parameters(test.actuator)
    scenario = scenario_for(test, settings.nominal_engine_speed_rpm)
    if perturbation is not None:
        params = perturb_plant(params, perturbation)
        scenario = sweep_engine(scenario, perturbation, test.duration_s)
    # The supervisor decides but does not act: a false trip would change the steering law's figures.
    chosen = (controllers or controller_parameters(test.actuator)).with_law(controller)
    return run_closed_loop(params, scenario, chosen, duration_s, seed, supervise=False)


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


def _scale(test: TrackingTest) -> float:
    """From piston metres to the test's unit (mm, or degrees of the rotary output)."""
    return 1e3 if test.unit == "mm" else float(np.degrees(1.0)) / fl60_parameters(test.actuator).actuator.pitch_radius_m


def holds_after_s(time_s: np.ndarray, ok: np.ndarray, start_s: float) -> float | None:
    """The time after ``start_s`` from which ``ok`` holds to the end (0 if it always did, None if not at the
    end)."""
    after = time_s >= start_s
    bad = np.flatnonzero(after & ~ok)
    if not ok[-1]:
        return None
    return 0.0 if bad.size == 0 else float(time_s[bad[-1] + 1] - start_s)


def adaptation_figures(adaptation: AdaptationSettings, settings: BenchSettings, test: TrackingTest,
                       run: ClosedLoopRun) -> dict[str, Any]:
    """The figures of a run whose plant changed at ``adaptation.change_s`` (module docstring)."""
    t, change = run.time_s, adaptation.change_s
    error = np.abs(run.error_measured_m) * _scale(test)
    settle: dict[str, float | None] = {}
    for name, estimate in run.estimates.items():
        final = float(np.nanmean(estimate[t >= t[-1] - adaptation.final_window_s]))
        before = float(np.nanmean(estimate[(t >= change - _BEFORE_WINDOW_S) & (t < change)]))
        band = adaptation.settle_band * abs(final - before)
        settle[name] = holds_after_s(t, np.abs(estimate - final) <= band, change)
    return {
        "before_max": float(np.max(error[(t >= settings.startup_s) & (t < change)])),
        "after_max": float(np.max(error[t >= change])),
        "recovered_s": holds_after_s(t, error <= test.limit, change),
        "settle_s": settle,
    }


def simulate_change(settings: BenchSettings, test: TrackingTest, controller: str, change: str) -> ClosedLoopRun:
    """``test`` with ``controller``, the pump speed held, the plant stepped to the perturbation's ``change``
    (a factor of CHANGES) at ``change_s``."""
    params = fl60_parameters(test.actuator)
    identity = PlantPerturbation.none()
    changed = perturb_plant(params, replace(identity, **{change: getattr(settings.perturbation, change)}))
    adaptation = settings.adaptation
    return run_closed_loop(
        params, scenario_for(test, settings.nominal_engine_speed_rpm), controller_parameters(test.actuator, controller),
        adaptation.duration_s, settings.seed, supervise=False, plant_change=(adaptation.change_s, changed),
    )


def _adaptation_row(job: tuple[BenchSettings, str, TrackingTest, str, str]) -> dict[str, Any]:
    settings, name, test, controller, change = job
    run = simulate_change(settings, test, controller, change)
    return {"test": name, "controller": controller, "change": change,
            **adaptation_figures(settings.adaptation, settings, test, run)}


def figures(settings: BenchSettings, test: TrackingTest, run: ClosedLoopRun) -> dict[str, Any]:
    """Every figure of one run (the error in the test's unit)."""
    scale = _scale(test)
    ff, fb = np.abs(run.beta_feedforward), np.abs(run.beta_feedback)
    return {
        **error_figures(run, run.error_measured_m, settings, scale),
        "true": error_figures(run, run.error_true_m, settings, scale),
        "feedforward_share": float(ff.sum() / (ff.sum() + fb.sum())),
        "peak_valve_v": float(np.max(np.abs(run.valve_voltage_v))),
        "saturated_share": float(np.mean(run.saturated)),
        "failsafe_worst_mode": Mode(int(np.max(run.failsafe_mode))).name,
        "flow_residual_ratio_max": flow_residual_ratio_max(run, controller_parameters(test.actuator).failsafe),
    }


def flow_residual_ratio_max(run: ClosedLoopRun, supervisor: SupervisorParameters) -> float:
    """The largest share of its threshold the supervisor's flow residual reached once armed (1: a fault)."""
    armed = run.time_s >= supervisor.arm_after_s
    return float(np.max(np.abs(run.flow_residual_m[armed]) / run.flow_threshold_m[armed]))


def _row(job: tuple[BenchSettings, str, TrackingTest, str, str]) -> dict[str, Any]:
    settings, name, test, controller, plant = job
    start = time.perf_counter()
    run = simulate(settings, test, controller, plant)
    wall_s = time.perf_counter() - start
    return {"test": name, "controller": controller, "plant": plant, "wall_s": wall_s, **figures(settings, test, run)}


def _check(name: str, value: float | None, limit: float, detail: str) -> dict[str, Any]:
    passed = value is not None and value <= limit
    return {"target": name, "value": value, "limit": limit, "pass": passed, "detail": detail}


def targets(rows: list[dict[str, Any]], adaptation_rows: list[dict[str, Any]],
            tests: dict[str, TrackingTest]) -> list[dict[str, Any]]:
    """The targets, on the nominal and the perturbed plant: each figure's limits for ARC II; ARC II's RMS at
    most PID's everywhere (0.7x on the truck tests, perturbed); ARC I seldom saturated; no lost front; the
    adaptation settled and the error back under the limit after a step change of the plant."""

    def row(test: str, controller: str, plant: str) -> dict[str, Any]:
        return next(r for r in rows if r["test"] == test and r["controller"] == controller and r["plant"] == plant)

    checks = []
    for name, test in tests.items():
        for plant in PLANTS:
            arc2, pid = row(name, "arc2", plant), row(name, "pid", plant)
            where = f"{name}, {plant}"
            for figure, limit in (("transient_max", test.transient_limit), ("steady_max", test.steady_limit)):
                if limit > 0.0:
                    checks.append(_check(f"ARC II {figure} {where}", arc2[figure], limit, f"fig. {test.figure}, "
                                         f"{test.unit}"))
            if test.true_limit > 0.0:
                true_max = max(v for v in (arc2["true"]["transient_max"], arc2["true"]["steady_max"]) if v is not None)
                checks.append(_check(f"ARC II true max {where}", true_max, test.true_limit, test.unit))
            ratio_max = TRUCK_RMS_RATIO_MAX if test.truck_test and plant == "perturbed" else 1.0
            checks.append(_check(f"ARC II RMS / PID RMS {where}", arc2["rms"] / pid["rms"], ratio_max, "ratio"))
            checks.append(_check(f"ARC I saturated share {where}", row(name, "arc1", plant)["saturated_share"],
                                 ARC1_SATURATED_MAX, "share of steps"))
    lost = sum(Mode[r["failsafe_worst_mode"]] in FRONT_LOST_MODES for r in rows)
    checks.append(_check("supervisor (watching) loses the front", float(lost), 0.0, f"runs of {len(rows)}"))
    for r in (r for r in adaptation_rows if r["controller"] == "arc2"):
        where = f"{r['test']}, {r['change']}"
        for estimate, settle in r["settle_s"].items():
            checks.append(_check(f"ARC II {estimate} settles {where}", settle, SETTLE_MAX_S, "s after the change"))
        checks.append(_check(f"ARC II error back under the limit {where}", r["recovered_s"],
                             SETTLE_MAX_S, "s after the change"))
    return checks


def _fmt(value: float | None, digits: int = 3) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


def table(rows: list[dict[str, Any]], tests: dict[str, TrackingTest]) -> str:
    """The benchmark table as text."""
    header = (
        f"{'test':<19}{'fig':>5} {'unit':<4} {'plant':<9} {'law':<5}{'trans max':>10}{'steady max':>11}{'rms':>8}"
        f"{'true max':>9}{'ff share':>9}{'peak V':>7}{'sat %':>7}  dissertation"
    )
    lines = [header, "-" * len(header)]
    for r in rows:
        test = tests[r["test"]]
        true_max = max(v for v in (r["true"]["transient_max"], r["true"]["steady_max"]) if v is not None)
        lines.append(
            f"{r['test']:<19}{test.figure:>5} {test.unit:<4} {r['plant']:<9} {r['controller']:<5}"
            f"{_fmt(r['transient_max']):>10}{_fmt(r['steady_max']):>11}{_fmt(r['rms']):>8}{_fmt(true_max):>9}"
            f"{_fmt(r['feedforward_share'], 2):>9}{_fmt(r['peak_valve_v'], 1):>7}{100 * r['saturated_share']:>7.1f}"
            f"  {test.dissertation}"
        )
    return "\n".join(lines)


def adaptation_table(rows: list[dict[str, Any]], tests: dict[str, TrackingTest]) -> str:
    """The adaptation runs as text: the error before and after the change, its return, the estimates' settling."""
    header = (f"{'test':<19}{'change':<21}{'law':<5} {'unit':<4}{'before max':>11}{'after max':>10}{'limit':>6}"
              f"{'back s':>7}  estimates settled, s after the change")
    lines = [header, "-" * len(header)]
    for r in rows:
        test = tests[r["test"]]
        settled = ", ".join(f"{k} {_fmt(v, 2)}" for k, v in r["settle_s"].items())
        lines.append(f"{r['test']:<19}{r['change']:<21}{r['controller']:<5} {test.unit:<4}{_fmt(r['before_max']):>11}"
                     f"{_fmt(r['after_max']):>10}{test.limit:>6g}{_fmt(r['recovered_s'], 2):>7}  {settled}")
    return "\n".join(lines)


def machine() -> dict[str, str]:
    """Where and on what the benchmark ran."""
    commit = code_version()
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
    adaptation_tests = [t for t in settings.adaptation.listed_tests if t in tests]  # --tests may leave some out
    adaptation_jobs = [(settings, name, tests[name], law, change) for name in adaptation_tests
                       for change in CHANGES for law in ("arc2", "pid")]
    start = time.perf_counter()
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as pool:
            rows = list(pool.map(_row, jobs))
            adaptation_rows = list(pool.map(_adaptation_row, adaptation_jobs))
    else:
        rows = [_row(job) for job in jobs]
        adaptation_rows = [_adaptation_row(job) for job in adaptation_jobs]
    wall_s = time.perf_counter() - start
    host = machine()
    simulated_s = (sum(tests[r["test"]].duration_s for r in rows)
                   + len(adaptation_rows) * settings.adaptation.duration_s)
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
    closest = max(rows, key=lambda r: r["flow_residual_ratio_max"])
    print(f"flow residual: at most {closest['flow_residual_ratio_max']:.2f} of its threshold once armed "
          f"({closest['test']}/{closest['controller']}/{closest['plant']}; 1 is a fault)")
    print(f"\nadaptation: pump speed held at {settings.nominal_engine_speed_rpm:g} rev/min, the plant stepped to "
          f"the perturbation's factor at {settings.adaptation.change_s:g} s of {settings.adaptation.duration_s:g} s")
    print(adaptation_table(adaptation_rows, tests))
    checks = targets(rows, adaptation_rows, tests) if len(tests) == len(load_bench()[1]) else []
    passed = sum(c["pass"] for c in checks)
    if checks:
        print(f"\ntargets: {passed} of {len(checks)} met")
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
            "adaptation_rows": adaptation_rows,
            "targets": checks,
        }
        args.json.write_text(json.dumps(document, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
