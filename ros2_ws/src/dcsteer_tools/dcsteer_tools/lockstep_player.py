"""The lockstep player: a bag's recorded inputs, step by step, to fresh controller nodes.

For each step of the bag (the header stamps of the fed topics) it publishes
/clock and every fed message of that step, then waits until each awaited
output topic has answered with that step's stamp, as the plant does in a
lockstep simulation; a topic is awaited at the steps the bag recorded it at
(the fail-safe supervisor answers every vehicle step, its status on change).
The controllers therefore see exactly the inputs they saw when the bag was
recorded, and the same controller version gives the same outputs, bit for
bit.
"""

from __future__ import annotations

import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from dcsteer_common.diagnostics import WARN, Diagnostics
from dcsteer_common.node_main import make_executor, run, running
from dcsteer_common.parameters import declare
from dcsteer_common.qos import CLOCK_QOS, COMMAND_QOS, SENSOR_QOS
from dcsteer_common.spec import ParameterError, quantity, text
from dcsteer_common.step_inputs import to_time_msg
from dcsteer_tools.bag import header_stamp_ns, read_messages
from dcsteer_tools.message_types import message_class

#: Wall time between resends of the first step while its answer has not come (as the plant's).
STARTUP_RESEND_S = 0.2

@dataclass(frozen=True)
class LockstepPlayerParams:
    """Parameters of ``lockstep_player``."""

    bag_path: str = text("bag whose recorded inputs are fed")
    feed_topics: str = text("topics fed from the bag, comma separated")
    await_topics: str = text("topics whose answer of each step is awaited, comma separated")
    answer_timeout_s: float = quantity(0.001, 60.0, "s", "wall time an answer may take before the step is given up")
    startup_timeout_s: float = quantity(0.1, 600.0, "s", "wall time the controllers have to subscribe")


class LockstepPlayer(Node):
    """Feeds a bag's steps and waits for the answers."""

    def __init__(self) -> None:
        super().__init__("lockstep_player")
        self.params = declare(self, LockstepPlayerParams)
        self.diagnostics = Diagnostics(self)
        feeds = [t.strip() for t in self.params.feed_topics.split(",") if t.strip()]
        awaited = [t.strip() for t in self.params.await_topics.split(",") if t.strip()]
        self.steps: dict[int, list[tuple[str, bytes]]] = defaultdict(list)
        publishers: dict[str, Any] = {}
        types: dict[str, str] = {}
        seen: set[tuple[str, int]] = set()
        self.expected: dict[str, set[int]] = {t: set() for t in awaited}
        for schema, channel, message in read_messages(Path(self.params.bag_path)):
            types.setdefault(channel.topic, schema.name if schema else "")
            if channel.topic in self.expected:
                self.expected[channel.topic].add(header_stamp_ns(message.data))
            if channel.topic not in feeds:
                continue
            if channel.topic not in publishers:
                publishers[channel.topic] = self.create_publisher(message_class(types[channel.topic]),
                                                                  channel.topic, SENSOR_QOS)
            stamp = header_stamp_ns(message.data)
            if (channel.topic, stamp) not in seen:  # a resent step is fed once
                seen.add((channel.topic, stamp))
                self.steps[stamp].append((channel.topic, message.data))
        self.publishers_by_topic = publishers
        self.answers: dict[str, set[int]] = {t: set() for t in awaited}
        missing = [t for t in awaited if t not in types]
        if missing:
            raise ParameterError(f"parameter 'await_topics': {', '.join(missing)} not in the bag")
        for topic in awaited:
            self.create_subscription(message_class(types[topic]), topic, self._answered(topic), COMMAND_QOS, raw=True)
        self.clock_pub = self.create_publisher(Clock, "/clock", CLOCK_QOS)

    def _graph_connected(self) -> bool:
        """Every fed topic read by a controller and the recorder; every answer written and recorded."""
        fed = all(p.get_subscription_count() >= 2 for p in self.publishers_by_topic.values())
        answering = all(self.count_publishers(t) >= 1 and self.count_subscribers(t) >= 2 for t in self.answers)
        return fed and answering

    def _answered(self, topic: str) -> Any:
        def receive(data: bytes) -> None:
            self.answers[topic].add(header_stamp_ns(data))

        return receive

    def _feed(self, stamp: int) -> None:
        """/clock and the recorded inputs of the step stamped ``stamp``."""
        self.clock_pub.publish(Clock(clock=to_time_msg(stamp)))
        for topic, data in self.steps[stamp]:
            self.publishers_by_topic[topic].publish(data)

    def play(self) -> int:
        """Feed every step; return the number of steps answered in full."""
        executor = make_executor(self, "single")
        deadline = time.monotonic() + self.params.startup_timeout_s
        while time.monotonic() < deadline and not self._graph_connected() and running(self):
            executor.spin_once(timeout_sec=0.05)
        settled = time.monotonic() + 0.3  # the last matches complete
        while time.monotonic() < settled and running(self):
            executor.spin_once(timeout_sec=0.01)
        answered = 0
        stamps = sorted(self.steps)
        for stamp in stamps:
            if not running(self):
                break
            self._feed(stamp)
            started = time.monotonic()
            # The first step is said again until answered, as the plant does: a subscription may still match.
            first = stamp == stamps[0]
            timeout = started + (self.params.startup_timeout_s if first else self.params.answer_timeout_s)
            next_resend = started + STARTUP_RESEND_S
            while not all(stamp in got for t, got in self.answers.items() if stamp in self.expected[t]):
                if not running(self):
                    break
                now = time.monotonic()
                if now > timeout:
                    self.diagnostics.count("step not answered in time", level=WARN)
                    break
                if first and now >= next_resend:
                    self._feed(stamp)
                    next_resend = now + STARTUP_RESEND_S
                executor.spin_once(timeout_sec=0.001)
            else:
                answered += 1
        self.get_logger().info(f"fed {len(self.steps)} steps, {answered} answered in full")
        return answered


def main(args: list[str] | None = None) -> int:
    """Entry point of ``lockstep_player``."""
    return run(LockstepPlayer, args, body=lambda node: node.play(), executor_kind="single")
