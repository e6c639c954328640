"""End-to-end protection of the steering frames: AUTOSAR E2E profile 5, and the receiver's checks.

Every 1 ms steering frame and every command frame carries a 3-byte E2E
header after its data: a CRC-16 (CCITT-FALSE, polynomial 0x1021, start
0xFFFF, low byte first) and an 8-bit alive counter. The CRC covers the
frame's other bytes (the counter among them) and the frame's 16-bit data
ID, so a frame copied onto another identifier, a corrupted one and one from
a sender of another frame all fail it (AUTOSAR E2E protocol specification,
profile 5; computed by the ``autosar-e2e`` library). Profile 5 rather than
profile 11 (CRC-8, 4-bit counter) because the loop's frames are CAN FD and
up to 20 bytes long: a 16-bit CRC keeps its Hamming distance of 4 over all
of them, and an 8-bit counter tells 255 lost frames from none.

The receiver (:class:`E2eReceiver`, one per protected frame) refuses, and
names as the reason:

- ``wrong CRC``: the CRC does not match (corruption, a masquerading
  frame); the counter state is kept;
- ``repeated counter``: the same counter as the last frame acted on (a
  stuck sender, a frame replayed on the bus);
- ``counter jump``: more than ``max_delta_counter`` frames lost at once;
  the receiver takes the new counter as its reference, so the sender's
  next frame is acted on again.

A frame that comes more than ``timeout_s`` after the last one acted on is
counted as a ``timeout`` and, if its CRC is right, acted on as a fresh
start. What a receiver does while frames stay away is its own watchdog's
business (the truck's I/O module applies the command's safe value, the
bridge publishes a stale source as NaN).

E2E guards against faults of the bus and of the senders, not against an
attacker: the CRC has no key (docs/security.md).

This module does not import rclpy or python-can.
"""

from __future__ import annotations

from dataclasses import dataclass

import e2e

#: The DBC's names of the header's signals.
CRC_SIGNAL = "e2e_crc"
COUNTER_SIGNAL = "e2e_counter"
WRONG_CRC = "wrong CRC"
REPEATED = "repeated counter"
COUNTER_JUMP = "counter jump"


@dataclass(frozen=True)
class E2eProfile:
    """Where a frame's E2E header is and how its receiver judges it.

    Parameters
    ----------
    data_id : int
        The frame's 16-bit data ID (the DBC's ``E2EDataId``), 0..65535.
    offset_bytes : int
        Where the CRC starts in the payload; the counter follows it.
    max_delta_counter : int
        The largest counter step acted on (1: no frame may be lost), 1..255.
    timeout_s : float
        After this long without a frame acted on, the next one is a fresh start, s.
    """

    data_id: int
    offset_bytes: int
    max_delta_counter: int
    timeout_s: float

    def __post_init__(self) -> None:
        if not 0 <= self.data_id <= 0xFFFF:
            raise ValueError(f"E2E data ID {self.data_id} refused, allowed 0..65535")
        if not 1 <= self.max_delta_counter <= 255:
            raise ValueError(f"E2E max_delta_counter {self.max_delta_counter} refused, allowed 1..255")
        if not self.timeout_s > 0.0:
            raise ValueError(f"E2E timeout_s {self.timeout_s!r} refused, allowed > 0 s")
        if self.offset_bytes < 0:
            raise ValueError(f"E2E offset {self.offset_bytes} bytes refused, allowed >= 0")

    def counter(self, data: bytes) -> int:
        """The alive counter of a protected payload."""
        return data[self.offset_bytes + 2]


class E2eSender:
    """Protects the successive payloads of one frame: counter + 1 (mod 256), then the CRC, in place."""

    def __init__(self, profile: E2eProfile) -> None:
        self.profile = profile
        self._counter = 0xFF  # the first frame carries counter 0

    def protect(self, data: bytearray) -> None:
        """Write the header of the next frame into ``data`` (its header bytes are overwritten)."""
        offset = self.profile.offset_bytes
        data[offset + 2] = self._counter  # the library counts on from the payload's own counter
        e2e.p05.e2e_p05_protect(data, self.profile.data_id, length=len(data), offset=offset,
                                increment_counter=True)
        self._counter = data[offset + 2]


class E2eReceiver:
    """The checks of one protected frame at its receiver; see the module's text for the reasons."""

    def __init__(self, profile: E2eProfile) -> None:
        self.profile = profile
        self._counter: int | None = None
        self._time_s = 0.0

    def reset(self) -> None:
        """Forget the last frame (the bus was lost): the next good one is a fresh start."""
        self._counter = None

    def check(self, data: bytes, time_s: float) -> tuple[str | None, bool]:
        """(the reason ``data`` must not be acted on, or None; whether a timeout came before it)."""
        profile = self.profile
        if not e2e.p05.e2e_p05_check(data, profile.data_id, length=len(data), offset=profile.offset_bytes):
            return WRONG_CRC, False
        counter = profile.counter(data)
        timed_out = self._counter is not None and time_s - self._time_s > profile.timeout_s
        if self._counter is None or timed_out:
            self._counter, self._time_s = counter, time_s
            return None, timed_out
        delta = (counter - self._counter) % 256
        if delta == 0:
            return REPEATED, False
        self._counter = counter
        if delta > profile.max_delta_counter:
            return COUNTER_JUMP, False
        self._time_s = time_s
        return None, False
