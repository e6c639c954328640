"""The recorder node: every topic of the graph into a rosbag2 MCAP bag.

Discovers topics (late joiners too) every ``discovery_period_s``, subscribes
to their serialized messages with a QoS that matches the publishers, and
writes them with :class:`dcsteer_bag.bag.BagWriter`. Log time is the
receipt on the node's clock (with use_sim_time, the simulation's), publish
time the sender's DDS source timestamp. Publication sequence numbers tell
lost messages. On stop it closes the bag and prints a summary.

A process of several nodes sends what only recorders read through its
process tap (:class:`dcsteer_common.composition.ProcessTap`): the
recorder takes each tap it discovers and writes the messages it carries to
their own topics, as if each had come on its own. A tap's topic is not
recorded itself.

A message of a type that carries its own time (a std_msgs/Header, or
/clock) that is byte for byte the one before it on its topic is the same
sample sent again (the lockstep plant repeats step 0 while the graph's
subscriptions match): it is counted as a repeat, not written, so each step
is in the bag once.
"""

from __future__ import annotations

import re
import shutil
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType, ROSClock
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.time import Time
from rosgraph_msgs.msg import Clock as ClockMsg

from dcsteer_bag.bag import BagError, BagWriter, TopicInfo
from dcsteer_bag.message_types import message_class
from dcsteer_bag.msgdef import full_definition
from dcsteer_common.composition import TAP_TYPE_NAME, split_tapped
from dcsteer_common.diagnostics import ERROR, Diagnostics
from dcsteer_common.node_main import make_executor, run, running
from dcsteer_common.parameters import declare
from dcsteer_common.spec import choice, flag, integer, quantity, text

#: After a stop signal: record until nothing has come for DRAIN_QUIET_S, at most DRAIN_MAX_S.
DRAIN_QUIET_S = 0.3
DRAIN_MAX_S = 2.5


@dataclass(frozen=True)
class RecorderParams:
    """Recorder parameters (node ``recorder``)."""

    bag_path: str = text("directory of the bag to create (must not exist)")
    chunk_size_bytes: int = integer(4096, 64 << 20, "bytes", "uncompressed size at which a chunk is closed")
    flush_interval_s: float = quantity(0.05, 60.0, "s", "longest time a message waits before it is on disk")
    compression: str = choice(("zstd", "lz4", "none"), "chunk compression")
    discovery_period_s: float = quantity(0.05, 10.0, "s", "how often new topics are looked for")
    queue_depth: int = integer(10, 100000, "messages", "subscription queue depth per topic")
    publisher_info: bool = flag("read each message's sequence number and source timestamp (loss count, "
                                "publish time); costs ~6x the CPU per message, ~5k messages/s at most here")
    include_regex: str = text("only topics matching this regular expression are recorded")
    exclude_regex: str = text("topics matching this regular expression are not recorded (empty: none)")
    min_free_bytes: int = integer(0, 1 << 50, "bytes", "free space on the bag's file system below which the bag "
                                  "is closed and the recorder stops (a full disk leaves no room for the index)")


@dataclass
class TopicTally:
    """What arrived on one topic, and what its publisher's sequence numbers say was sent."""

    received: int = 0
    repeats: int = 0
    first_sequence: int = 0
    last_sequence: int = 0
    several_publishers: bool = False

    def note(self, sequence: int) -> None:
        """Count one message with its publication sequence number (0: unknown)."""
        self.received += 1
        if not sequence:
            return
        if sequence <= self.last_sequence:
            self.several_publishers = True  # sequences are per publisher and info does not say which
        self.first_sequence = self.first_sequence or sequence
        self.last_sequence = max(self.last_sequence, sequence)

    def sent(self) -> int | None:
        """Messages the publisher sent while we listened (None when that cannot be known)."""
        if not self.first_sequence or self.several_publishers:
            return None
        return self.last_sequence - self.first_sequence + 1


def carries_time(msg_type: Any) -> bool:
    """True for a type whose message says when it is from: a std_msgs/Header first, or rosgraph_msgs/Clock."""
    fields = msg_type.get_fields_and_field_types()
    return fields.get("header") == "std_msgs/Header" or list(fields.items()) == [("clock", "builtin_interfaces/Time")]


def qos_dicts(infos: list[Any]) -> list[dict[str, Any]]:
    """The publishers' QoS as rosbag2 (version 9) writes offered_qos_profiles."""
    def duration(d: Any) -> dict[str, int]:
        ns = d.nanoseconds
        return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}

    return [
        {
            "history": info.qos_profile.history.name.lower(),
            "depth": info.qos_profile.depth,
            "reliability": info.qos_profile.reliability.name.lower(),
            "durability": info.qos_profile.durability.name.lower(),
            "deadline": duration(info.qos_profile.deadline),
            "lifespan": duration(info.qos_profile.lifespan),
            "liveliness": info.qos_profile.liveliness.name.lower(),
            "liveliness_lease_duration": duration(info.qos_profile.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": info.qos_profile.avoid_ros_namespace_conventions,
        }
        for info in infos
    ]


class Recorder(Node):
    """Records every discovered topic of the graph."""

    def __init__(self) -> None:
        super().__init__("recorder")
        self.params = declare(self, RecorderParams)
        self._include = re.compile(self.params.include_regex)
        self._exclude = re.compile(self.params.exclude_regex) if self.params.exclude_regex else None
        self._diagnostics = Diagnostics(self)
        self._tallies: dict[str, TopicTally] = {}
        self._writers: dict[str, Callable[[bytes], None]] = {}
        self._recorded_streams: list[Any] = []
        self._taps: dict[str, Any] = {}
        self.tapped_messages = 0
        self._failed = False
        #: Set when recording has to end (disk space); record() stops as for SIGINT, with exit_code.
        self.stop_requested = threading.Event()
        self.exit_code = 0
        # rclpy's EventsExecutor takes a raw message ~6x cheaper but cannot hand over its info.
        self.executor_kind = "single" if self.params.publisher_info else "events"
        try:
            self.bag: BagWriter | None = BagWriter(
                Path(self.params.bag_path), self.params.chunk_size_bytes, self.params.compression
            )
        except BagError as exc:
            self._fail(str(exc), exiting=True)
            raise SystemExit(3) from None
        self.get_logger().info(f"recording to {self.bag.directory}")
        self._discover()
        # Wall-clock timers: with use_sim_time, sim time stands still until the plant starts, which waits for us.
        wall = RclpyClock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(self.params.discovery_period_s, self._discover, clock=wall)
        self.create_timer(self.params.flush_interval_s, self._flush, clock=wall)

    def _fail(self, message: str, exiting: bool = False) -> None:
        """A bag that cannot be written: say so on stderr and /diagnostics, stop recording.

        When the recorder exits on it, the report waits for the /diagnostics readers to match.
        """
        self._failed = True
        print(f"[recorder] error: {message}", file=sys.stderr, flush=True)
        if exiting:
            self._diagnostics.publish_last_report(ERROR, message)
            return
        self._diagnostics.raise_level(ERROR, message)
        self._diagnostics.publish()

    def _wanted(self, topic: str) -> bool:
        return bool(self._include.search(topic)) and not (self._exclude and self._exclude.search(topic))

    def _discover(self) -> None:
        if self.bag is None or self._failed:
            return
        for topic, types in self.get_topic_names_and_types():
            if types == [TAP_TYPE_NAME] and topic not in self._taps:
                self._listen_to_tap(topic)
                continue
            if topic in self._tallies or topic in self._taps or not self._wanted(topic) or len(types) != 1:
                continue
            publishers = [p for p in self.get_publishers_info_by_topic(topic) if p.node_name != self.get_name()]
            if not publishers:
                continue
            type_name = types[0]
            try:
                msg_type = message_class(type_name)
                definition = full_definition(type_name)
            except ValueError as exc:
                self._diagnostics.count(f"unrecordable {topic}", message=str(exc))
                continue
            reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
            latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=self.params.queue_depth,
                reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
            )
            self.bag.add_topic(TopicInfo(topic, type_name, definition, qos_dicts(publishers),
                                         str(publishers[0].topic_type_hash)))
            self._tallies[topic] = TopicTally()
            writer = self._writer_for(topic, carries_time(msg_type))
            self._writers[topic] = writer
            self._recorded_streams.append(self.create_subscription(msg_type, topic, writer, qos, raw=True))

    def _listen_to_tap(self, topic: str) -> None:
        """Take a process's process tap: its messages are written to their topics."""
        from dcsteer_msgs.msg import SerializedMessages

        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self.params.queue_depth,
                         reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
        self._taps[topic] = self.create_subscription(SerializedMessages, topic, self._write_tapped, qos)

    def _write_tapped(self, msg: Any) -> None:
        """Each message a tap carries, to its topic (a topic recorded here only: taps serve every recorder)."""
        try:
            messages = split_tapped(msg)
        except ValueError as exc:
            self._diagnostics.count("malformed process tap message", message=str(exc))
            return
        for topic, data in messages:
            if topic == "/clock":
                self._follow_tapped_clock(data)
            writer = self._writers.get(topic)
            if writer is not None:
                writer(data)
                self.tapped_messages += 1

    def _follow_tapped_clock(self, data: bytes) -> None:
        """With use_sim_time, a /clock that comes through a tap sets the node's clock, as the same message from
        DDS sets it through the node's time source (the plant's /clock goes to the tap when only tap readers
        read it): the log times are the simulation's, whichever way the messages came."""
        clock = self.get_clock()
        if not isinstance(clock, ROSClock) or not clock.ros_time_is_active:
            return
        try:
            now = deserialize_message(data, ClockMsg).clock
        except Exception as exc:  # a malformed carried message: counted, the clock keeps its time
            self._diagnostics.count("malformed process tap message", message=f"/clock: {exc}")
            return
        clock.set_ros_time_override(Time.from_msg(now))

    def _writer_for(self, topic: str, timed: bool) -> Callable[..., None]:
        tally = self._tallies[topic]
        last = [b""]  # the topic's previous message, to tell a repeat (timed types only)
        # The clock's C handle: Clock.now() would build a Python Time object for every message.
        clock = self.get_clock().handle

        def write(data: bytes, info: dict[str, Any] | None = None) -> None:
            if self.bag is None or self._failed:
                return
            if timed:
                if data == last[0]:
                    tally.repeats += 1
                    return
                last[0] = data
            log_time = clock.get_now().nanoseconds
            sequence = (info.get("publication_sequence_number") or 0) if info else 0
            publish_time = (info.get("source_timestamp") or log_time) if info else log_time
            try:
                self.bag.write(topic, data, log_time, publish_time, sequence)
            except BagError as exc:
                self._fail(str(exc))
                return
            tally.note(sequence)

        def write_without_info(data: bytes) -> None:
            write(data)  # rclpy passes the info to a callback that takes two parameters

        return write if self.params.publisher_info else write_without_info

    def _check_free_space(self) -> None:
        """Below ``min_free_bytes`` free: close the bag while there is room for its index, and stop.

        Checked at every flush, the first one ``flush_interval_s`` after the start.
        """
        if self.bag is None or self._failed:
            return
        try:
            free = shutil.disk_usage(self.bag.directory).free
        except OSError as exc:
            self._fail(f"cannot read the free space of {self.bag.directory}: {exc.strerror}")
            return
        if free >= self.params.min_free_bytes:
            return
        directory = self.bag.directory
        self.close_bag()
        self._fail(f"only {free} bytes free on the file system of {directory}, below min_free_bytes = "
                   f"{self.params.min_free_bytes}: bag closed, recording stopped", exiting=True)
        self.exit_code = 3
        self.stop_requested.set()

    def _flush(self) -> None:
        self._check_free_space()
        if self.bag is None or self._failed:
            return
        try:
            self.bag.flush()
        except BagError as exc:
            self._fail(str(exc))
            return
        self._diagnostics.set_value("messages", self.bag.message_count)
        self._diagnostics.set_value("topics", len(self.bag.topics))
        self._diagnostics.set_value("messages through process taps", self.tapped_messages)

    def summary(self) -> str:
        """Per topic: received; with publisher_info also sent (from sequence numbers) and lost."""
        if not self.params.publisher_info:
            lines = [f"{'topic':40s} {'received':>9s} {'repeats':>8s}   (sent and lost need publisher_info: true)"]
            lines += [f"{topic:40s} {tally.received:9d} {tally.repeats:8d}"
                      for topic, tally in sorted(self._tallies.items())]
            return "\n".join(lines)
        lines = [f"{'topic':40s} {'received':>9s} {'repeats':>8s} {'sent':>9s} {'lost':>6s}"]
        for topic, tally in sorted(self._tallies.items()):
            sent = tally.sent()
            lost = "?" if sent is None else str(max(0, sent - tally.received - tally.repeats))
            lines.append(f"{topic:40s} {tally.received:9d} {tally.repeats:8d} {sent if sent is not None else '?':>9} "
                         f"{lost:>6s}")
        return "\n".join(lines)

    def close_bag(self) -> None:
        """Finish the bag (summary, index, metadata.yaml) and print what it holds."""
        if self.bag is None:
            return
        try:
            self.bag.close()
        except BagError as exc:
            print(f"[recorder] error: {exc}", file=sys.stderr, flush=True)
        taps = f" ({self.tapped_messages} through process taps)" if self._taps else ""
        print(f"[recorder] bag {self.bag.directory}: {self.bag.message_count} messages{taps}\n{self.summary()}",
              flush=True)
        self.bag = None

    def destroy_node(self) -> None:
        """Close the bag before the node goes."""
        self.close_bag()
        super().destroy_node()


def record(node: Recorder) -> None:
    """Record until SIGINT or SIGTERM, then take in what is still on its way before closing.

    Stopping the moment the signal comes would drop what the publishers
    sent just before (the recorder runs a little behind them under load).
    """
    executor = make_executor(node, node.executor_kind)
    while running(node) and not node.stop_requested.is_set():
        executor.spin_once(timeout_sec=0.1)
    if node.stop_requested.is_set():
        raise SystemExit(node.exit_code)
    give_up = time.monotonic() + DRAIN_MAX_S
    quiet_since, seen = time.monotonic(), -1
    while time.monotonic() - quiet_since < DRAIN_QUIET_S and time.monotonic() < give_up:
        executor.spin_once(timeout_sec=0.02)
        count = node.bag.message_count if node.bag is not None else 0
        if count != seen:
            quiet_since, seen = time.monotonic(), count
    # Closed here, before the node waits for acknowledgements and goes: inside the launcher's grace.
    node.close_bag()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``recorder``."""
    return run(Recorder, args, body=record)
