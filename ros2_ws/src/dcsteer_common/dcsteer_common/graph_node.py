"""The base of every node of the steering graph: timing, limits, diagnostics, inputs."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from typing import Any

from dcsteer_common.composition import ComposableNode
from dcsteer_common.diagnostics import ERROR, WARN, Diagnostics
from dcsteer_common.graph import GRAPH_PREFIX, GraphTiming
from dcsteer_common.limits import LIMITS_PREFIX, SteeringLimits
from dcsteer_common.parameters import declare
from dcsteer_common.qos import QOS_OF_ROLE
from dcsteer_common.step_inputs import InputStream, StepInputs, to_time_msg
from dcsteer_common.streams import NODE_STREAMS, STREAMS, pacing_input

#: Lockstep: the longest a node holds its first answer for each of its outputs to have a reader; then it
#: answers, and says which had none (a graph without a recorder).
FIRST_ANSWER_HOLD_MAX_S = 10.0


def _qos_of(topic: str) -> Any:
    """The QoS a stream travels with, by its role."""
    return QOS_OF_ROLE[STREAMS[topic].role]


class _StepOutput:
    """A publisher whose messages of the step being computed are kept, to be said again on a repeat."""

    def __init__(self, publisher: Any, node: GraphNode) -> None:
        self._publisher = publisher
        self._node = node

    def publish(self, msg: Any) -> None:
        if self._node.computing:
            self._node.step_outputs.append((self._publisher, msg))
            if self._node.holding_first_answer:
                return  # kept, and said once every output is read (GraphNode._release_first_answer)
        self._publisher.publish(msg)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._publisher, name)


class GraphNode(ComposableNode):
    """A node that reads ``graph.*`` and ``limits.*`` and computes once per step.

    ``name`` is the node's entry of :data:`dcsteer_common.streams.NODE_STREAMS`:
    its inputs and outputs, their types, QoS and rates come from there
    (:meth:`subscribe_steps`, :meth:`graph_publishers`).

    In lockstep a repeat of the last step (the plant's, or the player's,
    while subscriptions match) makes it say that step's outputs again, so an
    answer lost on a subscription that was not yet matched cannot stall the
    graph. A node with ``first_answer_waits_for_readers`` (the supervisor)
    holds its first answer (through those repeats) until each of its outputs
    has a reader, at most FIRST_ANSWER_HOLD_MAX_S: the plant holds step 0 for
    the readers of its own outputs only, and a topic that only the recorder
    reads (the supervisor's status) tells that the recorder, which discovers
    topics periodically, has found this node's.
    """

    #: Lockstep: hold the first answer until every output has a reader (a node whose outputs only the
    #: recorder may read; the controllers' outputs are read by the next node, and tests read some only).
    first_answer_waits_for_readers = False
    #: Lockstep: a step whose inputs do not all come within ``graph.command_timeout_s`` is computed without
    #: them (None), as the plant holds a silent command (the supervisor, whose job is a node going silent).
    steps_without_lost_inputs = False

    def __init__(self, name: str, **node_options: Any) -> None:
        self.step_outputs: list[tuple[Any, Any]] = []  # what the last step published, and where
        self.computing = False  # True while a step is computed
        self.holding_first_answer = False
        self._outputs: list[_StepOutput] | None = None  # the node's own; not /parameter_events, /diagnostics
        self._graph_pubs: dict[str, Any] = {}  # graph_publishers(), by topic
        super().__init__(name, **node_options)
        self.streams = NODE_STREAMS[name]
        self._pacing_input = pacing_input(name)  # by the node's kind: a launch may rename the node
        self.timing = declare(self, GraphTiming, GRAPH_PREFIX)
        self.limits = declare(self, SteeringLimits, LIMITS_PREFIX)
        self.diagnostics = Diagnostics(self)
        self.diagnostics.set_value("mode", self.timing.mode)
        self._inputs: StepInputs | None = None
        self._outputs = []
        self.holding_first_answer = self.first_answer_waits_for_readers and self.timing.mode == "lockstep"
        self._hold_since_s: float | None = None

    def create_publisher(self, msg_type: Any, topic: str, qos_profile: Any, **kwargs: Any) -> Any:
        """A publisher whose messages of a step are kept for a repeat (:class:`_StepOutput`)."""
        output = _StepOutput(super().create_publisher(msg_type, topic, qos_profile, **kwargs), self)
        if self._outputs is not None:
            self._outputs.append(output)
        return output

    def _release_first_answer(self) -> None:
        """Say the held first answer once each output has a reader (or the hold has lasted its longest)."""
        now = time.monotonic()
        self._hold_since_s = now if self._hold_since_s is None else self._hold_since_s
        unread = [o.topic_name for o in self._outputs or () if o.get_subscription_count() == 0]
        if unread and now - self._hold_since_s < FIRST_ANSWER_HOLD_MAX_S:
            return
        if unread:
            self.diagnostics.count(f"first answer said without readers on {', '.join(unread)}")
        self.holding_first_answer = False
        for publisher, msg in list(self.step_outputs):
            publisher.publish(msg)

    def graph_publishers(self) -> dict[str, Any]:
        """A publisher of each of the node's outputs, by topic (:meth:`publish_messages` sends on them)."""
        self._graph_pubs = {topic: self.create_publisher(STREAMS[topic].msg_type, topic, _qos_of(topic))
                            for topic in self.streams.outputs}
        return self._graph_pubs

    def publish_messages(self, stamp: int, messages: Mapping[str, Mapping[str, Any]]) -> None:
        """Each output's message built from its fields (a core's ``output_messages``), stamped ``stamp``."""
        for topic, fields in messages.items():
            self._graph_pubs[topic].publish(self.stamped(STREAMS[topic].msg_type(**fields), stamp))

    def subscribe_steps(self, on_step: Callable[[int, Mapping[str, Any]], None]) -> None:
        """Call ``on_step(stamp_ns, messages)`` once per step with the node's inputs by name (see StepInputs)."""
        streams = [InputStream(name, STREAMS[topic].msg_type, topic, _qos_of(topic),
                               STREAMS[topic].period_steps(self.timing.vehicle_period_steps))
                   for name, topic in self.streams.inputs]

        def step(stamp: int, messages: Mapping[str, Any]) -> None:
            self.step_outputs.clear()
            self.computing = True
            try:
                on_step(stamp, messages)
            finally:
                self.computing = False
            if self.holding_first_answer:
                self._release_first_answer()

        self._inputs = StepInputs(
            self, streams, step, trigger=self._pacing_input, mode=self.timing.mode,
            step_ns=self.timing.step_ns,
            max_age_s=self.limits.input_timeout_s, diagnostics=self.diagnostics, on_repeat=self._say_again,
            lost_input_timeout_s=self.timing.command_timeout_s if self.steps_without_lost_inputs else None,
        )

    def _say_again(self) -> None:
        """Publish the last step's outputs again (the first answer: once it may be said)."""
        if self.holding_first_answer:
            self._release_first_answer()
            return
        self.diagnostics.count("last step said again (a repeat came)", level=0)
        for publisher, msg in list(self.step_outputs):
            publisher.publish(msg)

    def input_age_s(self, messages: Mapping[str, Any]) -> float:
        """Age of the oldest input beyond its own period (StepInputs.age_beyond_period_s); 0 in lockstep,
        where all are of the step; inf if one is missing."""
        if any(m is None for m in messages.values()):
            return math.inf
        if self.timing.mode == "lockstep":
            return 0.0
        if self._inputs is None:
            raise RuntimeError("input_age_s before subscribe_steps")
        return self._inputs.age_beyond_period_s(self.get_clock().now().nanoseconds, messages)

    def heard_inputs(self) -> bool:
        """Real time: whether any of the node's inputs has come yet."""
        if self._inputs is None:
            raise RuntimeError("heard_inputs before subscribe_steps")
        return self._inputs.heard_any()

    def fresh_inputs(self) -> dict[str, Any]:
        """Real time: the latest message of each input now, None where it never came or is stale."""
        if self._inputs is None:
            raise RuntimeError("fresh_inputs before subscribe_steps")
        return self._inputs.fresh_messages(self.get_clock().now().nanoseconds)

    def report_held(self, fault: str, held_count: int) -> None:
        """Count a step whose inputs were refused and the last safe output held."""
        self.diagnostics.count(f"held: {fault}", level=ERROR if fault == "output_not_finite" else WARN)
        self.diagnostics.set_value("held steps", held_count)

    @staticmethod
    def stamped(msg: Any, stamp: int) -> Any:
        """``msg`` with its header stamped ``stamp`` (the step it was computed from)."""
        msg.header.stamp = to_time_msg(stamp)
        return msg
