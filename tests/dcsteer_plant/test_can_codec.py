"""The CAN codec: every topic round-trips through dcsteer.dbc, bad frames are refused by name, bus load."""

from __future__ import annotations

import math
import socket
import threading
import time
from typing import Any

import can
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dcsteer_common.streams import STREAMS
from dcsteer_plant.can_bridge_node import check_topics
from dcsteer_plant.can_bus import close_bus
from dcsteer_plant.can_codec import (
    E2E_PROTECTED,
    FD_LENGTHS,
    STEERING_TO_TRUCK,
    TRUCK_TO_STEERING,
    CanCodec,
    E2eError,
    Frame,
    FrameError,
    GroupAssembler,
    SourceNotAcceptedError,
    default_dbc_path,
)

CODEC = CanCodec(default_dbc_path())
GROUPS = (*TRUCK_TO_STEERING, *STEERING_TO_TRUCK)


def _decode(frame: Frame) -> Any:
    """``frame`` decoded by CODEC as the first frame its E2E receivers see (the tests here share CODEC and
    encode without decoding; the E2E sequence is tested in test_can_e2e and below)."""
    CODEC.reset_e2e()
    return CODEC.decode(frame, 0.0)


def _signal_values(frame_name: str) -> st.SearchStrategy[dict[str, Any]]:
    """Any value inside each signal's database range (booleans for one-bit signals)."""
    signals = CODEC.data_signals(frame_name)
    return st.fixed_dictionaries({
        s.name: st.booleans() if s.length == 1 else st.floats(float(s.minimum), float(s.maximum))
        for s in signals
    })


@pytest.mark.parametrize("frame_name", [name for g in GROUPS for name in g.frames])
@settings(max_examples=200, deadline=None)
@given(data=st.data())
def test_every_frame_round_trips_within_half_a_bit(frame_name: str, data: st.DataObject) -> None:
    values = data.draw(_signal_values(frame_name))
    frame = CODEC.encode(frame_name, values)
    name, decoded, unavailable, _ = _decode(frame)
    assert name == frame_name and unavailable == {}
    for signal in CODEC.data_signals(frame_name):
        assert type(decoded[signal.name]) is (bool if signal.length == 1 else float)  # as the message fields want
        if signal.length == 1:
            assert decoded[signal.name] is values[signal.name]
        else:
            assert abs(float(decoded[signal.name]) - values[signal.name]) <= 0.5 * signal.scale + 1e-12


def test_the_database_carries_exactly_the_fields_of_every_topic() -> None:
    check_topics(CODEC)  # raises naming the frame and the topic otherwise
    for group in GROUPS:
        assert group.topic in STREAMS


def test_fd_frames_have_fd_lengths_and_classic_frames_at_most_8_bytes() -> None:
    for message in CODEC.database.messages:
        assert message.length in (FD_LENGTHS if message.is_fd else range(9)), message.name


@pytest.mark.parametrize(
    ("frame_name", "values", "text"),
    [
        ("ValveCommand", {"voltage_v": 55.0}, "ValveCommand: voltage_v = 55.0 refused, allowed -10..10"),
        ("ValveCommand", {"voltage_v": math.inf}, "voltage_v = inf refused"),
        ("ChargePumpCommand", {"speed_rpm": -1.0}, "speed_rpm = -1.0 refused, allowed 0..8000"),
        ("ValveCommand", {}, "no value for signal voltage_v"),
    ],
)
def test_a_value_the_frame_cannot_carry_is_refused_by_name(frame_name: str, values: dict[str, float],
                                                           text: str) -> None:
    with pytest.raises(FrameError, match=text.replace(".", r"\.")):
        CODEC.encode(frame_name, values)


def _valid(frame_name: str) -> Frame:
    return CODEC.encode(frame_name, {s.name: 0.0 if s.minimum <= 0.0 else s.minimum
                                     for s in CODEC.data_signals(frame_name)})


@pytest.mark.parametrize(
    ("frame", "text"),
    [
        (Frame(0x7FF, False, False, b"\x00" * 8), "unknown standard id 0x7ff"),
        (Frame(0x100, True, False, b"\x00" * 8), "unknown extended id 0x100"),
        (Frame(0x100, False, True, b"\x00" * 8), "ActuatorState: 8 data bytes, the database has 20"),
        (Frame(0x100, False, False, b"\x00" * 16), "ActuatorState: a classic frame, the database has CAN FD"),
        (Frame(0x100, False, True, b"", is_error=True), "error frame"),
        (Frame(0x80, False, False, b"", is_remote=True), "remote frame"),
        # A proprietary frame (WheelAngles, PGN 0xFF10) keeps its exact identifier: from another address it is
        # no frame of the graph.
        (Frame(0x18FF1017, True, False, b"\x00" * 8), "unknown extended id 0x18ff1017"),
    ],
)
def test_a_malformed_frame_is_refused_with_what_is_wrong(frame: Frame, text: str) -> None:
    with pytest.raises(FrameError, match=text):
        _decode(frame)


@settings(max_examples=500, deadline=None)
@given(
    arbitration_id=st.sampled_from([m.frame_id for m in CODEC.database.messages]) | st.integers(0, 2**29 - 1),
    is_extended=st.booleans(),
    is_fd=st.booleans(),
    data=st.binary(max_size=64),
    kind=st.sampled_from(["data", "error", "remote"]),
)
def test_any_frame_either_decodes_into_range_or_raises_frame_error(
    arbitration_id: int, is_extended: bool, is_fd: bool, data: bytes, kind: str
) -> None:
    is_error, is_remote = kind == "error", kind == "remote"
    frame = Frame(arbitration_id, is_extended, is_fd, data, is_error=is_error, is_remote=is_remote)
    try:
        name, signals, unavailable, _ = _decode(frame)
    except FrameError:
        return
    assert not (is_error or is_remote)
    message = CODEC.message(name)
    for signal in CODEC.data_signals(name):
        value = float(signals[signal.name])
        if signal.length == 1 or math.isnan(value):  # bool, or not available
            continue
        slack = 0.5 * signal.scale
        j1939 = CODEC.j1939_range(message, signal)
        top = j1939[0] * signal.scale + signal.offset if j1939 else signal.maximum + slack
        assert signal.minimum - slack <= value <= top
    assert set(unavailable) <= {s.name for s in CODEC.data_signals(name) if math.isnan(float(signals[s.name]))}


def test_a_dropped_sensor_goes_as_not_available_and_costs_no_other_signal() -> None:
    fields = {"position_m": 0.01, "velocity_m_s": math.nan, "output_angle_rad": 0.2, "road_wheel_angle_rad": 0.05,
              "pressure_a_pa": math.nan, "pressure_b_pa": 3e6}
    frame = CODEC.encode("ActuatorState", fields, not_available=True)
    _, decoded, _, _ = _decode(frame)
    assert math.isnan(float(decoded["velocity_m_s"])) and math.isnan(float(decoded["pressure_a_pa"]))
    assert abs(float(decoded["position_m"]) - 0.01) < 1e-7 and abs(float(decoded["pressure_b_pa"]) - 3e6) <= 50
    # J1939's own not-available code (0xFFFF) decodes to NaN too, and unused bits go out as ones.
    vdc2 = CODEC.encode("VDC2", {"yaw_rate_rad_s": math.nan, "lateral_accel_m_s2": 0.0}, not_available=True)
    assert vdc2.data[3:5] == b"\xff\xff" and vdc2.data[:3] == b"\xff\xff\xff" and vdc2.data[7] == 0xFF
    assert math.isnan(float(_decode(vdc2)[1]["yaw_rate_rad_s"]))


def _ccvs1(speed_raw: int, arbitration_id: int = 0x18FEF100) -> Frame:
    """CCVS1 with the wheel-based speed's raw value at bytes 2-3 (J1939-71 SPN 84), every other byte 0xFF."""
    data = bytearray(b"\xff" * 8)
    data[1:3] = speed_raw.to_bytes(2, "little")
    return Frame(arbitration_id, True, False, bytes(data))


@pytest.mark.parametrize("arbitration_id", [0x18FEF100, 0x18FEF117, 0x0CFEF1EE, 0x1CFEF103])
def test_a_standard_j1939_group_is_matched_by_pgn_whatever_its_priority_and_source(arbitration_id: int) -> None:
    name, signals, _, _ = _decode(_ccvs1(round(20.0 / 0.00108506944444444), arbitration_id))
    assert name == "CCVS1" and float(signals["speed_m_s"]) == pytest.approx(20.0, abs=0.0006)


def test_pinned_source_addresses_refuse_the_others_by_pgn_and_address() -> None:
    codec = CanCodec(default_dbc_path(), {"CCVS1": [0x00, 0x17]})
    assert codec.decode(_ccvs1(100, 0x18FEF117), 0.0).name == "CCVS1"
    with pytest.raises(SourceNotAcceptedError, match=r"CCVS1 \(PGN 65265\) from source address 0x03 is not "
                                                     r"accepted \(accepted: 0x00, 0x17\)") as refused:
        codec.decode(_ccvs1(100, 0x18FEF103), 0.0)
    assert (refused.value.pgn, refused.value.source_address) == (65265, 0x03)
    assert codec.decode(Frame(0x18F00903, True, False, b"\xff" * 8), 0.0).name == "VDC2"  # not pinned: any address
    with pytest.raises(FrameError, match="only the standard J1939 groups have them"):
        CanCodec(default_dbc_path(), {"WheelAngles": [0]})
    with pytest.raises(FrameError, match=r"a J1939 source address is 0x00\.\.0xFD"):
        CanCodec(default_dbc_path(), {"CCVS1": [0xFE]})


@pytest.mark.parametrize(("raw", "reason"), [
    (0xFB00, "reserved"), (0xFDFF, "reserved"), (0xFE00, "error indicator"), (0xFEFF, "error indicator"),
    (0xFF00, "not available"), (0xFFFF, "not available"),
])
def test_j1939_special_values_decode_to_nan_with_their_reason(raw: int, reason: str) -> None:
    decoded = _decode(_ccvs1(raw))
    assert math.isnan(float(decoded.signals["speed_m_s"])) and decoded.unavailable == {"speed_m_s": reason}


def test_the_whole_j1939_valid_range_decodes_and_a_special_value_costs_no_other_signal() -> None:
    top = _decode(_ccvs1(0xFAFF)).signals["speed_m_s"]
    assert float(top) == pytest.approx(250.996 / 3.6, abs=1e-3)  # 0xFAFF: 250.996 km/h, above the DBC's 69.72
    assert float(_decode(_ccvs1(0)).signals["speed_m_s"]) == 0.0
    # VDC2: yaw rate at the error indicator, lateral acceleration valid.
    lateral_raw = round((1.0 + 15.687) / 0.00048828125)
    data = bytes([0xFF, 0xFF, 0xFF, 0x00, 0xFE, *lateral_raw.to_bytes(2, "little"), 0xFF])
    decoded = _decode(Frame(0x18F0090B, True, False, data))
    assert decoded.unavailable == {"yaw_rate_rad_s": "error indicator"}
    assert float(decoded.signals["lateral_accel_m_s2"]) == pytest.approx(1.0, abs=0.0003)


def test_the_bus_filters_pass_a_standard_group_from_any_source_and_the_rest_by_exact_id() -> None:
    filters = dict(((name, f) for name, f in zip(("CCVS1", "WheelAngles", "ActuatorState"),
                                                 CODEC.receive_filters(["CCVS1", "WheelAngles", "ActuatorState"]),
                                                 strict=True)))

    def passes(name: str, arbitration_id: int) -> bool:
        can_id, mask, _ = filters[name]
        return arbitration_id & mask == can_id & mask

    assert passes("CCVS1", 0x0CFEF117) and passes("CCVS1", 0x18FEF100) and not passes("CCVS1", 0x18FEF200)
    assert passes("WheelAngles", 0x18FF102A) and not passes("WheelAngles", 0x18FF1017)
    assert filters["ActuatorState"] == (0x100, 0x7FF, False)


def test_a_database_with_two_frames_of_one_standard_pgn_or_a_float_signal_is_refused(tmp_path: Any) -> None:
    text = default_dbc_path().read_text()
    # A second VDC2 from another source address (0x17): the same PGN, 61449.
    twin = text.replace("BO_ 2566844672 CCVS1: 8 TRUCK",
                        "BO_ 2565867799 VDC2Twin: 8 TRUCK\n\nBO_ 2566844672 CCVS1: 8 TRUCK")
    (tmp_path / "twin.dbc").write_text(twin)
    with pytest.raises(FrameError, match="VDC2 and VDC2Twin are both PGN 61449"):
        CanCodec(tmp_path / "twin.dbc")
    # The valve voltage as an IEEE float (SIG_VALTYPE_ 1): the codec reads raw integers.
    floating = text + "\nSIG_VALTYPE_ 128 voltage_v : 1;\n"
    (tmp_path / "float.dbc").write_text(floating)
    with pytest.raises(FrameError, match="ValveCommand: signal voltage_v is a float signal"):
        CanCodec(tmp_path / "float.dbc")


def test_a_database_whose_range_holds_the_not_available_code_is_refused(tmp_path: Any) -> None:
    text = default_dbc_path().read_text().replace('[-1.05|1.05] "" STEERING', '[-1.05|1.63835] "" STEERING')
    (tmp_path / "bad.dbc").write_text(text)
    with pytest.raises(FrameError, match=r"PumpState: signal beta's range end 1\.63835 does not fit its 16 bits "
                                         r"below the not-available code 1\.63835"):
        CanCodec(tmp_path / "bad.dbc")


def test_every_steering_loop_and_command_frame_carries_its_own_e2e_header_after_its_data() -> None:
    assert set(CODEC.e2e_profiles) == set(E2E_PROTECTED)
    assert len({p.data_id for p in CODEC.e2e_profiles.values()}) == len(E2E_PROTECTED)
    for name, profile in CODEC.e2e_profiles.items():
        data_end = max(s.start + s.length for s in CODEC.data_signals(name))
        assert profile.offset_bytes == -(-data_end // 8)  # the first whole byte after the data
        assert profile.offset_bytes + 3 <= CODEC.message(name).length
        assert profile.timeout_s == pytest.approx(3 * CODEC.cycle_time_s(name))
    assert "CCVS1" not in CODEC.e2e_profiles  # a J1939-71 group keeps its standard layout


def _valve(codec: CanCodec, voltage_v: float) -> Frame:
    return codec.encode("ValveCommand", {"voltage_v": voltage_v})


def test_the_receiver_acts_on_a_sequence_and_refuses_a_repeat_a_jump_and_a_corrupted_frame() -> None:
    sender, receiver = CanCodec(default_dbc_path()), CanCodec(default_dbc_path())
    frames = [_valve(sender, 0.1 * i) for i in range(8)]
    assert [receiver.decode(f, 0.001 * i).signals["voltage_v"] for i, f in enumerate(frames[:3])] == \
        pytest.approx([0.0, 0.1, 0.2])
    with pytest.raises(E2eError, match="ValveCommand: E2E check failed: repeated counter"):
        receiver.decode(frames[2], 0.003)
    with pytest.raises(E2eError, match="counter jump"):
        receiver.decode(frames[6], 0.004)  # three lost at once; max_delta_counter is 2
    assert receiver.decode(frames[7], 0.005).signals["voltage_v"] == pytest.approx(0.7)
    corrupted = bytearray(_valve(sender, 1.0).data)
    corrupted[0] ^= 0x04  # 1 V becomes another voltage in range: only the CRC tells
    with pytest.raises(E2eError, match="wrong CRC") as refused:
        receiver.decode(Frame(0x80, False, True, bytes(corrupted)), 0.006)
    assert refused.value.reason == "wrong CRC" and refused.value.frame_name == "ValveCommand"
    late = receiver.decode(_valve(sender, 2.0), 0.5)  # a frame after 0.5 s of silence: counted, then acted on
    assert late.e2e_timeout and late.signals["voltage_v"] == pytest.approx(2.0)


def test_a_frame_copied_onto_another_protected_identifier_fails_its_crc() -> None:
    sender, receiver = CanCodec(default_dbc_path()), CanCodec(default_dbc_path())
    pump = sender.encode("PumpState", {"beta": 0.1, "shaft_speed_rpm": 1500.0, "charge_pressure_pa": 2e6})
    handwheel = CODEC.message("HandwheelState")
    assert len(pump.data) == handwheel.length  # the same length: the layout alone would not tell them apart
    with pytest.raises(E2eError, match="HandwheelState: E2E check failed: wrong CRC"):
        receiver.decode(Frame(handwheel.frame_id, False, True, pump.data), 0.0)


def test_a_database_without_an_e2e_header_on_a_command_or_with_a_shared_data_id_is_refused(tmp_path: Any) -> None:
    text = default_dbc_path().read_text()
    bare = text.replace(' SG_ voltage_v : 0|16@1- (0.001,0) [-10|10] "V" TRUCK\n SG_ e2e_crc : 16|16@1+ (1,0) '
                        '[0|65535] "" TRUCK\n SG_ e2e_counter : 32|8@1+ (1,0) [0|255] "" TRUCK\n',
                        ' SG_ voltage_v : 0|16@1- (0.001,0) [-10|10] "V" TRUCK\n')
    assert bare != text
    (tmp_path / "bare.dbc").write_text(bare)
    with pytest.raises(FrameError, match="frame ValveCommand has no E2E header"):
        CanCodec(tmp_path / "bare.dbc")
    shared = text.replace('BA_ "E2EDataId" BO_ 129 514;', 'BA_ "E2EDataId" BO_ 129 513;')
    assert shared != text
    (tmp_path / "shared.dbc").write_text(shared)
    with pytest.raises(FrameError, match="frames ValveCommand and HandwheelTorqueCommand share E2EDataId 513"):
        CanCodec(tmp_path / "shared.dbc")


def _vehicle_frames() -> dict[str, dict[str, Any]]:
    return {
        "CCVS1": _decode(CODEC.encode("CCVS1", {"speed_m_s": 20.0}))[1],
        "VDC2": _decode(CODEC.encode("VDC2", {"yaw_rate_rad_s": 0.1, "lateral_accel_m_s2": 1.0}))[1],
        "WheelAngles": _decode(CODEC.encode("WheelAngles", {"front_wheel_angle_rad": 0.05,
                                                               "rear_wheel_angle_rad": 0.0}))[1],
    }


def _assembler() -> GroupAssembler:
    frames = [name for g in TRUCK_TO_STEERING for name in g.frames]
    return GroupAssembler(TRUCK_TO_STEERING, {n: CODEC.cycle_time_s(n) for n in frames},
                          {n: CODEC.stale_fields(n) for n in frames})


def test_vehicle_state_comes_from_the_three_frames_and_j1939s_cycle_times() -> None:
    assert (CODEC.cycle_time_s("CCVS1"), CODEC.cycle_time_s("VDC2")) == (0.1, 0.01)  # J1939-71
    assembler, frames = _assembler(), _vehicle_frames()
    assert assembler.offer("CCVS1", frames["CCVS1"], 0.0000) is None
    assert assembler.offer("VDC2", frames["VDC2"], 0.0001) is None
    completed = assembler.offer("WheelAngles", frames["WheelAngles"], 0.0002)
    assert completed is not None and completed.stale == ()
    assert completed.group.topic == "vehicle/state"
    assert set(completed.fields) == {"speed_m_s", "yaw_rate_rad_s", "lateral_accel_m_s2", "front_wheel_angle_rad",
                                     "rear_wheel_angle_rad"}
    assert abs(float(completed.fields["speed_m_s"]) - 20.0) < 1e-3


def test_a_slow_source_is_used_again_until_past_one_and_a_half_of_its_cycle_then_nan_and_named() -> None:
    assembler, frames = _assembler(), _vehicle_frames()
    assembler.offer("CCVS1", frames["CCVS1"], 0.0)
    speeds, stale = [], []
    for cycle in range(20):  # VDC2 and WheelAngles every 10 ms, the 100 ms speed only once
        time_s = cycle * 0.010 + 0.0001
        assembler.offer("VDC2", frames["VDC2"], time_s)
        completed = assembler.offer("WheelAngles", frames["WheelAngles"], time_s + 0.0001)
        assert completed is not None  # one message every 10 ms: none is dropped
        speeds.append(float(completed.fields["speed_m_s"]))
        stale.append(completed.stale)
    # 0.15 s: 1.5 of CCVS1's 100 ms cycle. Up to it the speed is used again, past it NaN, and named.
    assert all(abs(s - 20.0) < 1e-3 for s in speeds[:15]) and all(math.isnan(s) for s in speeds[15:])
    assert stale == [()] * 15 + [("CCVS1",)] * 5
    # A 10 ms source missing for two cycles is stale at once; the others are still used.
    assembler.offer("CCVS1", frames["CCVS1"], 0.2)
    completed = assembler.offer("WheelAngles", frames["WheelAngles"], 0.2202)
    assert completed is not None and completed.stale == ("VDC2",)
    assert math.isnan(float(completed.fields["yaw_rate_rad_s"]))
    assert abs(float(completed.fields["speed_m_s"]) - 20.0) < 1e-3


def test_a_source_never_received_is_nan_and_named() -> None:
    completed = _assembler().offer("WheelAngles", _vehicle_frames()["WheelAngles"], 0.0)
    assert completed is not None and completed.stale == ("CCVS1", "VDC2")
    assert math.isnan(float(completed.fields["speed_m_s"])) and math.isnan(float(completed.fields["yaw_rate_rad_s"]))


@pytest.mark.parametrize("phases_ms", [(0.0, 1.0, 2.0), (30.0, 1.0, 0.0), (0.0, 6.0, 8.0), (95.0, 2.0, 7.0),
                                       (9.0, 4.5, 0.5)])
def test_senders_out_of_phase_still_give_one_whole_message_a_cycle(phases_ms: tuple[float, float, float]) -> None:
    """CCVS1 (100 ms), VDC2 and WheelAngles (10 ms) come from three ECUs whose cycles are not in phase."""
    assembler, frames = _assembler(), _vehicle_frames()
    cycles = {"CCVS1": (0.100, 10), "VDC2": (0.010, 100), "WheelAngles": (0.010, 100)}
    offers = sorted((k * cycles[name][0] + phase * 1e-3, name) for name, phase in
                    zip(("CCVS1", "VDC2", "WheelAngles"), phases_ms, strict=True) for k in range(cycles[name][1]))
    messages = [m for time_s, name in offers if (m := assembler.offer(name, frames[name], time_s)) is not None]
    assert len(messages) == 100
    assert all(m.stale == () for m in messages[10:])  # only before every source has come once


def test_a_command_is_never_sent_not_available() -> None:
    with pytest.raises(FrameError, match=r"ValveCommand: voltage_v = nan refused, allowed -10\.\.10"):
        CODEC.encode("ValveCommand", {"voltage_v": math.nan})


def test_a_database_whose_range_does_not_fit_its_bits_is_refused(tmp_path: Any) -> None:
    text = default_dbc_path().read_text().replace('(0.001,0) [-10|10] "V" TRUCK', '(0.001,0) [-40|10] "V" TRUCK')
    (tmp_path / "bad.dbc").write_text(text)
    with pytest.raises(FrameError, match="ValveCommand: signal voltage_v's range end -40 does not fit its 16 bits"):
        CanCodec(tmp_path / "bad.dbc")


def test_worst_case_classic_frame_times_are_the_known_ones() -> None:
    # Davis et al. (2007): 8 data bytes take at most 135 bits (11-bit id) and 160 bits (29-bit id).
    assert CODEC.frame_time_s("VDC2", 1e6, 5e6) == pytest.approx(160e-6)
    # CAN FD, 5 bytes (the voltage and the E2E header): 29 + 13 bits at 1 Mbit/s, then
    # 1 + 4 + 40 + 11 stuff + 4 + 17 CRC + 6 fixed stuff at 5 Mbit/s.
    assert CODEC.message("ValveCommand").is_fd and CODEC.message("ValveCommand").length == 5
    assert CODEC.frame_time_s("ValveCommand", 1e6, 5e6) == pytest.approx(42e-6 + 83 / 5e6)


def test_the_bus_is_less_than_half_loaded_at_1_and_5_mbit_s() -> None:
    load = CODEC.bus_load(1e6, 5e6)
    assert load == pytest.approx(0.461, abs=5e-4)  # the figure the README gives (E2E headers included)


def test_closing_a_bus_whose_peer_does_not_answer_takes_at_most_the_timeout() -> None:
    """python-can-remote's shutdown reads until its server closes; the bridge must still end in time."""
    ours, peer = socket.socketpair()  # a peer that keeps the connection open and never answers

    class SlowPeerBus(can.BusABC):
        def __init__(self) -> None:
            super().__init__(channel="test")
            self.socket = ours
            self.closer_ended = threading.Event()

        def send(self, msg: can.Message, timeout: float | None = None) -> None: ...

        def _recv_internal(self, timeout: float | None) -> tuple[None, bool]:
            return None, False

        def shutdown(self) -> None:
            try:
                self.socket.recv(1)  # python-can-remote reads until the server closes
            except OSError:
                pass
            finally:
                self.closer_ended.set()

    bus = SlowPeerBus()
    start = time.monotonic()
    close_bus(bus, timeout_s=0.3)
    took_s = time.monotonic() - start
    assert 0.3 <= took_s < 1.0
    assert bus._is_shutdown
    assert bus.closer_ended.wait(1.0), "the connection is cut under the waiting read: no thread is left behind"
    assert ours.fileno() == -1
    peer.close()
