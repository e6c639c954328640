r"""Tuning of ARC I (section 5.2): a coordinate search over its gains on the tracking benchmark's runs.

``python -m dcsteer_bench.tune_arc1 [--json FILE] [--actuators A ...] [--tests NAME ...] [--plants P ...]
[--start GAIN=VALUE ...] [--passes N] [--max-evaluations N]``; without options it reproduces the gains
of ``arc_controller.yaml`` (single rack) and ``arc_controller_linear.yaml`` (linear cylinder).

**What is tuned.** The five gains of :class:`Gains`: :math:`k_1` of the position
loop :math:`x_{2,d} = \dot x_{1,d} - k_1 z_1`, :math:`k_2` of the sliding line
(5.29), :math:`k_3` and :math:`\epsilon_3` of the robust term (5.39)-(5.40) and
the derivative filters' cutoff :math:`\omega_f`, for each actuator on its own
tests: the single rack's on the four single-rack tests, the linear cylinder's
on the five linear ones (its :math:`\eta_2/\eta_{2,min}` is 8.75 against the
single rack's 3.05, so the same :math:`k_3` is a z_3 loop almost three times
faster there, eq. 5.43). The bounds, initial estimates and adaptation rates
stay as configured.

**The runs.** Each candidate runs its actuator's tests of ``bench_tracking.yaml``
on the nominal and the perturbed plant exactly as ``bench tracking`` does
(:func:`dcsteer_bench.bench_tracking.simulate`, same seed, sensor noise on, the
supervisor watching without acting); each run's figures are
:func:`dcsteer_bench.bench_tracking.figures`.

**The objective** (:class:`Score`, compared lexicographically, smaller better):

1. ``failed``: runs whose true error exceeds :data:`FAILED_LIMIT_RATIO` times
   the test's limit, is not finite, or lacks a figure the test judges (a
   square wave whose setpoint never held);
2. ``lost``: runs in which the watching supervisor takes the front for lost
   (its worst mode in ``FRONT_LOST_MODES``, as the bench counts them);
3. ``saturated_excess_per_mille``: the saturated share above the 5 % target
   (``bench_tracking.ARC1_SATURATED_MAX``) summed over the runs, in whole
   tenths of a percent (so round-off does not decide);
4. ``error_ratio``: the worst true error of the runs not failed, each figure
   over the test's limit for it (true transient max over the transient
   limit, true steady max over the steady limit, true max over the
   true-error limit; :func:`error_ratio`).

**The search** (:func:`coordinate_search`): from ``start`` (default
:data:`START`, the point earlier hand tuning reached), for each gain in the
order of :data:`LADDERS` the neighbours on its ladder of values are tried, and
the search walks on in a direction while the score improves; a pass over the
five gains is repeated until one changes nothing, at most ``passes`` times
and ``max_evaluations`` candidates. Candidates that break
:math:`k_3 < \omega_f` (which :class:`~dcsteer_control.arc1.Arc1Parameters`
refuses, section 5.2.3) are skipped; the stronger form, the z_3 loop gain
:math:`k_3 \eta_2/\eta_{2,min}` below :math:`\omega_f`, is printed for each
candidate at the actuator's initial :math:`\eta_2` (``k3 ratio``, below 1:
met) but not imposed; every gain is checked against its range in
:class:`~dcsteer_control.arc1.Arc1Parameters` (:meth:`Gains.check`), so the
result is one a parameter file can set. The configured gains are evaluated first and kept if
nothing beats them. Every evaluation is cached by its gains, so none runs
twice. One process, one run at a time: 20-40 s of wall time a single-rack
candidate, 40-65 s a linear one; the default search ran 45 candidates in 25
minutes.

It prints each evaluation as it ends, then every run of the best gains
(``sat %``, transient max, true max in the test's unit, the error ratio, and
``rate demand``, the swash-plate angle the setpoint's own rate needs) beside
the configured gains' runs, and writes all of it as JSON (``--json``).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from dcsteer_bench.bench_tracking import (
    ARC1_SATURATED_MAX,
    PLANTS,
    BenchSettings,
    TrackingTest,
    figures,
    load_bench,
    simulate,
)
from dcsteer_bench.ros_free_loop import ControllerParameters, controller_parameters
from dcsteer_common.limits import ACTUATORS
from dcsteer_common.spec import field_specs
from dcsteer_control.arc1 import Arc1Parameters
from dcsteer_failsafe.supervisor import FRONT_LOST_MODES, Mode

#: A true error beyond this many times the test's limit fails the run: diverged, or as good as (the
#: earlier gains' worst finite run was 13.5x, the perturbed low-speed lane change's 0.1 mm hold; a dry
#: park that diverged in the search reached 54.6x its 1 mm; the tuned gains' worst run is 6.9x).
FAILED_LIMIT_RATIO = 20.0


@dataclass(frozen=True)
class Gains:
    """The gains of ARC I that the search moves (fields of :class:`~dcsteer_control.arc1.Arc1Parameters`)."""

    gain_k1_1_s: float
    gain_k2_1_s: float
    gain_k3_1_s: float
    epsilon_3_m2_s5: float
    derivative_filter_cutoff_rad_s: float

    @property
    def feasible(self) -> bool:
        """Section 5.2.3's :math:`k_3 < \\omega_f`, which Arc1Parameters enforces."""
        return self.gain_k3_1_s < self.derivative_filter_cutoff_rad_s

    def label(self) -> str:
        """Short text of the five gains."""
        return (f"k1 {self.gain_k1_1_s:g} k2 {self.gain_k2_1_s:g} k3 {self.gain_k3_1_s:g} "
                f"eps3 {self.epsilon_3_m2_s5:.0e} wf {self.derivative_filter_cutoff_rad_s:g}")

    def check(self) -> None:
        """Raise ParameterError if a gain is outside the range its Arc1Parameters field allows (what a
        parameter file could not set, ``dataclasses.replace`` does not refuse)."""
        specs = dict(field_specs(Arc1Parameters))
        for name, value in asdict(self).items():
            specs[name].check(f"arc1.{name}", value)

    def applied(self, controllers: ControllerParameters) -> ControllerParameters:
        """``controllers`` with these gains in its ARC I parameters (checked against their ranges)."""
        self.check()
        steering = controllers.steering
        return replace(controllers, steering=replace(steering, arc1=replace(steering.arc1, **asdict(self))))

    def condition_ratio(self, controllers: ControllerParameters) -> float:
        """:math:`k_3 \\eta_{2,0}/\\eta_{2,min}` over :math:`\\omega_f`: below 1, section 5.2.3's condition
        holds at the initial estimate."""
        arc1 = controllers.steering.arc1
        return (self.gain_k3_1_s * arc1.eta_2_initial_1_m4s2 / arc1.eta_2_min_1_m4s2
                / self.derivative_filter_cutoff_rad_s)


def configured_gains(actuator: str = "single_rack") -> Gains:
    """The gains of the source tree's ``arc_controller.yaml``."""
    arc1 = controller_parameters(actuator, "arc1").steering.arc1
    return Gains(**{f.name: getattr(arc1, f.name) for f in fields(Gains)})


#: Earlier hand tuning on the batch loop: sinusoid and low-speed lane change at 0.1 % and 0 % saturation.
START = Gains(gain_k1_1_s=5.0, gain_k2_1_s=20.0, gain_k3_1_s=30.0, epsilon_3_m2_s5=2.0e7,
              derivative_filter_cutoff_rad_s=100.0)
#: The values each gain may take (each within its Arc1Parameters range), in the order the search visits
#: the gains: the loops from the outside in (k_1, the one that most sets how hard a step drives the pump,
#: first), then the filter and the robust term.
LADDERS: Mapping[str, tuple[float, ...]] = {
    "gain_k1_1_s": (1.0, 2.0, 3.0, 5.0, 8.0, 12.0, 15.0),
    "gain_k2_1_s": (5.0, 10.0, 15.0, 20.0, 30.0, 40.0, 60.0),
    "gain_k3_1_s": (3.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0),
    "derivative_filter_cutoff_rad_s": (50.0, 70.0, 100.0, 150.0, 200.0, 300.0, 400.0),
    "epsilon_3_m2_s5": (2.0e4, 2.0e5, 2.0e6, 2.0e7, 2.0e8),
}


def error_ratio(test: TrackingTest, row: Mapping[str, Any]) -> float:
    """The run's worst true error over the test's limit for it (module docstring, objective 4); infinite if
    the error is not finite or a figure the test judges is missing (the setpoint never held)."""
    true = row["true"]
    present = [v for v in (true["transient_max"], true["steady_max"]) if v is not None]
    true_max = max(present) if present else math.nan
    ratios = []
    for value, limit in ((true["transient_max"], test.transient_limit), (true["steady_max"], test.steady_limit),
                         (true_max, test.true_limit)):
        if limit > 0.0:
            ratios.append(math.inf if value is None or not math.isfinite(value) else value / limit)
    return max(ratios, default=0.0) if math.isfinite(true_max) else math.inf


@dataclass(frozen=True, order=True)
class Score:
    """The objective of a candidate, compared field by field in this order (smaller is better)."""

    failed: int
    lost: int
    saturated_excess_per_mille: int
    error_ratio: float


def score(rows: Sequence[Mapping[str, Any]], tests: Mapping[str, TrackingTest]) -> Score:
    """The :class:`Score` of a candidate's runs (rows of :func:`run_row`)."""
    ratios = [error_ratio(tests[r["test"]], r) for r in rows]
    excess = sum(max(0.0, r["saturated_share"] - ARC1_SATURATED_MAX) for r in rows)
    return Score(
        failed=sum(not ratio <= FAILED_LIMIT_RATIO for ratio in ratios),
        lost=sum(Mode[r["failsafe_worst_mode"]] in FRONT_LOST_MODES for r in rows),
        saturated_excess_per_mille=round(1000.0 * excess),
        error_ratio=max((ratio for ratio in ratios if ratio <= FAILED_LIMIT_RATIO), default=0.0),
    )


def run_row(settings: BenchSettings, name: str, test: TrackingTest, plant: str, gains: Gains) -> dict[str, Any]:
    """One run of ARC I with ``gains``: the bench's figures, the error ratio and the rate the setpoint asks.

    ``rate_demand`` is the largest :math:`|\\dot x_{1,d}|/\\gamma(n_e)` after the start-up, the swash-plate
    angle the setpoint's own rate needs (above ``beta_max`` = 1 no law can follow it).
    """
    controllers = gains.applied(controller_parameters(test.actuator, "arc1"))
    run = simulate(settings, test, "arc1", plant, controllers)
    row = {"test": name, "plant": plant, **figures(settings, test, run)}
    actuator = controllers.steering.actuator
    gamma = np.array([actuator.gamma_m_s(max(n, 1.0)) for n in run.pump_speed_rpm])
    after = run.time_s >= settings.startup_s
    row["rate_demand"] = float(np.max(np.abs(run.velocity_desired_m_s[after]) / gamma[after]))
    row["error_ratio"] = error_ratio(test, row)
    return row


@dataclass(frozen=True)
class Evaluation:
    """A candidate's gains, runs and score."""

    gains: Gains
    rows: list[dict[str, Any]]
    score: Score
    wall_s: float


Evaluate = Callable[[Gains], Evaluation]


def evaluator(settings: BenchSettings, tests: Mapping[str, TrackingTest], plants: Sequence[str],
              log: Callable[[Evaluation], None] | None = None) -> Evaluate:
    """A function that runs a candidate on ``tests`` x ``plants`` one run at a time, cached by its gains."""
    cache: dict[Gains, Evaluation] = {}

    def evaluate(gains: Gains) -> Evaluation:
        if gains not in cache:
            start = time.perf_counter()
            rows = [run_row(settings, name, test, plant, gains) for name, test in tests.items() for plant in plants]
            cache[gains] = Evaluation(gains, rows, score(rows, tests), time.perf_counter() - start)
            if log is not None:
                log(cache[gains])
        return cache[gains]

    return evaluate


def coordinate_search(evaluate: Evaluate, start: Gains, ladders: Mapping[str, Sequence[float]],
                      passes: int = 2, max_evaluations: int = 1000) -> tuple[Evaluation, list[Evaluation]]:
    """The best candidate of the coordinate search (module docstring) and every evaluation it made, in order.

    A gain whose start value is not on its ladder is inserted into it; an infeasible candidate
    (:attr:`Gains.feasible`) is skipped without a run; after ``max_evaluations`` the search stops
    where it is.
    """
    history: list[Evaluation] = []

    def tried(gains: Gains) -> Evaluation:
        result = evaluate(gains)
        if result not in history:
            history.append(result)
        return result

    best = tried(start)
    for _ in range(passes):
        changed = False
        for name, ladder in ladders.items():
            values = sorted({*ladder, getattr(best.gains, name)})
            for direction in (+1, -1):
                index = values.index(getattr(best.gains, name)) + direction
                while 0 <= index < len(values) and len(history) < max_evaluations:
                    candidate = replace(best.gains, **{name: values[index]})
                    if not candidate.feasible:
                        break
                    result = tried(candidate)
                    if not result.score < best.score:
                        break
                    best, changed = result, True
                    index += direction
        if not changed:
            break
    return best, history


def _fmt(value: float | None, digits: int = 3) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


def _true_max(row: Mapping[str, Any]) -> float | None:
    values = [v for v in (row["true"]["transient_max"], row["true"]["steady_max"]) if v is not None]
    return max(values) if values else None


def evaluation_line(result: Evaluation, controllers: ControllerParameters) -> str:
    """One line of the search log: gains, score, the worst saturated share, section 5.2.3's ratio."""
    s = result.score
    worst = max(result.rows, key=lambda r: r["saturated_share"])
    failed = [f"{r['test']}/{r['plant']}" for r in result.rows if not r["error_ratio"] <= FAILED_LIMIT_RATIO]
    return (f"{result.gains.label():<50} failed {s.failed} lost {s.lost} sat excess "
            f"{s.saturated_excess_per_mille / 10:5.1f} % error/limit {s.error_ratio:6.2f}  worst sat "
            f"{100 * worst['saturated_share']:4.1f} % ({worst['test']}/{worst['plant']})  k3 ratio "
            f"{result.gains.condition_ratio(controllers):.1f}  [{result.wall_s:.0f} s]"
            + (f"  failed: {', '.join(failed)}" if failed else ""))


def comparison_table(before: Sequence[Mapping[str, Any]], after: Sequence[Mapping[str, Any]],
                     tests: Mapping[str, TrackingTest]) -> str:
    """Two candidates' runs side by side: sat %, transient max, true max, error/limit, rate demand, lost."""
    header = (f"{'test':<19}{'unit':<5}{'plant':<10}{'sat % before':>13}{'after':>7}{'trans max before':>17}"
              f"{'after':>8}{'true max before':>16}{'after':>8}{'err/limit':>10}{'rate demand':>12}  lost before/after")
    lines = [header, "-" * len(header)]
    for b, a in zip(before, after, strict=True):
        lost = "/".join("yes" if Mode[r["failsafe_worst_mode"]] in FRONT_LOST_MODES else "no" for r in (b, a))
        lines.append(
            f"{a['test']:<19}{tests[a['test']].unit:<5}{a['plant']:<10}{100 * b['saturated_share']:>13.1f}"
            f"{100 * a['saturated_share']:>7.1f}{_fmt(b['transient_max']):>17}{_fmt(a['transient_max']):>8}"
            f"{_fmt(_true_max(b)):>16}{_fmt(_true_max(a)):>8}{a['error_ratio']:>10.2f}{a['rate_demand']:>12.2f}"
            f"  {lost}")
    return "\n".join(lines)


def _parse_start(items: Sequence[str]) -> Gains:
    values = asdict(START)
    for item in items:
        key, _, value = item.partition("=")
        if key not in values:
            raise SystemExit(f"--start {item}: {key!r} is not one of {', '.join(values)}")
        values[key] = float(value)
    return Gains(**values)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", type=Path, help="write every evaluation and the comparison here")
    parser.add_argument("--actuators", nargs="*", choices=ACTUATORS, default=list(ACTUATORS),
                        help="tune the gains of these actuators (each on its own tests)")
    parser.add_argument("--tests", nargs="*", help="only these tests of bench_tracking.yaml")
    parser.add_argument("--plants", nargs="*", choices=PLANTS, default=list(PLANTS), help="plants to run on")
    parser.add_argument("--start", nargs="*", default=[], metavar="GAIN=VALUE", help="start other than START")
    parser.add_argument("--passes", type=int, default=3, help="passes over the gains at most (0: start only)")
    parser.add_argument("--max-evaluations", type=int, default=40,
                        help="candidates run at most per actuator, the start included")
    args = parser.parse_args(argv)
    settings, every_test = load_bench()
    chosen = args.tests or list(every_test)
    document: dict[str, Any] = {"plants": list(args.plants), "actuators": {}}
    before_rows: list[dict[str, Any]] = []
    after_rows: list[dict[str, Any]] = []
    for actuator in args.actuators:
        tests = {n: t for n, t in every_test.items() if n in chosen and t.actuator == actuator}
        if not tests:
            continue
        controllers = controller_parameters(actuator, "arc1")

        def log(result: Evaluation, controllers: ControllerParameters = controllers) -> None:
            print(evaluation_line(result, controllers), flush=True)

        evaluate = evaluator(settings, tests, args.plants, log=log)
        print(f"\nARC I on the {actuator} actuator: {', '.join(tests)} x {', '.join(args.plants)}; "
              "the configured gains first")
        before = evaluate(configured_gains(actuator))
        best, history = coordinate_search(evaluate, _parse_start(args.start), LADDERS, args.passes,
                                          args.max_evaluations)
        if before.score < best.score:
            best = before
        print(f"best for {actuator}: {best.gains.label()}  ({best.score})")
        before_rows += before.rows
        after_rows += best.rows
        document["actuators"][actuator] = {
            "tests": list(tests),
            "configured": {"gains": asdict(before.gains), "score": asdict(before.score), "rows": before.rows},
            "best": {"gains": asdict(best.gains), "score": asdict(best.score), "rows": best.rows},
            "evaluations": [{"gains": asdict(e.gains), "score": asdict(e.score), "wall_s": e.wall_s,
                             "rows": e.rows} for e in history],
        }
    print("\nbefore: the configured gains; after: the best of each actuator's search")
    print(comparison_table(before_rows, after_rows, every_test))
    lost = sum(Mode[r["failsafe_worst_mode"]] in FRONT_LOST_MODES for r in after_rows)
    print(f"fail-safe supervisor (watching): front lost in {lost} of {len(after_rows)} runs after")
    if args.json is not None:
        args.json.write_text(json.dumps(document, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
