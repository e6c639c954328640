"""ARC I's tuning (dcsteer_bench.tune_arc1): its objective's order and its coordinate search, without the loop."""

from __future__ import annotations

import math
from dataclasses import astuple, replace
from typing import Any

import pytest

from dcsteer_bench.bench_tracking import TrackingTest, load_bench
from dcsteer_bench.tune_arc1 import (
    LADDERS,
    START,
    Evaluation,
    Gains,
    Score,
    coordinate_search,
    error_ratio,
    score,
)
from dcsteer_common.spec import ParameterError


@pytest.fixture(scope="module")
def tests() -> dict[str, TrackingTest]:
    return load_bench()[1]


def row(test: str, *, saturated: float = 0.0, mode: str = "NORMAL", transient: float | None = 0.1,
        steady: float | None = 0.05) -> dict[str, Any]:
    return {"test": test, "plant": "nominal", "saturated_share": saturated, "failsafe_worst_mode": mode,
            "true": {"transient_max": transient, "steady_max": steady}}


def test_the_error_ratio_takes_each_figure_over_the_tests_own_limit(tests: dict[str, TrackingTest]) -> None:
    # dry_park: transient 1 mm, steady 0.2 mm, true max 1.5 mm; the steady figure is the worst here.
    assert error_ratio(tests["dry_park"], row("dry_park", transient=0.9, steady=0.3)) == pytest.approx(1.5)
    # square_sim judges only the hold (0.2 mm): a step's 10 mm transient is not counted.
    assert error_ratio(tests["square_sim"], row("square_sim", transient=10.0, steady=0.1)) == pytest.approx(0.5)
    # A run that diverged to NaN is infinitely bad, not unjudged; so is a square wave that never held.
    assert error_ratio(tests["sine_sim"], row("sine_sim", transient=math.nan, steady=None)) == math.inf
    assert error_ratio(tests["square_sim"], row("square_sim", transient=3.0, steady=None)) == math.inf


def test_the_objective_puts_failures_then_the_front_then_saturation_then_the_error(
        tests: dict[str, TrackingTest]) -> None:
    calm = score([row("sine_sim", transient=0.5), row("dry_park", transient=0.5, steady=0.1)], tests)
    assert calm == Score(failed=0, lost=0, saturated_excess_per_mille=0, error_ratio=pytest.approx(0.5))
    # 3 % saturated is under the 5 % target and costs nothing; 15 % costs its 10 % above it.
    assert score([row("sine_sim", saturated=0.03)], tests).saturated_excess_per_mille == 0
    assert score([row("sine_sim", saturated=0.15)], tests).saturated_excess_per_mille == 100
    worse_error = score([row("sine_sim", transient=5.0)], tests)
    saturated = score([row("sine_sim", saturated=0.2, transient=0.2)], tests)
    lost = score([row("sine_sim", mode="CLUTCH", transient=0.2)], tests)
    failed = score([row("sine_sim", transient=50.0)], tests)
    assert failed.failed == 1 and worse_error.failed == 0
    assert failed.error_ratio == 0.0  # a failed run is counted, not compared by its error
    assert calm < worse_error < saturated < lost < failed


def fake_evaluator(best: Gains, calls: list[Gains]) -> Any:
    """Scores each gain's distance from ``best`` in ladder steps: a separable bowl the search must descend."""

    def evaluate(gains: Gains) -> Evaluation:
        calls.append(gains)
        distance = sum(abs(a - b) / b for a, b in zip(astuple(gains), astuple(best), strict=True))
        return Evaluation(gains, [], Score(0, 0, 0, distance), 0.0)

    return evaluate


def test_the_search_walks_each_gain_to_the_best_value_on_its_ladder() -> None:
    ladders = {"derivative_filter_cutoff_rad_s": (50.0, 100.0, 200.0), "gain_k3_1_s": (10.0, 30.0, 60.0),
               "gain_k1_1_s": (1.0, 2.0, 5.0, 8.0)}
    target = replace(START, derivative_filter_cutoff_rad_s=200.0, gain_k3_1_s=60.0, gain_k1_1_s=1.0)
    calls: list[Gains] = []
    cache: dict[Gains, Evaluation] = {}

    def cached(gains: Gains) -> Evaluation:
        if gains not in cache:
            cache[gains] = fake_evaluator(target, calls)(gains)
        return cache[gains]

    best, history = coordinate_search(cached, START, ladders, passes=3)
    assert best.gains == target
    assert [e.gains for e in history] == calls  # every candidate once, in the order run
    assert len(set(calls)) == len(calls)


def test_the_search_skips_a_k3_at_or_above_the_filter_cutoff() -> None:
    start = replace(START, derivative_filter_cutoff_rad_s=40.0, gain_k3_1_s=30.0)
    target = replace(start, gain_k3_1_s=60.0)  # infeasible: the search may not reach it
    calls: list[Gains] = []
    best, _ = coordinate_search(fake_evaluator(target, calls), start, {"gain_k3_1_s": (10.0, 30.0, 60.0)}, passes=1)
    assert best.gains == start
    assert all(g.feasible for g in calls)


def test_the_search_stops_after_its_budget() -> None:
    calls: list[Gains] = []
    far = replace(START, gain_k1_1_s=15.0)
    _, history = coordinate_search(fake_evaluator(far, calls), START, {"gain_k1_1_s": (1.0, 2.0, 3.0, 5.0, 8.0,
                                                                                      12.0, 15.0)},
                                   max_evaluations=2)
    assert len(history) == 2


def test_every_ladder_value_is_one_a_parameter_file_may_set() -> None:
    for name, values in LADDERS.items():
        for value in values:
            replace(START, **{name: value}).check()
    with pytest.raises(ParameterError, match=r"arc1\.epsilon_3_m2_s5"):
        replace(START, epsilon_3_m2_s5=1e12).check()
