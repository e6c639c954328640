"""Lockstep alignment: the same steps and values whatever the arrival order."""

from __future__ import annotations

import random

import pytest
from hypothesis import given
from hypothesis import strategies as st

from dcsteer_common.lockstep import StepAligner, StepInput

STEP_NS = 1_000_000
INPUTS = [StepInput("actuator"), StepInput("setpoint"), StepInput("vehicle", period_steps=10)]


def _messages(steps: int) -> list[tuple[str, int, str]]:
    out = []
    for k in range(steps):
        for spec in INPUTS:
            if k % spec.period_steps == 0:
                out.append((spec.name, k * STEP_NS, f"{spec.name}@{k}"))
    return out


def _drain(aligner: StepAligner[str]) -> list[tuple[int, dict[str, str]]]:
    done = []
    while (ready := aligner.pop_ready()) is not None:
        done.append((ready[0], dict(ready[1])))
    return done


@given(st.integers(0, 2**32))
def test_any_arrival_order_within_a_step_gives_the_same_result(seed: int) -> None:
    rng = random.Random(seed)
    aligner: StepAligner[str] = StepAligner(STEP_NS, INPUTS)
    handed_out = []
    for k in range(25):
        batch = [m for m in _messages(25) if m[1] == k * STEP_NS]
        rng.shuffle(batch)
        for name, stamp, value in batch:
            aligner.offer(name, stamp, value)
            if rng.random() < 0.3:  # a resent message of an old step is a duplicate
                aligner.offer(name, stamp, value)
        handed_out += _drain(aligner)
    assert [k for k, _ in handed_out] == list(range(25))
    for k, values in handed_out:
        assert values == {"actuator": f"actuator@{k}", "setpoint": f"setpoint@{k}",
                          "vehicle": f"vehicle@{k - k % 10}"}


def test_step_waits_for_the_slow_stream_of_its_own_period() -> None:
    aligner: StepAligner[str] = StepAligner(STEP_NS, INPUTS)
    aligner.offer("actuator", 10 * STEP_NS, "a10")
    aligner.offer("setpoint", 10 * STEP_NS, "s10")
    aligner.offer("vehicle", 0, "v0")
    assert aligner.pop_ready() is None  # vehicle@10 is due, v0 must not be used
    aligner.offer("vehicle", 10 * STEP_NS, "v10")
    assert aligner.pop_ready() == (10, {"actuator": "a10", "setpoint": "s10", "vehicle": "v10"})


def test_a_lost_step_is_skipped_once_a_later_one_is_complete() -> None:
    aligner: StepAligner[str] = StepAligner(STEP_NS, [StepInput("a"), StepInput("b")])
    aligner.offer("a", 1 * STEP_NS, "a1")  # b1 never comes
    aligner.offer("a", 2 * STEP_NS, "a2")
    aligner.offer("b", 2 * STEP_NS, "b2")
    assert aligner.pop_ready() == (2, {"a": "a2", "b": "b2"})
    assert aligner.skipped == 1


def test_stamps_between_steps_and_bad_specs_are_refused() -> None:
    aligner: StepAligner[str] = StepAligner(STEP_NS, [StepInput("a")])
    with pytest.raises(ValueError, match="not a multiple of the step"):
        aligner.offer("a", STEP_NS + 5, "x")
    with pytest.raises(ValueError, match="period_steps = 0 must be >= 1"):
        StepInput("a", 0)
    with pytest.raises(ValueError, match="distinct names"):
        StepAligner(STEP_NS, [StepInput("a"), StepInput("a")])
