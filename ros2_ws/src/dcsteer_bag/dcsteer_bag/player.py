"""The player node: publishes a bag's messages with their original timing.

Rate factor, topic selection, loop and start offset as parameters; /clock
from the bag's log time so that nodes with use_sim_time follow the bag
(unless the bag has its own /clock, which is then played as recorded).
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from dcsteer_bag.bag import BagError, read_messages
from dcsteer_bag.message_types import message_class
from dcsteer_common.diagnostics import Diagnostics
from dcsteer_common.node_main import run, running, wait_unless_stopped
from dcsteer_common.parameters import declare
from dcsteer_common.qos import CLOCK_QOS
from dcsteer_common.spec import flag, quantity, text
from dcsteer_common.step_inputs import to_time_msg


@dataclass(frozen=True)
class PlayerParams:
    """Player parameters (node ``player``)."""

    bag_path: str = text("bag directory or .mcap file to play")
    rate: float = quantity(0.01, 1000.0, "1", "playback speed relative to the recording")
    include_regex: str = text("only topics matching this regular expression are played")
    exclude_regex: str = text("topics matching this regular expression are not played (empty: none)")
    loop: bool = flag("start again at the end")
    start_offset_s: float = quantity(0.0, 1e6, "s", "skip this much of the bag's beginning")
    publish_clock: bool = flag("publish /clock from the bag's log time")
    clock_period_s: float = quantity(0.0001, 1.0, "s", "bag time between two /clock messages")
    start_delay_s: float = quantity(0.0, 60.0, "s", "wall time given to discovery before the first message")
    await_readers: str = text("topics (comma-separated) that must each have a reader before the first message; "
                              "empty: none awaited")
    await_readers_timeout_s: float = quantity(0.0, 3600.0, "s", "how long the awaited readers may take to match")


def qos_from_metadata(offered: str) -> QoSProfile:
    """The QoS to publish a topic with, from its recorded offered_qos_profiles."""
    profiles = yaml.safe_load(offered) if offered else None
    first = profiles[0] if isinstance(profiles, list) and profiles else {}
    reliable = first.get("reliability", "reliable") != "best_effort"
    latched = first.get("durability", "volatile") == "transient_local"
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=max(1, int(first.get("depth", 10) or 10)),
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


class Player(Node):
    """Plays a bag; ``play()`` runs until the end (or forever with loop)."""

    def __init__(self) -> None:
        super().__init__("player")
        self.params = declare(self, PlayerParams)
        self._diagnostics = Diagnostics(self)
        include = re.compile(self.params.include_regex)
        exclude = re.compile(self.params.exclude_regex) if self.params.exclude_regex else None
        try:
            records = list(read_messages(Path(self.params.bag_path)))
        except (BagError, OSError) as exc:
            raise SystemExit(f"[player] cannot read bag {self.params.bag_path}: {exc}") from None
        self._topic_publishers: dict[str, Any] = {}
        self.messages: list[tuple[int, str, bytes]] = []
        for schema, channel, message in records:
            if not include.search(channel.topic) or (exclude and exclude.search(channel.topic)):
                continue
            if channel.topic not in self._topic_publishers:
                try:
                    msg_type = message_class(schema.name if schema else "")
                except ValueError as exc:
                    self._diagnostics.count(f"unplayable {channel.topic}", message=str(exc))
                    continue
                qos = qos_from_metadata(channel.metadata.get("offered_qos_profiles", ""))
                self._topic_publishers[channel.topic] = self.create_publisher(msg_type, channel.topic, qos)
            self.messages.append((message.log_time, channel.topic, message.data))
        self._clock_publisher = None
        if self.params.publish_clock and "/clock" not in self._topic_publishers:
            self._clock_publisher = self.create_publisher(Clock, "/clock", CLOCK_QOS)

    def play(self) -> int:
        """Publish every selected message at its time; return how many were published."""
        if not self.messages:
            return 0
        if wait_unless_stopped(self.params.start_delay_s) or not self._readers_matched():
            return 0
        first = self.messages[0][0] + int(self.params.start_offset_s * 1e9)
        clock_period_ns = int(self.params.clock_period_s * 1e9)
        published = 0
        while running(self):
            wall_start = time.monotonic()
            last_clock = -clock_period_ns
            for log_time, topic, data in self.messages:
                if log_time < first:
                    continue
                due = wall_start + (log_time - first) / 1e9 / self.params.rate
                while (delay := due - time.monotonic()) > 0 and running(self):
                    wait_unless_stopped(min(delay, 0.05))
                if self._clock_publisher is not None and log_time - last_clock >= clock_period_ns:
                    self._clock_publisher.publish(Clock(clock=to_time_msg(log_time)))
                    last_clock = log_time
                self._topic_publishers[topic].publish(data)
                published += 1
                if not running(self):
                    break
            if not self.params.loop:
                break
        self.get_logger().info(f"played {published} messages")
        return published


    def _readers_matched(self) -> bool:
        """Wait until every topic of ``await_readers`` has a reader; False when stopped or timed out (said)."""
        awaited = [t.strip() for t in self.params.await_readers.split(",") if t.strip()]
        unknown = [t for t in awaited if t not in self._topic_publishers]
        if unknown:
            raise SystemExit(f"[player] await_readers names {', '.join(unknown)}, which the bag does not play; "
                             f"it plays {', '.join(sorted(self._topic_publishers))}")
        deadline = time.monotonic() + self.params.await_readers_timeout_s
        while running(self):
            lonely = [t for t in awaited if self._topic_publishers[t].get_subscription_count() == 0]
            if not lonely:
                return True
            if time.monotonic() > deadline:
                self.get_logger().error(f"no reader of {', '.join(lonely)} within "
                                        f"{self.params.await_readers_timeout_s:g} s: nothing played")
                return False
            wait_unless_stopped(0.05)
        return False


def main(args: list[str] | None = None) -> int:
    """Entry point of ``player``: plays the bag, then ends."""
    return run(Player, args, body=lambda node: node.play())
