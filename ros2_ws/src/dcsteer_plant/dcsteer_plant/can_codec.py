"""The truck's CAN bus: which frames carry which topic, encoded and decoded with the project's DBC.

The frame layouts live in ``share/dcsteer_plant/config/dcsteer.dbc`` (read
with cantools); a signal is named after the ROS message field it carries, in
the field's SI unit, so a topic's message converts to its frames field by
field and back. One topic may need several frames (/vehicle/state comes from
J1939 CCVS1 and VDC2 and a proprietary frame, each at its own cycle time):
the last frame of its group completes it (:class:`GroupAssembler`).

Anything wrong with a frame raises :class:`FrameError`, whose text names the
frame, the signal, the value and the allowed range; the nodes count these and
report them in /diagnostics, they never stop on one.

J1939 (SAE J1939-21 and -71): a frame of a standard parameter group (a PGN
outside the proprietary A and B ranges) is matched by its PGN, whatever its
priority and source address, as every ECU on a truck may send at its own;
the accepted source addresses of each can be pinned (``accepted_sources``),
and a frame from another is refused by name, PGN and address. Proprietary
frames (the project's own ECUs) keep their exact identifiers. The 1-, 2- and
4-byte signals of a standard group decode their whole valid raw range
(0..0xFA, 0..0xFAFF, 0..0xFAFFFFFF); above it, J1939-71's reserved,
error-indicator and not-available ranges decode to NaN, each with its
reason (:attr:`DecodedFrame.unavailable`), and cost no other signal.

The 1 ms steering frames and every command frame (:data:`E2E_PROTECTED`)
carry an AUTOSAR E2E profile 5 header (:mod:`dcsteer_plant.can_e2e`):
:meth:`CanCodec.encode` counts and protects each, :meth:`CanCodec.decode`
refuses one that fails a check (:class:`E2eError`, by reason).

This module does not import rclpy or python-can.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import cantools
from cantools.database.can import Database, Message, Signal

from dcsteer_plant.can_e2e import COUNTER_SIGNAL, CRC_SIGNAL, E2eProfile, E2eReceiver, E2eSender

#: CAN FD payload lengths (ISO 11898-1:2015); classic frames take 0..8.
FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)


class FrameError(ValueError):
    """A frame that cannot be encoded or decoded; the text says which and why."""


class E2eError(FrameError):
    """A protected frame that failed its end-to-end check; ``reason``: can_e2e's WRONG_CRC, REPEATED or
    COUNTER_JUMP."""

    def __init__(self, name: str, reason: str) -> None:
        self.frame_name, self.reason = name, reason
        super().__init__(f"CAN frame {name}: E2E check failed: {reason}")


class SourceNotAcceptedError(FrameError):
    """A J1939 frame of a known PGN from a source address its ``accepted_sources`` do not list."""

    def __init__(self, name: str, pgn: int, source_address: int, accepted: Collection[int]) -> None:
        self.frame_name, self.pgn, self.source_address = name, pgn, source_address
        listed = ", ".join(f"0x{a:02x}" for a in sorted(accepted))
        super().__init__(f"{name} (PGN {pgn}) from source address 0x{source_address:02x} is not accepted "
                         f"(accepted: {listed})")


#: J1939-71's ranges of a parameter by its length in bits: the largest valid raw value, the first raw value
#: of the error indicators and the first of "not available" (between the valid and the error range: reserved).
J1939_RANGES = {
    8: (0xFA, 0xFE, 0xFF),
    16: (0xFAFF, 0xFE00, 0xFF00),
    32: (0xFAFFFFFF, 0xFE000000, 0xFF000000),
}
#: J1939 identifiers: the 18 bits of a PGN above the source address (EDP, DP, PF, PS).
J1939_PGN_MASK = 0x03FFFF00
#: PF below this: a PDU1 group, whose PS is a destination address, not part of the PGN.
J1939_PDU2_MIN_PF = 240


def j1939_pgn(arbitration_id: int) -> int:
    """The PGN of a 29-bit J1939 identifier: priority and source address dropped, and a PDU1's destination."""
    pgn = (arbitration_id >> 8) & 0x3FFFF
    return pgn & 0x3FF00 if (pgn >> 8) & 0xFF < J1939_PDU2_MIN_PF else pgn


def is_proprietary_pgn(pgn: int) -> bool:
    """Proprietary A (0xEF00, 0x1EF00) and B (0xFF00-0xFFFF, 0x1FF00-0x1FFFF) groups: defined by their maker."""
    return (pgn & 0xFFFF) == 0xEF00 or (pgn & 0xFF00) == 0xFF00


class DecodedFrame(NamedTuple):
    """A decoded frame: its name, its signals in SI units, why each NaN signal of a J1939 group is one, and
    whether its E2E receiver had heard nothing for longer than its timeout before it (counted, then acted on
    as a fresh start)."""

    name: str
    signals: dict[str, float | bool]
    unavailable: dict[str, str]
    e2e_timeout: bool = False


@dataclass(frozen=True)
class Frame:
    """One CAN frame as it is on the bus, independent of the driver library."""

    arbitration_id: int
    is_extended: bool
    is_fd: bool
    data: bytes
    is_error: bool = False
    is_remote: bool = False


@dataclass(frozen=True)
class FrameGroup:
    """A topic carried by CAN frames; the last of ``frames`` completes one message."""

    topic: str  # relative, as the plant's contract names it
    frames: tuple[str, ...]


#: What the truck's I/O module, brake, engine and rear-axle controllers send.
TRUCK_TO_STEERING = (
    FrameGroup("actuator/state", ("ActuatorState",)),
    FrameGroup("pump/state", ("PumpState",)),
    FrameGroup("handwheel/state", ("HandwheelState",)),
    FrameGroup("vehicle/state", ("CCVS1", "VDC2", "WheelAngles")),
    FrameGroup("rear_axle/state", ("RearAxleState",)),
)
#: What the steering computer (the CAN bridge) sends.
STEERING_TO_TRUCK = (
    FrameGroup("pump/valve_command", ("ValveCommand",)),
    FrameGroup("pump/charge_pump_command", ("ChargePumpCommand",)),
    FrameGroup("handwheel/torque_command", ("HandwheelTorqueCommand",)),
    FrameGroup("rear_axle/command", ("RearAxleCommand",)),
    FrameGroup("clutch/command", ("ClutchCommand",)),
    FrameGroup("brake/yaw_request", ("YawMomentRequest",)),
)

#: Every frame the truck's bus carries for the graph.
CONTRACT_FRAMES = tuple(name for g in (*TRUCK_TO_STEERING, *STEERING_TO_TRUCK) for name in g.frames)
#: Simulation only: the lockstep step whose sensor frames follow (the bridge stamps them with it).
SIMULATION_STEP = "SimulationStep"
#: Simulation only: the lockstep step the next command frame answers (the truck files it under that step).
SIMULATION_COMMAND_STEP = "SimulationCommandStep"
SIMULATION_FRAMES = (SIMULATION_STEP, SIMULATION_COMMAND_STEP)
#: The frames that must carry an E2E header: the 1 ms steering loop's, the steering's own 10 ms sensors (the
#: wheel angles, the rear axle's state) and every command; CCVS1 and VDC2 keep J1939-71's layout, which has none.
E2E_PROTECTED = ("ActuatorState", "PumpState", "HandwheelState", "WheelAngles", "RearAxleState",
                 *(name for g in STEERING_TO_TRUCK for name in g.frames))
#: A protected frame's E2E timeout in its cycle times (the valve's I/O module parks it after 3, too).
E2E_TIMEOUT_CYCLES = 3

Value = float | bool


def default_dbc_path() -> Path:
    """The DBC installed with the package (share/dcsteer_plant/config/dcsteer.dbc)."""
    from dcsteer_common.config import share_path

    return share_path("dcsteer_plant", "config/dcsteer.dbc")


def raw_limits(signal: Signal) -> tuple[int, int]:
    """The smallest and largest raw value the signal's bits hold."""
    if signal.is_signed:
        return -(1 << (signal.length - 1)), (1 << (signal.length - 1)) - 1
    return 0, (1 << signal.length) - 1


def not_available_value(signal: Signal) -> float:
    """The physical value of the signal's "not available" code: its largest raw value (J1939-71)."""
    return float(raw_limits(signal)[1] * signal.scale + signal.offset)


class CanCodec:
    """Encodes topic fields to frames and frames to signals, with range checks both ways.

    A NaN sensor field (a dropped sensor) travels as its signal's "not
    available" code and decodes back to NaN, so one lost reading does not cost
    the frame's other signals; unused bits are sent as ones, as J1939 wants.
    """

    def __init__(self, dbc_path: Path | str, accepted_sources: Mapping[str, Collection[int]] | None = None
                 ) -> None:
        try:
            self.database: Database = cantools.database.load_file(str(dbc_path), strict=True)
        except (OSError, ValueError, cantools.database.UnsupportedDatabaseFormatError) as exc:
            raise FrameError(f"CAN database {dbc_path}: {exc}") from None
        self._by_id: dict[tuple[int, bool], Message] = {
            (m.frame_id, m.is_extended_frame): m for m in self.database.messages
        }
        #: Standard J1939 groups, matched by PGN (any priority and source address; a PDU1 group any destination).
        self._by_pgn: dict[int, Message] = {}
        for m in self.database.messages:
            pgn = j1939_pgn(m.frame_id)
            if m.is_extended_frame and not is_proprietary_pgn(pgn):
                if pgn in self._by_pgn:
                    raise FrameError(f"CAN database {dbc_path}: {self._by_pgn[pgn].name} and {m.name} are both "
                                     f"PGN {pgn}; a standard J1939 group is one frame")
                self._by_pgn[pgn] = m
        self._standard_names = frozenset(m.name for m in self._by_pgn.values())
        self.accepted_sources = {name: frozenset(addresses) for name, addresses in (accepted_sources or {}).items()}
        standard = self._standard_names
        wrong = sorted(set(self.accepted_sources) - standard)
        if wrong:
            raise FrameError(f"accepted source addresses for {', '.join(wrong)}: only the standard J1939 groups "
                             f"have them ({', '.join(sorted(standard))})")
        bad = sorted(a for addresses in self.accepted_sources.values() for a in addresses if not 0 <= a <= 0xFD)
        if bad:
            raise FrameError(f"accepted source addresses {bad}: a J1939 source address is 0x00..0xFD")
        self._data_signals = {m.name: [s for s in m.signals if s.name not in (CRC_SIGNAL, COUNTER_SIGNAL)]
                              for m in self.database.messages}
        for name in (*CONTRACT_FRAMES, *SIMULATION_FRAMES):
            message = self.message(name)
            for signal in self.data_signals(name):  # a frame the graph needs must be there, and usable
                self._check_signal(name, signal, self.j1939_range(message, signal))
        self.e2e_profiles = self._e2e_profiles(dbc_path)
        self._e2e_senders = {name: E2eSender(p) for name, p in self.e2e_profiles.items()}
        self._e2e_receivers = {name: E2eReceiver(p) for name, p in self.e2e_profiles.items()}

    def _e2e_profiles(self, dbc_path: Path | str) -> dict[str, E2eProfile]:
        """Each protected frame's E2E profile from the database; FrameError for a frame of E2E_PROTECTED
        without one, a header that is not CRC (16 bits) then counter (8 bits) on whole bytes, little endian,
        and a data ID that is missing or not unique."""
        definitions = self.database.dbc.attribute_definitions if self.database.dbc else {}
        default_delta = definitions["E2EMaxDeltaCounter"].default_value if "E2EMaxDeltaCounter" in definitions else 2
        profiles: dict[str, E2eProfile] = {}
        owners: dict[int, str] = {}
        for message in self.database.messages:
            names = {s.name for s in message.signals}
            if CRC_SIGNAL not in names and COUNTER_SIGNAL not in names:
                if message.name in E2E_PROTECTED:
                    raise FrameError(f"CAN database {dbc_path}: frame {message.name} has no E2E header "
                                     f"({CRC_SIGNAL}, {COUNTER_SIGNAL}); every frame of E2E_PROTECTED "
                                     f"({', '.join(E2E_PROTECTED)}) must carry one")
                continue
            crc, counter = message.get_signal_by_name(CRC_SIGNAL), message.get_signal_by_name(COUNTER_SIGNAL)
            if not (crc.start % 8 == 0 and crc.length == 16 and counter.start == crc.start + 16
                    and counter.length == 8 and crc.byte_order == counter.byte_order == "little_endian"
                    and not crc.is_signed and not counter.is_signed):
                raise FrameError(f"CAN database {dbc_path}: frame {message.name}'s E2E header must be {CRC_SIGNAL} "
                                 f"(16 bits from a whole byte) then {COUNTER_SIGNAL} (8 bits), unsigned, little "
                                 "endian")
            attributes = message.dbc.attributes if message.dbc else {}
            if "E2EDataId" not in attributes:
                raise FrameError(f"CAN database {dbc_path}: frame {message.name} has an E2E header but no E2EDataId")
            data_id = int(attributes["E2EDataId"].value)
            if data_id in owners:
                raise FrameError(f"CAN database {dbc_path}: frames {owners[data_id]} and {message.name} share "
                                 f"E2EDataId {data_id}; each protected frame needs its own")
            owners[data_id] = message.name
            delta = attributes["E2EMaxDeltaCounter"].value if "E2EMaxDeltaCounter" in attributes else default_delta
            try:
                profiles[message.name] = E2eProfile(data_id, crc.start // 8, int(delta),
                                                    E2E_TIMEOUT_CYCLES * self.cycle_time_s(message.name))
            except ValueError as exc:
                raise FrameError(f"CAN database {dbc_path}: frame {message.name}: {exc}") from None
        return profiles

    def data_signals(self, name: str) -> list[Signal]:
        """Frame ``name``'s signals that carry topic fields (its E2E header left out); FrameError if it has none."""
        if name not in self._data_signals:
            self.message(name)  # raises, naming the frames the graph needs
        return self._data_signals[name]

    def j1939_range(self, message: Message, signal: Signal) -> tuple[int, int, int] | None:
        """J1939-71's ranges of ``signal`` (see J1939_RANGES) if it is a 1-, 2- or 4-byte unsigned signal of a
        standard group, else None."""
        if message.name not in self._standard_names or signal.is_signed:
            return None
        return J1939_RANGES.get(signal.length)

    @staticmethod
    def _check_signal(frame_name: str, signal: Signal, j1939: tuple[int, int, int] | None) -> None:
        if signal.is_float:  # decoded as raw integers: an IEEE float signal would be read as garbage
            raise FrameError(f"CAN frame {frame_name}: signal {signal.name} is a float signal; the graph's frames "
                             "carry scaled integers")
        if signal.length == 1:
            return
        if signal.minimum is None or signal.maximum is None:
            raise FrameError(f"CAN frame {frame_name}: signal {signal.name} has no range in the database")
        # The range must fit the bits below the not-available code (J1939: within the valid range).
        low_raw, high_raw = raw_limits(signal)
        if j1939:
            top_raw, where = j1939[0], f"within J1939's valid range (to {j1939[0] * signal.scale + signal.offset:g})"
        else:
            top_raw, where = high_raw - 1, f"below the not-available code {not_available_value(signal):g}"
        for bound in (signal.minimum, signal.maximum):
            if not low_raw <= round((bound - signal.offset) / signal.scale) <= top_raw:
                raise FrameError(f"CAN frame {frame_name}: signal {signal.name}'s range end {bound:g} does not fit "
                                 f"its {signal.length} bits {where}")

    def message(self, name: str) -> Message:
        """The database's frame ``name``; FrameError if it has none."""
        try:
            return self.database.get_message_by_name(name)
        except KeyError:
            raise FrameError(f"CAN database has no frame {name!r} (the graph needs: "
                             f"{', '.join((*CONTRACT_FRAMES, *SIMULATION_FRAMES))})") from None

    def stale_fields(self, name: str) -> dict[str, Value]:
        """What frame ``name``'s signals give when it is stale: NaN, False for a one-bit signal."""
        return {s.name: False if s.length == 1 else math.nan for s in self.data_signals(name)}

    def safe_values(self, name: str) -> dict[str, Value]:
        """What frame ``name``'s receiver applies when its frames stop: each signal's GenSigStartValue (0)."""
        return {s.name: bool(s.initial or 0) if s.length == 1 else float(s.initial or 0.0)
                for s in self.data_signals(name)}

    def cycle_time_s(self, name: str) -> float:
        """The frame's GenMsgCycleTime in seconds."""
        cycle_ms = self.message(name).cycle_time
        if not cycle_ms:
            raise FrameError(f"CAN frame {name} has no GenMsgCycleTime in the database")
        return cycle_ms * 1e-3

    def encode(self, name: str, fields: Mapping[str, Value], *, not_available: bool = False) -> Frame:
        """Frame ``name`` carrying ``fields`` (the signals it has; extra fields are not sent).

        With ``not_available`` (a sensor reading, or a command that stands for
        none) NaN goes out as "not available". Raises FrameError for a
        missing value, a non-finite one and one out of the signal's range.
        """
        message = self.message(name)
        values: dict[str, float] = {CRC_SIGNAL: 0.0, COUNTER_SIGNAL: 0.0} if name in self.e2e_profiles else {}
        for signal in self.data_signals(name):
            if signal.name not in fields:
                raise FrameError(f"CAN frame {name}: no value for signal {signal.name}")
            value = float(fields[signal.name])
            if not_available and math.isnan(value) and signal.length > 1:
                values[signal.name] = not_available_value(signal)
                continue
            low, high = signal.minimum, signal.maximum
            if not math.isfinite(value) or not low <= value <= high:
                raise FrameError(f"CAN frame {name}: {signal.name} = {value!r} refused, allowed {low:g}..{high:g}")
            values[signal.name] = value
        # The ranges are checked above (and fit the bits, checked at load); strict=False lets the
        # not-available codes through.
        try:
            data = message.encode(values, scaling=True, padding=True, strict=False)
        except Exception as exc:  # cantools' own kinds (EncodeError, OverflowError): a frame error like the rest
            raise FrameError(f"CAN frame {name}: cannot encode: {type(exc).__name__}: {exc}") from None
        sender = self._e2e_senders.get(name)
        if sender is not None:
            data = bytearray(data)
            sender.protect(data)
        return Frame(message.frame_id, message.is_extended_frame, message.is_fd, bytes(data))

    def receive_filters(self, names: Collection[str]) -> list[tuple[int, int, bool]]:
        """(identifier, mask, extended) of the bus filters that pass frames ``names``: a standard J1939
        group's by its PGN (any priority and source address), the rest by their exact identifier."""
        filters = []
        for name in names:
            message = self.message(name)
            if message.is_extended_frame and message.name in self._standard_names:
                mask = J1939_PGN_MASK if (message.frame_id >> 16) & 0xFF >= J1939_PDU2_MIN_PF else 0x03FF0000
                filters.append((message.frame_id & mask, mask, True))
            else:
                filters.append((message.frame_id, 0x1FFFFFFF if message.is_extended_frame else 0x7FF,
                                message.is_extended_frame))
        return filters

    def frame_name(self, frame: Frame) -> str | None:
        """The database's name for ``frame``'s identifier, None for an unknown one; SourceNotAcceptedError as
        ``decode``."""
        message = self._message_of(frame)
        return None if message is None else message.name

    def _message_of(self, frame: Frame) -> Message | None:
        """The database's frame for ``frame``'s identifier; SourceNotAcceptedError for a J1939 group's frame
        from a source address its accepted ones do not list."""
        message = self._by_id.get((frame.arbitration_id, frame.is_extended))
        if not frame.is_extended:
            return message
        standard = self._by_pgn.get(j1939_pgn(frame.arbitration_id))
        if standard is None:
            return message  # proprietary (or unknown): the exact identifier only
        accepted = self.accepted_sources.get(standard.name)
        source = frame.arbitration_id & 0xFF
        if accepted is not None and source not in accepted:
            raise SourceNotAcceptedError(standard.name, j1939_pgn(frame.arbitration_id), source, accepted)
        return standard

    def decode(self, frame: Frame, time_s: float) -> DecodedFrame:
        """The frame's name, its signals in SI units (one-bit signals as bool, "not available" as NaN), and
        the reason of each NaN of a J1939 group's signal (reserved, error indicator, not available).

        ``time_s`` is the frame's time on the receiver's clock, for the E2E
        timeout. Raises FrameError for error and remote frames, an unknown
        identifier (SourceNotAcceptedError for a source address not accepted),
        a wrong length or frame format, a protected frame that fails its E2E
        check (E2eError), and a signal outside its database range.
        """
        kind = "extended" if frame.is_extended else "standard"
        if frame.is_error:
            raise FrameError(f"error frame (id 0x{frame.arbitration_id:x})")
        if frame.is_remote:
            raise FrameError(f"remote frame on {kind} id 0x{frame.arbitration_id:x} (none is defined)")
        message = self._message_of(frame)
        if message is None:
            raise FrameError(f"unknown {kind} id 0x{frame.arbitration_id:x}")
        if frame.is_fd != message.is_fd:
            raise FrameError(f"CAN frame {message.name}: a {'CAN FD' if frame.is_fd else 'classic'} frame, the "
                             f"database has {'CAN FD' if message.is_fd else 'classic'}")
        if len(frame.data) != message.length:
            raise FrameError(f"CAN frame {message.name}: {len(frame.data)} data bytes, the database has "
                             f"{message.length}")
        receiver = self._e2e_receivers.get(message.name)
        e2e_timeout = False
        if receiver is not None:
            reason, e2e_timeout = receiver.check(frame.data, time_s)
            if reason is not None:
                raise E2eError(message.name, reason)
        raw = message.decode(frame.data, decode_choices=False, scaling=False, allow_truncated=False)
        signals: dict[str, Value] = {}
        unavailable: dict[str, str] = {}
        for signal in self.data_signals(message.name):
            raw_value = int(raw[signal.name])  # numeric: choices are not decoded
            if signal.length == 1:
                signals[signal.name] = bool(raw_value)
                continue
            j1939 = self.j1939_range(message, signal)
            if j1939 is not None:
                valid_max, error_min, not_available_min = j1939
                if raw_value <= valid_max:  # the whole valid range, beyond the database's range too
                    signals[signal.name] = float(raw_value * signal.scale + signal.offset)
                    continue
                signals[signal.name] = math.nan
                unavailable[signal.name] = ("not available" if raw_value >= not_available_min else
                                            "error indicator" if raw_value >= error_min else "reserved")
                continue
            value = float(raw_value * signal.scale + signal.offset)  # a float, whatever the DBC's scale
            # Half a bit of slack: a value encoded at the range's edge may decode a rounding step beyond it.
            slack = 0.5 * abs(signal.scale)
            if abs(value - not_available_value(signal)) <= slack:
                signals[signal.name] = math.nan
            elif signal.minimum - slack <= value <= signal.maximum + slack:
                signals[signal.name] = value
            else:
                raise FrameError(f"CAN frame {message.name}: {signal.name} = {value:g} out of range "
                                 f"{signal.minimum:g}..{signal.maximum:g}")
        return DecodedFrame(message.name, signals, unavailable, e2e_timeout)

    def reset_e2e(self) -> None:
        """Forget every protected frame received (the bus was lost): the next good one of each starts afresh."""
        for receiver in self._e2e_receivers.values():
            receiver.reset()

    def frame_time_s(self, name: str, bitrate_bit_s: float, data_bitrate_bit_s: float) -> float:
        """Worst-case time frame ``name`` occupies the bus, stuff bits included.

        .. math::

            t_{classic} = \\frac{g + 8n + \\lfloor (g + 8n - 14) / 4 \\rfloor}{f}

        with g = 47 (standard) or 67 (extended identifier) bits of overhead
        (Davis et al. 2007). A CAN FD frame with bit-rate switch spends its
        arbitration and end fields (29 or 48 bits with stuffing, plus 13) at
        the nominal rate and its control, data and CRC fields at the data rate:
        4 + 8n + 4 + CRC (17 bits up to 16 bytes, else 21), one fixed stuff bit
        per 4 CRC bits and at worst one per 4 bits before.
        """
        message = self.message(name)
        n = message.length
        if not message.is_fd:
            overhead = 67 if message.is_extended_frame else 47
            bits = overhead + 8 * n + (overhead - 13 + 8 * n - 1) // 4
            return bits / bitrate_bit_s
        arbitration = 48 if message.is_extended_frame else 29
        crc = 17 if n <= 16 else 21
        data_bits = 1 + 4 + 8 * n + (5 + 8 * n - 1) // 4 + 4 + crc + math.ceil((crc + 4) / 4)
        return (arbitration + 13) / bitrate_bit_s + data_bits / data_bitrate_bit_s

    def bus_load(self, bitrate_bit_s: float, data_bitrate_bit_s: float) -> float:
        """Share of the truck's bus the contract's frames take at their cycle times (worst-case stuffing)."""
        return sum(
            self.frame_time_s(name, bitrate_bit_s, data_bitrate_bit_s) / self.cycle_time_s(name)
            for name in CONTRACT_FRAMES
        )


class AssembledMessage(NamedTuple):
    """A topic's message put together from its frames; ``stale`` names the frames whose fields are NaN."""

    group: FrameGroup
    fields: dict[str, Value]
    stale: tuple[str, ...]


class GroupAssembler:
    """Collects decoded frames into topic messages.

    The frames of a group come from different ECUs at their own cycle times
    (J1939-71: VDC2 every 10 ms, CCVS1 every 100 ms), not in phase. The
    message is built when the group's last frame (its fastest) arrives, from
    the newest value of each other frame while that is younger than 1.5 of
    its own cycle time: a 100 ms speed is used again in each 10 ms message
    until it is stale. A frame past that limit, or never received, gives its
    fields as NaN (a one-bit field as False), and the message names it in
    ``stale``; no message is dropped for it.

    Parameters
    ----------
    groups : tuple of FrameGroup
    frame_cycle_s : mapping of frame name to its cycle time, s
        Frame times (``offer``'s ``time_s``) are on one clock: the receipt in
        real time, the simulation step in lockstep.
    stale_fields : mapping of frame name to the fields it gives when stale
    """

    def __init__(self, groups: tuple[FrameGroup, ...], frame_cycle_s: Mapping[str, float],
                 stale_fields: Mapping[str, Mapping[str, Value]]) -> None:
        self._completing = {g.frames[-1]: g for g in groups}
        self._member = {name: g for g in groups for name in g.frames}
        self._max_age_s = {name: 1.5 * frame_cycle_s[name] for name in self._member}
        self._stale_fields = {name: dict(stale_fields[name]) for name in self._member}
        self._latest: dict[str, tuple[float, dict[str, Value]]] = {}

    def carries(self, frame_name: str) -> bool:
        """True when ``frame_name`` belongs to one of the groups."""
        return frame_name in self._member

    def reset(self) -> None:
        """Forget every frame received (the bus was lost)."""
        self._latest.clear()

    def offer(self, frame_name: str, signals: dict[str, Value], time_s: float) -> AssembledMessage | None:
        """The message ``frame_name`` completes, or None for a frame that completes none."""
        self._latest[frame_name] = (time_s, signals)
        group = self._completing.get(frame_name)
        if group is None:
            return None
        fields: dict[str, Value] = {}
        stale = []
        for name in group.frames:
            received = self._latest.get(name)
            if received is not None and time_s - received[0] <= self._max_age_s[name]:
                fields.update(received[1])
            else:
                fields.update(self._stale_fields[name])
                stale.append(name)
        return AssembledMessage(group, fields, tuple(stale))
