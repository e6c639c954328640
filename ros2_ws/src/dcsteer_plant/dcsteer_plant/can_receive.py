"""The CAN bridge's receive path as a core: one frame in, one outcome out, at most one topic message.

Every frame gets exactly one outcome: ``accepted`` (decoded, and part of a
topic's message), or the reason it was refused, which is also the key the
bridge counts it under in /diagnostics. A topic's message is stamped with
the simulation step its frames name (the truck's ``SimulationStep`` before
its sensor frames, the bridge's ``SimulationCommandStep`` before each
command: lockstep only), else with the frame's receipt. The CAN bridge node,
``replay-can`` and the fuzz tests all use it, so a log replays exactly as the
bridge would have heard it.

This module does not import rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from dcsteer_plant.can_codec import (
    SIMULATION_COMMAND_STEP,
    SIMULATION_STEP,
    STEERING_TO_TRUCK,
    TRUCK_TO_STEERING,
    CanCodec,
    E2eError,
    Frame,
    FrameError,
    FrameGroup,
    GroupAssembler,
    SourceNotAcceptedError,
    Value,
)

#: The outcome of a frame that was decoded and is part of a topic's message.
ACCEPTED = "accepted"
#: The outcome of a frame the codec refused (length, format, range, unknown id), whatever the detail.
MALFORMED = "malformed CAN frame"
#: The start of the other refusals' outcomes (each goes on to name the frame): E2E protection, a J1939 source
#: address that is not accepted, a frame of the other direction.
E2E_REFUSED = "E2E "
SOURCE_NOT_ACCEPTED = "source address not accepted"
NOT_READ_HERE = "frame not read here"
#: Every refusal, by the start of its outcome.
REFUSALS = (MALFORMED, E2E_REFUSED, SOURCE_NOT_ACCEPTED, NOT_READ_HERE)
#: Each simulation step frame and the direction whose messages it stamps.
STEP_FRAMES = {SIMULATION_STEP: TRUCK_TO_STEERING, SIMULATION_COMMAND_STEP: STEERING_TO_TRUCK}


@dataclass(frozen=True)
class Received:
    """What one frame did.

    Attributes
    ----------
    outcome : str
        ``ACCEPTED``, or the reason the frame was refused (the key it is counted under).
    detail : str
        The refusal in words (the frame, the value and what was allowed); empty when accepted.
    notes : tuple of str
        What an accepted frame brought besides (counted too): a J1939 special value, an E2E timeout
        before it, a source of the completed message past its freshness limit.
    topic : str or None
        The topic whose message the frame completed, relative, as the contract names it.
    fields : dict
        That message's fields (no header).
    stamp_ns : int or None
        Its stamp, the simulation step's, ns; None: stamp it with its receipt.
    """

    outcome: str
    detail: str = ""
    notes: tuple[str, ...] = ()
    topic: str | None = None
    fields: dict[str, Value] = field(default_factory=dict)
    stamp_ns: int | None = None


class CanReceiver:
    """Frames to topic messages for ``groups`` (the bridge: the truck's), counting nothing itself.

    Parameters
    ----------
    codec : CanCodec
    step_ns : int
        The simulation step, ns, by which a ``SimulationStep`` frame's step number becomes a stamp.
    groups : tuple of FrameGroup
        The topics to put together: ``TRUCK_TO_STEERING`` for the bridge, both directions for a log.
    needs_step : bool
        Lockstep: a group's frame before the first step frame of its direction is refused (the
        bridge would not know which step to stamp it with).
    """

    def __init__(self, codec: CanCodec, step_ns: int, groups: tuple[FrameGroup, ...] = TRUCK_TO_STEERING,
                 needs_step: bool = False) -> None:
        self.codec = codec
        self._step_ns = step_ns
        self._needs_step = needs_step
        frames = [name for g in groups for name in g.frames]
        self.assembler = GroupAssembler(groups, {n: codec.cycle_time_s(n) for n in frames},
                                        {n: codec.stale_fields(n) for n in frames})
        step_of_direction = {g.frames[0]: step for step, direction in STEP_FRAMES.items() for g in direction}
        #: Each frame of ``groups`` and the step frame that stamps it.
        self._step_frame = {name: step_of_direction[g.frames[0]] for g in groups for name in g.frames}
        self._steps: dict[str, int] = {}  # the last step named by each step frame, ns

    def reset(self) -> None:
        """The bus was lost: no cycle before it completes one after it, and no E2E counter jump is counted."""
        self.assembler.reset()
        self.codec.reset_e2e()

    def receive(self, frame: Frame, receipt_s: float) -> Received:
        """The outcome of ``frame``, received at ``receipt_s`` (the bus's clock, s); never raises for what a
        frame holds."""
        try:
            step_frame = None
            # A frame is told apart from its neighbours on one clock: the step in lockstep, else the receipt.
            if self._steps:
                name = self.codec.frame_name(frame)
                step_frame = self._step_frame.get(name) if name is not None else None
            time_s = self._steps[step_frame] * 1e-9 if step_frame in self._steps else receipt_s
            decoded = self.codec.decode(frame, time_s)
        except E2eError as exc:
            return Received(f"{E2E_REFUSED}{exc.reason} ({exc.frame_name})", str(exc))
        except SourceNotAcceptedError as exc:
            return Received(f"{SOURCE_NOT_ACCEPTED} ({exc.frame_name} from 0x{exc.source_address:02x})", str(exc))
        except FrameError as exc:
            return Received(MALFORMED, f"malformed CAN frame: {exc}")
        notes = [f"J1939 {reason} ({decoded.name} {signal})" for signal, reason in decoded.unavailable.items()]
        if decoded.e2e_timeout:
            notes.append(f"E2E timeout ({decoded.name})")
        if decoded.name in STEP_FRAMES:
            self._steps[decoded.name] = int(decoded.signals["step"]) * self._step_ns
            return Received(ACCEPTED, notes=tuple(notes))
        if not self.assembler.carries(decoded.name):
            return Received(f"{NOT_READ_HERE} ({decoded.name})", f"frame {decoded.name} is not read here")
        step_frame = self._step_frame[decoded.name]
        if self._needs_step and step_frame not in self._steps:
            return Received(MALFORMED, f"malformed CAN frame: {decoded.name} before the first {step_frame} frame")
        completed = self.assembler.offer(decoded.name, decoded.signals, time_s)
        if completed is None:
            return Received(ACCEPTED, notes=tuple(notes))
        notes += [f"stale {frame_name} in /{completed.group.topic}" for frame_name in completed.stale]
        return Received(ACCEPTED, notes=tuple(notes), topic=completed.group.topic, fields=completed.fields,
                        stamp_ns=self._steps.get(step_frame))
