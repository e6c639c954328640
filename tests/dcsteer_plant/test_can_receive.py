"""The CAN bridge's receive core: one outcome per frame, whatever the frame, and stamps as the bridge gives them."""

from __future__ import annotations

import math
import random
from collections import Counter
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dcsteer_common.streams import STREAMS
from dcsteer_plant.can_codec import (
    FD_LENGTHS,
    SIMULATION_COMMAND_STEP,
    SIMULATION_STEP,
    STEERING_TO_TRUCK,
    TRUCK_TO_STEERING,
    CanCodec,
    Frame,
    default_dbc_path,
)
from dcsteer_plant.can_receive import ACCEPTED, MALFORMED, REFUSALS, CanReceiver

STEP_NS = 1_000_000
#: The families of reasons a frame may be refused for; anything else is a reason nobody counts by name.
FRAMES_A_RUN = 1000
RUNS = 100  # 100,000 frames in all


def _codec() -> CanCodec:
    return CanCodec(default_dbc_path())


def _plain_values(codec: CanCodec, name: str) -> dict[str, Any]:
    return {s.name: False if s.length == 1 else max(0.0, float(s.minimum)) for s in codec.data_signals(name)}


class _FrameMaker:
    """Frames from one seed: random bytes on any id (the graph's own among them), or one of the database's frames
    encoded in its sequence, then sent as it is, with a byte changed, again (a repeated counter) or after frames
    the receiver never sees (a counter jump)."""

    KINDS = ("random", "valid", "valid", "valid", "corrupt", "again", "skip")

    def __init__(self, codec: CanCodec, seed: int) -> None:
        self.codec = codec
        self.rng = random.Random(seed)
        self.ids = [m.frame_id for m in codec.database.messages]
        self.names = [m.name for m in codec.database.messages]
        self.last: dict[str, Frame] = {}

    def __call__(self) -> Frame:
        rng = self.rng
        kind = rng.choice(self.KINDS)
        if kind == "random":
            flavour = rng.choice(("data", "data", "data", "error", "remote"))
            return Frame(rng.choice(self.ids) if rng.random() < 0.5 else rng.randrange(2**29), rng.random() < 0.5,
                         rng.random() < 0.5, rng.randbytes(rng.choice(FD_LENGTHS)),
                         is_error=flavour == "error", is_remote=flavour == "remote")
        name = rng.choice(self.names)
        if kind == "again" and name in self.last:
            return self.last[name]
        for _ in range(3 if kind == "skip" else 1):
            frame = self.codec.encode(name, _plain_values(self.codec, name))
        if kind == "corrupt":
            data = bytearray(frame.data)
            data[rng.randrange(len(data))] ^= rng.randrange(1, 256)
            frame = Frame(frame.arbitration_id, frame.is_extended, frame.is_fd, bytes(data))
        self.last[name] = frame
        return frame


@settings(max_examples=RUNS, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), both_directions=st.booleans(), needs_step=st.booleans())
def test_any_frame_gets_exactly_one_outcome_and_never_raises(seed: int, both_directions: bool,
                                                            needs_step: bool) -> None:
    """1,000 frames a run, 100 runs: each is accepted or refused by a reason of a known family, and a completed
    message can be made from its fields."""
    codec = _codec()
    groups = (*TRUCK_TO_STEERING, *STEERING_TO_TRUCK) if both_directions else TRUCK_TO_STEERING
    receiver = CanReceiver(codec, STEP_NS, groups, needs_step=needs_step)
    make = _FrameMaker(codec, seed)
    outcomes: Counter[str] = Counter()
    for index in range(FRAMES_A_RUN):
        frame = make()
        received = receiver.receive(frame, index * 1e-3)
        outcomes[received.outcome] += 1
        assert received.outcome == ACCEPTED or received.outcome.startswith(REFUSALS), (frame, received)
        assert received.outcome == ACCEPTED or received.detail, (frame, received)  # a refusal says why
        if received.topic is not None:
            STREAMS[received.topic].msg_type(**received.fields)  # as the node makes it
    assert sum(outcomes.values()) == FRAMES_A_RUN
    assert outcomes[ACCEPTED] > 0 and len(outcomes) > 3, outcomes  # the mix reaches both sides


def test_messages_are_stamped_with_the_step_of_their_direction_and_else_with_their_receipt() -> None:
    codec = _codec()
    receiver = CanReceiver(codec, STEP_NS, (*TRUCK_TO_STEERING, *STEERING_TO_TRUCK))
    actuator = _plain_values(codec, "ActuatorState")
    valve = _plain_values(codec, "ValveCommand")
    assert receiver.receive(codec.encode("ActuatorState", actuator), 5.0).stamp_ns is None  # no step yet
    assert receiver.receive(codec.encode(SIMULATION_STEP, {"step": 42.0}), 5.1).outcome == ACCEPTED
    assert receiver.receive(codec.encode("ActuatorState", actuator), 5.2).stamp_ns == 42 * STEP_NS
    assert receiver.receive(codec.encode("ValveCommand", valve), 5.3).stamp_ns is None  # its own step frame
    receiver.receive(codec.encode(SIMULATION_COMMAND_STEP, {"step": 41.0}), 5.4)
    got = receiver.receive(codec.encode("ValveCommand", valve), 5.5)
    assert (got.topic, got.stamp_ns) == ("pump/valve_command", 41 * STEP_NS)


def test_the_bridge_refuses_a_sensor_frame_before_the_first_step_in_lockstep_and_a_command_frame_always() -> None:
    codec = _codec()
    receiver = CanReceiver(codec, STEP_NS, TRUCK_TO_STEERING, needs_step=True)
    early = receiver.receive(codec.encode("ActuatorState", _plain_values(codec, "ActuatorState")), 0.0)
    assert early.outcome == MALFORMED and "before the first SimulationStep" in early.detail
    command = receiver.receive(codec.encode("ValveCommand", _plain_values(codec, "ValveCommand")), 0.0)
    assert command.outcome == "frame not read here (ValveCommand)"


def test_speed_from_another_source_at_100_ms_and_vdc2_at_10_ms_give_vehicle_state_at_100_hz_without_a_drop() -> None:
    """CCVS1 from the engine at source address 0x17 (not the database's) every 100 ms, VDC2 and WheelAngles every
    10 ms, not in phase: one /vehicle/state each 10 ms cycle for a second, with the newest speed."""
    codec = _codec()
    receiver = CanReceiver(codec, STEP_NS)
    database_id = codec.message("CCVS1").frame_id
    messages, newest_speed = [], math.nan
    for cycle in range(100):
        t = cycle * 0.010
        receiver.receive(codec.encode("VDC2", {"yaw_rate_rad_s": 0.01, "lateral_accel_m_s2": 0.1}), t + 0.001)
        got = receiver.receive(codec.encode("WheelAngles", {"front_wheel_angle_rad": 0.0,
                                                            "rear_wheel_angle_rad": 0.0}), t + 0.002)
        assert got.topic == "vehicle/state", got
        messages.append((newest_speed, got))
        if cycle % 10 == 0:  # after this cycle's message: the next nine use it again
            newest_speed = 10.0 + cycle * 0.01
            own = codec.encode("CCVS1", {"speed_m_s": newest_speed})
            other_source = Frame((database_id & ~0xFF) | 0x17, True, False, own.data)
            assert receiver.receive(other_source, t + 0.003).outcome == ACCEPTED
    assert len(messages) == 100  # every cycle, none dropped for the slow speed
    assert messages[0][1].notes == ("stale CCVS1 in /vehicle/state",)  # no speed yet: NaN, named
    for speed, message in messages[1:]:
        assert not message.notes and message.fields["speed_m_s"] == pytest.approx(speed, abs=0.002), message
