"""A front is silenced while the supervisor commands a fallback and is heard, drives again when it is not heard,
resumes once no fallback is commanded; a command comes into force a vehicle period after its period."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from dcsteer_common.graph import GraphTiming
from dcsteer_common.streams import NODE_STREAMS
from dcsteer_plant.front_silence import (
    ENGAGES_FALLBACK,
    RESUMED,
    SILENCED,
    SUPERVISOR_SILENT,
    FrontSilence,
    FrontSilenceParameters,
    graph_front_silence,
)

MS = 1_000_000
PARAMS = FrontSilenceParameters(supervisor_timeout_s=0.2)
REAR = "rear_axle/command"
#: A command that engages no fallback, and the rear axle steering (REAR_AXLE).
IDLE = SimpleNamespace(active=False, engaged=False, deceleration_m_s2=0.0)
STEERING = SimpleNamespace(active=True)


def _silence() -> FrontSilence:
    """A command in force 2 ns after its stamp: the rules of the supervisor's word alone."""
    return FrontSilence(PARAMS, vehicle_period_ns=1, step_ns=1)


def test_the_front_drives_until_the_supervisor_commands_a_fallback_and_then_not_while_it_is_heard() -> None:
    silence = _silence()
    silence.on_supervisor_command(REAR, 0, IDLE)
    assert silence.allows(5 * MS) == (True, None)
    silence.on_supervisor_command(REAR, 5 * MS, STEERING)
    assert silence.allows(6 * MS) == (False, SILENCED)
    assert silence.allows(200 * MS) == (False, None)  # 195 ms after its last command: still heard


def test_each_fallback_silences_the_front_and_the_table_covers_every_supervisor_command() -> None:
    assert set(ENGAGES_FALLBACK) == set(NODE_STREAMS["failsafe_supervisor"].outputs) - {"failsafe/status"}
    for topic, engaged in (("clutch/command", SimpleNamespace(engaged=True)),
                           ("brake/yaw_request", SimpleNamespace(active=True, deceleration_m_s2=0.0)),
                           ("brake/yaw_request", SimpleNamespace(active=False, deceleration_m_s2=2.0))):
        silence = _silence()
        for other in ENGAGES_FALLBACK:
            silence.on_supervisor_command(other, 0, IDLE)
        silence.on_supervisor_command(topic, 1 * MS, engaged)
        assert silence.allows(2 * MS) == (False, SILENCED), topic


def test_a_silent_supervisor_never_takes_the_front_away_and_a_heard_one_silences_it_again() -> None:
    silence = _silence()
    silence.on_supervisor_command(REAR, 10 * MS, STEERING)
    assert silence.allows(11 * MS) == (False, SILENCED)
    assert silence.allows(211 * MS) == (True, SUPERVISOR_SILENT)  # 201 ms without a command
    silence.on_supervisor_command(REAR, 5 * MS, STEERING)  # an older command is ignored
    assert silence.allows(212 * MS) == (True, None)
    silence.on_supervisor_command(REAR, 212 * MS, STEERING)
    assert silence.allows(213 * MS) == (False, SILENCED)


def test_no_fallback_commanded_resumes_the_front_and_says_so_once() -> None:
    silence = _silence()
    silence.on_supervisor_command(REAR, 0, STEERING)
    assert silence.allows(1 * MS) == (False, SILENCED)
    silence.on_supervisor_command(REAR, 1 * MS, IDLE)
    assert silence.allows(2 * MS) == (True, RESUMED)
    assert silence.allows(3 * MS) == (True, None)


def test_a_command_comes_into_force_a_vehicle_period_after_its_period_whenever_it_came() -> None:
    silence = FrontSilence(PARAMS, vehicle_period_ns=10 * MS, step_ns=1 * MS)
    silence.on_supervisor_command(REAR, 0, IDLE)
    silence.on_supervisor_command(REAR, 20 * MS, STEERING)  # the period ending at 20 ms: in force from 31 ms
    assert silence.allows(30 * MS) == (True, None)
    assert silence.allows(31 * MS) == (False, SILENCED)
    silence.on_supervisor_command(REAR, 40 * MS, IDLE)
    silence.on_supervisor_command(REAR, 50 * MS, STEERING)
    assert silence.allows(51 * MS) == (True, RESUMED)  # the idle one of 40 ms is in force, not yet 50 ms's
    assert silence.allows(61 * MS) == (False, SILENCED)


def test_the_graph_silence_follows_the_vehicle_period_and_a_period_of_0_is_refused() -> None:
    silence = graph_front_silence(PARAMS, GraphTiming(mode="lockstep", control_period_s=0.001,
                                                      vehicle_period_steps=10, command_timeout_s=1.0))
    silence.on_supervisor_command(REAR, 0, STEERING)
    assert silence.allows(10 * MS) == (True, None)
    assert silence.allows(11 * MS) == (False, SILENCED)
    with pytest.raises(ValueError, match="vehicle_period_ns is 0; allowed: 1 or more"):
        FrontSilence(PARAMS, vehicle_period_ns=0, step_ns=1)
