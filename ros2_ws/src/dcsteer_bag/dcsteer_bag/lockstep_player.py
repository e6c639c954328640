"""The lockstep player: a bag's recorded inputs, step by step, to fresh controller nodes.

For each step of the bag (the header stamps of the fed topics) it publishes
/clock and every fed message of that step, then waits until each awaited
output topic has answered with that step's stamp, as the plant does in a
lockstep simulation (the same engine: :mod:`dcsteer_common.lockstep_node`);
a topic is awaited at the steps the bag recorded it at (the fail-safe
supervisor answers every vehicle step, its status on change). The
controllers therefore see exactly the inputs they saw when the bag was
recorded, and the same controller version gives the same outputs, bit for
bit.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rosgraph_msgs.msg import Clock

from dcsteer_bag.bag import header_stamp_ns, read_messages
from dcsteer_bag.message_types import message_class
from dcsteer_common.diagnostics import Diagnostics
from dcsteer_common.graph import GRAPH_PREFIX, GraphTiming
from dcsteer_common.lockstep import LockstepProducer, StepInput, step_of
from dcsteer_common.lockstep_node import STARTUP_RESEND_S, LockstepProducerNode
from dcsteer_common.node_main import run
from dcsteer_common.parameters import declare
from dcsteer_common.qos import CLOCK_QOS, COMMAND_QOS, SENSOR_QOS
from dcsteer_common.spec import ParameterError, quantity, text
from dcsteer_common.step_inputs import to_time_msg


@dataclass(frozen=True)
class LockstepPlayerParams:
    """Parameters of ``lockstep_player``."""

    bag_path: str = text("bag whose recorded inputs are fed")
    feed_topics: str = text("topics fed from the bag, comma separated")
    await_topics: str = text("topics whose answer of each step is awaited, comma separated")
    answer_timeout_s: float = quantity(0.001, 60.0, "s", "wall time an answer may take before the step is given up")
    startup_timeout_s: float = quantity(0.1, 600.0, "s", "wall time the controllers have to subscribe")


class LockstepPlayer(LockstepProducerNode):
    """Feeds a bag's steps and waits for the answers."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__("lockstep_player", **node_options)
        self.params = declare(self, LockstepPlayerParams)
        self.timing = declare(self, GraphTiming, GRAPH_PREFIX)
        self.diagnostics = Diagnostics(self)
        feeds = [t.strip() for t in self.params.feed_topics.split(",") if t.strip()]
        awaited = [t.strip() for t in self.params.await_topics.split(",") if t.strip()]
        self.steps: dict[int, list[tuple[str, bytes]]] = defaultdict(list)
        self.fed_pubs: dict[str, Any] = {}
        types: dict[str, str] = {}
        seen: set[tuple[str, int]] = set()
        expected: dict[str, set[int]] = {t: set() for t in awaited}
        for schema, channel, message in read_messages(Path(self.params.bag_path)):
            topic = channel.topic
            types.setdefault(topic, schema.name if schema else "")
            if topic not in expected and topic not in feeds:
                continue
            step = self._step_of(topic, header_stamp_ns(message.data))
            if topic in expected:
                expected[topic].add(step)
                continue
            if topic not in self.fed_pubs:
                self.fed_pubs[topic] = self.create_publisher(message_class(types[topic]), topic, SENSOR_QOS)
            if (topic, step) not in seen:  # a resent step is fed once
                seen.add((topic, step))
                self.steps[step].append((topic, message.data))
        missing = [t for t in awaited if t not in types]
        if missing:
            raise ParameterError(f"parameter 'await_topics': {', '.join(missing)} not in the bag")
        if not self.steps:
            raise ParameterError(f"parameter 'feed_topics': none of {', '.join(feeds)} has a message in the bag")
        self.producer: LockstepProducer[bool] = LockstepProducer(
            self.timing.step_ns, [StepInput(t) for t in awaited], command_timeout_s=self.params.answer_timeout_s,
            startup_timeout_s=self.params.startup_timeout_s, resend_s=STARTUP_RESEND_S, first_step=min(self.steps),
            due_steps=expected)
        self.end_step = max(self.steps) + 1
        self.expected = expected
        self.steps_held = 0
        for topic in awaited:
            self.create_subscription(message_class(types[topic]), topic, self._answered(topic), COMMAND_QOS, raw=True)
        self.clock_pub = self.create_publisher(Clock, "/clock", CLOCK_QOS)
        self.await_graph(self.params.startup_timeout_s)

    def _step_of(self, topic: str, stamp: int) -> int:
        try:
            return step_of(stamp, self.timing.step_ns)
        except ValueError as exc:
            raise ParameterError(f"parameter 'bag_path': /{topic.lstrip('/')}: {exc}: only a lockstep bag "
                                 "replays") from None

    def _answered(self, topic: str) -> Any:
        def receive(data: bytes) -> None:
            self.offer_answer(topic, header_stamp_ns(data), True)

        return receive

    def lockstep_unconnected(self) -> list[str]:
        """Fed topics not read by a controller and the recorder; answers not written, or not recorded."""
        unfed = [t for t, p in self.fed_pubs.items() if p.get_subscription_count() < 2]
        silent = [t for t in self.producer.waited if self.count_publishers(t) < 1 or self.count_subscribers(t) < 2]
        return ([f"two readers of {', '.join(unfed)}"] if unfed else []) + (
            [f"a writer and two readers of {', '.join(silent)}"] if silent else [])

    def publish_lockstep_step(self, step: int) -> None:
        """/clock and the recorded inputs of ``step`` (nothing after the bag's last)."""
        if step >= self.end_step:
            return
        self.clock_pub.publish(Clock(clock=to_time_msg(step * self.timing.step_ns)))
        for topic, data in self.steps.get(step, ()):
            self.fed_pubs[topic].publish(data)

    def compute_lockstep_step(self, step: int) -> None:
        """Nothing to compute: count a step given up before every answer of it came."""
        if step in self.steps:  # a fed step (a gap in the bag feeds nothing and awaits nothing)
            self.steps_held += any(self.producer.take(t) is None for t, steps in self.expected.items() if step in steps)

    def lockstep_topics(self, names: list[str]) -> list[str]:
        """The awaited streams are named by their topics."""
        return names

    def lockstep_finished(self, wall_s: float) -> None:
        """Say how many steps were fed and how many answered in full."""
        answered = len(self.steps) - self.steps_held
        self.get_logger().info(f"fed {len(self.steps)} steps, {answered} answered in full ({wall_s:.1f} s)")


#: The class a process that hosts several nodes builds (dcsteer_bringup.container).
NODE_CLASS = LockstepPlayer


def main(args: list[str] | None = None) -> int:
    """Entry point of ``lockstep_player``."""
    return run(LockstepPlayer, args)
