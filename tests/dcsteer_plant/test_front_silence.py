"""A lost front is silenced while the supervisor is heard, drives again when it is not, resumes on re-arm."""

from __future__ import annotations

from dcsteer_plant.front_silence import (
    RESUMED,
    SILENCED,
    SUPERVISOR_SILENT,
    FrontSilence,
    FrontSilenceParameters,
)

NORMAL, REAR_AXLE, SAFE_STOP = 0, 2, 5
MS = 1_000_000


def _silence() -> FrontSilence:
    return FrontSilence(FrontSilenceParameters(supervisor_timeout_s=0.2), lost_from_mode=REAR_AXLE)


def test_the_front_drives_until_the_supervisor_says_it_is_lost_and_then_not_while_it_is_heard() -> None:
    silence = _silence()
    silence.on_supervisor_command(0)
    assert silence.allows(5 * MS) == (True, None)
    silence.on_status(REAR_AXLE)
    assert silence.allows(6 * MS) == (False, SILENCED)
    silence.on_supervisor_command(100 * MS)
    assert silence.allows(290 * MS) == (False, None)  # 190 ms after its last command: still heard
    silence.on_status(SAFE_STOP)
    assert silence.allows(291 * MS) == (False, None)


def test_a_silent_supervisor_never_takes_the_front_away_and_a_heard_one_silences_it_again() -> None:
    silence = _silence()
    silence.on_status(REAR_AXLE)
    assert silence.allows(0) == (True, SUPERVISOR_SILENT)  # never heard at all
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
    silence.on_status(REAR_AXLE)
    assert silence.allows(1 * MS) == (False, SILENCED)
    silence.on_status(NORMAL)
    assert silence.allows(2 * MS) == (True, RESUMED)
    assert silence.allows(3 * MS) == (True, None)
