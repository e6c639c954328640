"""AUTOSAR E2E profile 5 on the steering frames: the CRC against its closed form, the receiver's checks."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from dcsteer_plant.can_e2e import (
    COUNTER_JUMP,
    REPEATED,
    WRONG_CRC,
    E2eProfile,
    E2eReceiver,
    E2eSender,
)

PROFILE = E2eProfile(data_id=0x1234, offset_bytes=5, max_delta_counter=2, timeout_s=0.003)


def crc16_ccitt_false(data: bytes) -> int:
    """CRC-16/CCITT-FALSE bit by bit: polynomial 0x1021, start 0xFFFF, no reflection, no final XOR."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def _frames(sender: E2eSender, count: int, length: int = 8) -> list[bytes]:
    out = []
    for i in range(count):
        data = bytearray([i & 0xFF] * length)
        sender.protect(data)
        out.append(bytes(data))
    return out


def test_the_autosar_example_all_zero_payload_with_data_id_0x1234() -> None:
    """Profile 5's worked example: 8 zero bytes, header at 0, counter 0: CRC 0xCA1C, low byte first."""
    data = bytearray(8)
    E2eSender(E2eProfile(0x1234, 0, 1, 1.0)).protect(data)
    assert data.hex() == "1cca000000000000"


@given(st.binary(min_size=3, max_size=61), st.integers(0, 0xFFFF), st.data())
def test_the_crc_is_ccitt_false_over_the_other_bytes_then_the_data_id_low_byte_first(
        payload: bytes, data_id: int, draw: st.DataObject) -> None:
    offset = draw.draw(st.integers(0, len(payload) - 3))
    data = bytearray(payload)
    E2eSender(E2eProfile(data_id, offset, 1, 1.0)).protect(data)
    covered = bytes(data[:offset]) + bytes(data[offset + 2:]) + bytes([data_id & 0xFF, data_id >> 8])
    assert data[offset] | data[offset + 1] << 8 == crc16_ccitt_false(covered)
    assert data[offset + 2] == 0  # the first frame's counter
    assert data[:offset] == payload[:offset] and data[offset + 3:] == payload[offset + 3:]


@given(st.binary(min_size=8, max_size=20), st.data())
def test_any_one_to_three_flipped_bits_are_refused(payload: bytes, draw: st.DataObject) -> None:
    """CRC-16/CCITT keeps a Hamming distance of 4 far beyond a 64-byte frame."""
    data = bytearray(payload)
    E2eSender(PROFILE).protect(data)
    bits = draw.draw(st.lists(st.integers(0, 8 * len(data) - 1), min_size=1, max_size=3, unique=True))
    for bit in bits:
        data[bit // 8] ^= 1 << (bit % 8)
    assert E2eReceiver(PROFILE).check(bytes(data), 0.0) == (WRONG_CRC, False)


def test_the_counter_runs_0_to_255_and_wraps_and_each_next_frame_is_acted_on() -> None:
    frames = _frames(E2eSender(PROFILE), 300)
    assert [PROFILE.counter(f) for f in frames[:3]] == [0, 1, 2]
    assert [PROFILE.counter(f) for f in frames[254:258]] == [254, 255, 0, 1]
    receiver = E2eReceiver(PROFILE)
    assert all(receiver.check(f, i * 0.001) == (None, False) for i, f in enumerate(frames))


def test_a_repeat_a_jump_a_foreign_id_and_a_timeout_are_each_told_apart() -> None:
    frames = _frames(E2eSender(PROFILE), 12)
    receiver = E2eReceiver(PROFILE)
    assert receiver.check(frames[0], 0.000) == (None, False)
    assert receiver.check(frames[0], 0.001) == (REPEATED, False)  # replayed, or a stuck sender
    assert receiver.check(frames[2], 0.002) == (None, False)  # one frame lost: within max_delta_counter 2
    assert receiver.check(frames[5], 0.003) == (COUNTER_JUMP, False)  # two lost at once
    assert receiver.check(frames[6], 0.004) == (None, False)  # the jump is the new reference
    other = E2eSender(E2eProfile(0x1235, 5, 2, 0.003))
    assert receiver.check(_frames(other, 8)[7], 0.005) == (WRONG_CRC, False)  # another frame's data ID
    assert receiver.check(frames[7], 0.005) == (None, False)  # a refused CRC leaves the state alone
    assert receiver.check(frames[11], 0.009) == (None, True)  # 4 ms of silence: a fresh start, counted
    assert receiver.check(frames[11], 0.010) == (REPEATED, False)
    receiver.reset()
    assert receiver.check(frames[11], 0.011) == (None, False)


@pytest.mark.parametrize(("field", "value", "allowed"), [
    ("data_id", 0x10000, "0..65535"), ("max_delta_counter", 0, "1..255"), ("timeout_s", 0.0, "> 0 s"),
    ("offset_bytes", -1, ">= 0"),
])
def test_a_profile_out_of_range_is_refused_by_name(field: str, value: float, allowed: str) -> None:
    arguments = {"data_id": 1, "offset_bytes": 0, "max_delta_counter": 1, "timeout_s": 1.0, field: value}
    with pytest.raises(ValueError, match=f"allowed {allowed}"):
        E2eProfile(**arguments)  # type: ignore[arg-type]
