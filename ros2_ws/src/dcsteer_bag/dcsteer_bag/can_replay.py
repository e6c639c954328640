"""``scripts/dcsteer replay-can LOG``: a CAN log decoded as the CAN bridge hears it, into a bag.

The log (candump ``.log``, Vector ``.asc`` or ``.blf``: python-can's
readers) is read in its order and each frame goes through the bridge's own
receive core (:class:`dcsteer_plant.can_receive.CanReceiver`) at the log's
timestamps, so freshness, cycle assembly and the E2E checks judge it as the
bridge did on the bus. Both directions are decoded: the truck's frames into
/actuator/state, /pump/state, /handwheel/state, /vehicle/state and
/rear_axle/state, the steering computer's into the command topics. A message
is stamped as the bridge stamps it (the simulation step of a lockstep run's
log, else the frame's receipt) and logged at its frame's log time. Every
frame refused is counted by its reason.

No ROS graph is started: the messages are serialized and written here.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

from dcsteer_bag.bag import BagError, BagWriter, TopicInfo
from dcsteer_bag.msgdef import full_definition
from dcsteer_bag.recorder import qos_dicts
from dcsteer_common.cdr import CdrSerializer
from dcsteer_common.graph import lockstep_timing
from dcsteer_common.qos import QOS_OF_ROLE
from dcsteer_common.step_inputs import to_time_msg
from dcsteer_common.streams import STREAMS
from dcsteer_plant.can_bus import parse_accepted_sources, read_can_log, to_frame
from dcsteer_plant.can_codec import STEERING_TO_TRUCK, TRUCK_TO_STEERING, CanCodec, FrameError, default_dbc_path
from dcsteer_plant.can_receive import ACCEPTED, CanReceiver


@dataclass(frozen=True)
class CanReplay:
    """What a replay did: frames read, messages written by topic, and each refusal or note by its reason."""

    frames: int
    messages: dict[str, int]
    refused: dict[str, int]
    notes: dict[str, int]


def replay_can_log(log: Path, bag: Path, dbc_file: str = "", accepted_sources: str = "") -> CanReplay:
    """Decode ``log`` into the new bag ``bag``; ValueError for a log, database or bag that cannot be used."""
    try:
        codec = CanCodec(dbc_file or default_dbc_path(), parse_accepted_sources(accepted_sources))
    except FrameError as exc:
        raise ValueError(str(exc)) from None
    groups = (*TRUCK_TO_STEERING, *STEERING_TO_TRUCK)
    receiver = CanReceiver(codec, lockstep_timing().step_ns, groups)
    frames = read_can_log(log)
    first = next(frames, None)  # a path that is no log is refused before the bag is made
    try:
        writer = BagWriter(bag)
    except BagError as exc:
        raise ValueError(str(exc)) from None
    for group in groups:
        stream = STREAMS[group.topic]
        writer.add_topic(TopicInfo(f"/{group.topic}", _type_name(stream.msg_type), full_definition(
            _type_name(stream.msg_type)), qos_dicts([SimpleNamespace(qos_profile=QOS_OF_ROLE[stream.role])])))
    serializer = CdrSerializer()  # the bytes a DDS write carries (padding zeroed), as the recorder gets them
    count, refused, notes = 0, Counter[str](), Counter[str]()
    try:
        for message in itertools.chain([first] if first is not None else [], frames):
            count += 1
            log_time_ns = round(float(message.timestamp) * 1e9)
            received = receiver.receive(to_frame(message), float(message.timestamp))
            notes.update(received.notes)
            if received.outcome != ACCEPTED:
                refused[received.outcome] += 1
                continue
            if received.topic is None:
                continue
            out = STREAMS[received.topic].msg_type(**received.fields)
            out.header.stamp = to_time_msg(received.stamp_ns if received.stamp_ns is not None else log_time_ns)
            writer.write(f"/{received.topic}", serializer.serialize(out), log_time_ns, log_time_ns)
    except Exception as exc:  # python-can's readers raise their own kinds for a damaged file
        raise ValueError(f"{log}: unreadable after frame {count} ({type(exc).__name__}: {exc}); the bag keeps "
                         f"what came before") from None
    finally:
        writer.close()
    return CanReplay(count, {name: t.message_count for name, t in writer.topics.items()}, dict(refused),
                     dict(notes))


def _type_name(msg_type: type) -> str:
    """``dcsteer_msgs/msg/ActuatorState`` for the class of that message."""
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


def output_dir(log: Path, out: str | None) -> Path:
    """Where a replay of ``log`` writes its bag and report: ``out``, or next to the log, its name plus -replay."""
    return Path(out).resolve() if out else log.parent / f"{log.stem}-replay"


def main(args: argparse.Namespace) -> int:
    """``replay-can LOG [--out DIR] [--dbc FILE] [--accepted-sources ...]``: decode, write the bag and its
    report, print what was decoded and refused."""
    from dcsteer_bag.report import write_report

    log = Path(args.log).resolve()
    out = output_dir(log, args.out)
    try:
        replay = replay_can_log(log, out / "bag", args.dbc, args.accepted_sources)
    except ValueError as exc:
        print(f"dcsteer replay-can: refused: {exc}", file=sys.stderr)
        return 2
    print(f"dcsteer replay-can: {replay.frames} frames of {log}")
    for topic, messages in replay.messages.items():
        print(f"  {topic:32s} {messages:9d} messages")
    for reason, frames in sorted({**replay.refused, **replay.notes}.items()):
        print(f"  {reason:60s} {frames:9d} frames")
    print(write_report(out / "bag", out / "report"))
    print(f"dcsteer replay-can: bag {out / 'bag'}\ndcsteer replay-can: report {out / 'report'}")
    return 0
