"""A lost front is silenced while the supervisor is heard, drives again when it is not, resumes on re-arm; a
status comes into force a vehicle period after its period ends."""

from __future__ import annotations

import pytest

from dcsteer_common.graph import GraphTiming
from dcsteer_plant.front_silence import (
    RESUMED,
    SILENCED,
    SUPERVISOR_SILENT,
    FrontSilence,
    FrontSilenceParameters,
    graph_front_silence,
)

NORMAL, REAR_AXLE, SAFE_STOP = 0, 2, 5
MS = 1_000_000
PARAMS = FrontSilenceParameters(supervisor_timeout_s=0.2)


def _silence() -> FrontSilence:
    """A status in force 2 ns after its stamp: the rules of the supervisor's word alone."""
    return FrontSilence(PARAMS, lost_from_mode=REAR_AXLE, vehicle_period_ns=1, step_ns=1)


def test_the_front_drives_until_the_supervisor_says_it_is_lost_and_then_not_while_it_is_heard() -> None:
    silence = _silence()
    silence.on_supervisor_command(0)
    assert silence.allows(5 * MS) == (True, None)
    silence.on_status(REAR_AXLE, 5 * MS)
    assert silence.allows(6 * MS) == (False, SILENCED)
    silence.on_supervisor_command(100 * MS)
    assert silence.allows(290 * MS) == (False, None)  # 190 ms after its last command: still heard
    silence.on_status(SAFE_STOP, 290 * MS)
    assert silence.allows(291 * MS) == (False, None)


def test_a_silent_supervisor_never_takes_the_front_away_and_a_heard_one_silences_it_again() -> None:
    silence = _silence()
    silence.on_status(REAR_AXLE, 0)
    assert silence.allows(1 * MS) == (True, SUPERVISOR_SILENT)  # never heard at all
    silence.on_supervisor_command(10 * MS)
    assert silence.allows(11 * MS) == (False, SILENCED)
    assert silence.allows(211 * MS) == (True, SUPERVISOR_SILENT)  # 201 ms without a command
    silence.on_supervisor_command(5 * MS)  # an older command does not make it heard again
    assert silence.allows(212 * MS) == (True, None)
    silence.on_supervisor_command(212 * MS)
    assert silence.allows(213 * MS) == (False, SILENCED)


def test_re_arming_resumes_the_front_and_says_so_once() -> None:
    silence = _silence()
    silence.on_supervisor_command(0)
    silence.on_status(REAR_AXLE, 0)
    assert silence.allows(1 * MS) == (False, SILENCED)
    silence.on_status(NORMAL, 1 * MS)
    assert silence.allows(2 * MS) == (True, RESUMED)
    assert silence.allows(3 * MS) == (True, None)


def test_a_status_comes_into_force_a_vehicle_period_after_its_period_and_the_newest_of_a_period_wins() -> None:
    silence = FrontSilence(PARAMS, lost_from_mode=REAR_AXLE, vehicle_period_ns=10 * MS, step_ns=1 * MS)
    silence.on_supervisor_command(0)
    silence.on_status(REAR_AXLE, 11 * MS)  # the period ending at 20 ms: in force from 31 ms, whenever it came
    assert silence.allows(30 * MS) == (True, None)
    assert silence.allows(31 * MS) == (False, SILENCED)
    silence.on_status(NORMAL, 41 * MS)
    silence.on_status(REAR_AXLE, 50 * MS)  # the same period: the newer one is in force from 61 ms
    silence.on_status(NORMAL, 45 * MS)  # older than the newest, though it came later: ignored
    assert silence.allows(60 * MS) == (False, None)
    assert silence.allows(61 * MS) == (False, None)
    silence.on_status(NORMAL, 60 * MS)
    assert silence.allows(70 * MS) == (False, None)
    assert silence.allows(71 * MS) == (True, RESUMED)


def test_the_graph_silence_follows_the_vehicle_period_and_a_period_of_0_is_refused() -> None:
    silence = graph_front_silence(PARAMS, GraphTiming(mode="lockstep", control_period_s=0.001,
                                                      vehicle_period_steps=10, command_timeout_s=1.0))
    silence.on_supervisor_command(0)
    silence.on_status(REAR_AXLE, 3 * MS)
    assert silence.allows(20 * MS) == (True, None)
    assert silence.allows(21 * MS) == (False, SILENCED)
    with pytest.raises(ValueError, match="vehicle_period_ns is 0; allowed: 1 or more"):
        FrontSilence(PARAMS, lost_from_mode=REAR_AXLE, vehicle_period_ns=0, step_ns=1)
