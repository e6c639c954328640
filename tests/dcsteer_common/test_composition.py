"""In-process delivery: what a process's publishers hand over, in which order, and what still goes to DDS."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import pytest

from dcsteer_common import composition
from dcsteer_common.composition import (
    DELIVER_PASS_MESSAGES,
    REROUTE_EVERY,
    TAP_BATCH_MESSAGES,
    ComposableNode,
    IntraProcessBus,
    IntraProcessPublisher,
    ProcessTap,
    _Subscriber,
    split_tapped,
)


class _FakePublisher:
    def __init__(self, topic: str, external_readers: int = 0) -> None:
        self.topic_name = topic
        self.external_readers = external_readers
        self.written: list[Any] = []

    @property
    def handle(self) -> _FakePublisher:
        return self  # rclpy's handle is the C publisher, which counts the readers too

    def get_subscription_count(self) -> int:
        return self.external_readers

    def publish(self, msg: Any) -> None:
        self.written.append(msg)


@dataclass
class _Endpoint:
    node_name: str
    node_namespace: str = "/"


class _FakeNode:
    """A node as the bus sees it; ``readers`` is what the graph says reads each topic."""

    def __init__(self) -> None:
        self.destroyed: list[Any] = []
        self.readers: dict[str, list[_Endpoint]] = {}
        self.published: list[Any] = []

    def destroy_subscription(self, subscription: Any) -> None:
        self.destroyed.append(subscription)

    def get_subscriptions_info_by_topic(self, topic: str) -> list[_Endpoint]:
        return self.readers.get(topic, [])

    def create_publisher(self, _msg_type: Any, topic: str, _qos: Any) -> _FakePublisher:
        publisher = _FakePublisher(topic)
        publisher.written = self.published
        return publisher


def _wire(bus: IntraProcessBus, topic: str, callback: Any, external_readers: int = 0,
          msg_type: Any = float) -> tuple[IntraProcessPublisher, _FakePublisher, _FakeNode]:
    node = _FakeNode()
    real = _FakePublisher(topic, external_readers)
    publisher = IntraProcessPublisher(bus, node, real, msg_type)  # type: ignore[arg-type]
    bus.publishers.append(publisher)
    bus.subscribers.append(_Subscriber(node, f"dds reader of {topic}", float, callback, topic))  # type: ignore[arg-type]
    return publisher, real, node


def test_a_subscription_of_a_topic_published_in_the_process_is_served_from_it_and_loses_its_reader() -> None:
    bus = IntraProcessBus()
    got: list[float] = []
    publisher, real, node = _wire(bus, "/a", got.append)
    assert bus.link() == ["/a"]
    assert node.destroyed == ["dds reader of /a"]
    publisher.publish(1.5)
    assert got == []  # queued, not called from inside publish
    bus.deliver()
    assert got == [1.5]
    assert real.written == []  # nobody outside the process: no serialization, no DDS write
    assert publisher.get_subscription_count() == 1


def test_a_reader_outside_the_process_still_gets_every_message() -> None:
    bus = IntraProcessBus()
    got: list[float] = []
    publisher, real, _node = _wire(bus, "/a", got.append, external_readers=2)
    bus.link()
    for value in (1.0, 2.0):
        publisher.publish(value)
    bus.deliver()
    assert got == [1.0, 2.0]
    assert real.written == [1.0, 2.0]
    assert publisher.get_subscription_count() == 3


def test_a_topic_of_another_type_or_name_is_left_to_dds() -> None:
    bus = IntraProcessBus()
    _wire(bus, "/a", lambda _m: None, msg_type=int)  # published as int, subscribed as float
    assert bus.link() == []
    assert bus.subscribers[0].served is False


def test_deliveries_run_in_publication_order_and_never_inside_another_callback() -> None:
    bus = IntraProcessBus()
    order: list[str] = []
    depth = [0]
    downstream: list[IntraProcessPublisher] = []

    def on_a(msg: float) -> None:
        depth[0] += 1
        assert depth[0] == 1, "a callback ran inside another"
        order.append(f"a{msg:g}")
        downstream[0].publish(msg * 10)
        depth[0] -= 1

    def on_b(msg: float) -> None:
        order.append(f"b{msg:g}")

    first, _real_a, _node_a = _wire(bus, "/a", on_a)
    second, _real_b, _node_b = _wire(bus, "/b", on_b)
    downstream.append(second)
    bus.link()
    first.publish(1.0)
    first.publish(2.0)
    bus.deliver()
    assert order == ["a1", "a2", "b10", "b20"]
    assert not bus.queue


def test_a_node_that_leaves_gets_nothing_more() -> None:
    bus = IntraProcessBus()
    got: list[float] = []
    publisher, _real, node = _wire(bus, "/a", got.append)
    bus.link()
    publisher.publish(1.0)
    bus.forget(node)  # type: ignore[arg-type]
    bus.deliver()
    publisher.publish(2.0)
    bus.deliver()
    assert got == []


@pytest.fixture
def _context() -> Iterator[Any]:
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    yield context
    composition._ThisProcess.bus = None
    rclpy.try_shutdown(context=context)


def test_nodes_of_a_process_with_a_bus_hand_over_objects_and_keep_their_names(_context: Any) -> None:
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Float64MultiArray

    alone = ComposableNode("alone", context=_context)
    assert not isinstance(alone.create_publisher(Float64MultiArray, "x", QoSProfile(depth=5)), IntraProcessPublisher)
    bus = composition.enable_intra_process()
    talker = ComposableNode("talker", context=_context, cli_args=["--ros-args", "-r", "x:=/remapped"],
                            use_global_arguments=False)
    listener = ComposableNode("listener", context=_context)
    got: list[Any] = []
    publisher = talker.create_publisher(Float64MultiArray, "x", QoSProfile(depth=5))
    listener.create_subscription(Float64MultiArray, "/remapped", got.append, QoSProfile(depth=5))
    assert isinstance(publisher, IntraProcessPublisher)
    assert publisher.topic_name == "/remapped"  # the node's own remapping holds
    assert bus.link() == ["/remapped"]
    assert [s.topic_name for s in listener.subscriptions if s.topic_name == "/remapped"] == []
    msg = Float64MultiArray(data=[1.0, 2.0])
    publisher.publish(msg)
    bus.deliver()
    assert got == [msg] and got[0] is msg  # the publisher's object itself
    for node in (alone, talker, listener):
        node.destroy_node()


def _tapped_bus(readers_of_a: list[str], matched: int | None = None, latched: bool = False) -> tuple[
        IntraProcessBus, IntraProcessPublisher, _FakePublisher, _FakeNode]:
    """A process with a tap that the node ``recorder`` reads, and a publisher of /a (no subscriber in the
    process) whose readers are the nodes ``readers_of_a`` (``matched`` of them matched, default all)."""
    from std_msgs.msg import Float64

    bus = IntraProcessBus()
    tap_node = _FakeNode()
    bus.tap = ProcessTap(tap_node, "/_process_tap/test")  # type: ignore[arg-type]
    tap_node.readers["/_process_tap/test"] = [_Endpoint("recorder")]
    bus.tap.publisher.external_readers = 1
    node = _FakeNode()
    node.readers["/a"] = [_Endpoint(name) for name in readers_of_a]
    real = _FakePublisher("/a", len(readers_of_a) if matched is None else matched)
    publisher = IntraProcessPublisher(bus, node, real, Float64, latched)  # type: ignore[arg-type]
    return bus, publisher, real, tap_node


def test_what_only_a_recorder_reads_goes_through_the_tap_in_one_write_per_pass() -> None:
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64

    bus, publisher, real, tap_node = _tapped_bus(["recorder"])
    for value in (1.0, 2.0, 3.0):
        publisher.publish(Float64(data=value))
    assert real.written == [] and tap_node.published == []  # gathered, not yet sent
    bus.deliver()
    assert len(tap_node.published) == 1
    assert split_tapped(tap_node.published[0]) == [("/a", serialize_message(Float64(data=v))) for v in (1.0, 2.0, 3.0)]
    bus.deliver()
    assert len(tap_node.published) == 1  # nothing gathered: nothing sent


def test_a_topic_that_another_node_reads_goes_to_dds_and_not_through_the_tap() -> None:
    from std_msgs.msg import Float64

    bus, publisher, real, tap_node = _tapped_bus(["recorder", "failsafe_supervisor"])
    publisher.publish(Float64(data=1.0))
    bus.deliver()
    assert [m.data for m in real.written] == [1.0]  # the recorder hears this DDS write too: once
    assert tap_node.published == []


@pytest.mark.parametrize(("readers", "matched", "latched", "why"), [
    (["recorder"], 2, False, "a matched reader the graph cannot name yet"),
    (["recorder"], 1, True, "a latched topic keeps its history for late readers"),
    (["logger"], 1, False, "a reader that does not listen to the tap"),
])
def test_when_in_doubt_a_message_goes_to_dds(readers: list[str], matched: int, latched: bool, why: str) -> None:
    from std_msgs.msg import Float64

    bus, publisher, real, tap_node = _tapped_bus(readers, matched, latched)
    publisher.publish(Float64(data=1.0))
    bus.deliver()
    assert len(real.written) == 1 and tap_node.published == [], why


def test_a_tap_whose_reader_is_not_matched_yet_is_not_used() -> None:
    from std_msgs.msg import Float64

    bus, publisher, real, tap_node = _tapped_bus(["recorder"])
    assert bus.tap is not None
    bus.tap.publisher.external_readers = 0  # the graph names the recorder, DDS has not matched it
    publisher.publish(Float64(data=1.0))
    bus.deliver()
    assert len(real.written) == 1 and tap_node.published == []


def test_the_route_follows_the_readers_as_they_come_and_go() -> None:
    from std_msgs.msg import Float64

    bus, publisher, real, tap_node = _tapped_bus(["recorder"])
    publisher.publish(Float64(data=1.0))
    bus.deliver()
    publisher.node.readers["/a"].append(_Endpoint("failsafe_supervisor"))  # type: ignore[attr-defined]
    real.external_readers = 2
    publisher.publish(Float64(data=2.0))  # the count changed: looked at again at once
    bus.deliver()
    assert [m.data for m in real.written] == [2.0] and len(tap_node.published) == 1
    # Same count, other readers (the supervisor gone, a second recorder come): seen within REROUTE_EVERY.
    publisher.node.readers["/a"] = [_Endpoint("recorder"), _Endpoint("recorder_b")]  # type: ignore[attr-defined]
    tap_node.readers["/_process_tap/test"].append(_Endpoint("recorder_b"))
    assert bus.tap is not None
    bus.tap.publisher.external_readers = 2
    for value in range(REROUTE_EVERY):
        publisher.publish(Float64(data=float(value)))
    bus.deliver()
    to_dds = len(real.written) - 1
    assert 0 < to_dds < REROUTE_EVERY
    assert sum(len(m.topics) for m in tap_node.published[1:]) == REROUTE_EVERY - to_dds  # each went one way only


def test_the_publishers_look_at_their_readers_in_different_steps() -> None:
    from dcsteer_common.composition import reroute_phase
    from dcsteer_common.streams import STREAMS

    phases = [reroute_phase(f"/{topic}") for topic in STREAMS]
    assert all(0 <= p < REROUTE_EVERY for p in phases) and len(set(phases)) == len(phases)


def test_a_long_pass_is_sent_in_bounded_tap_messages() -> None:
    from std_msgs.msg import Float64

    bus, publisher, _real, tap_node = _tapped_bus(["recorder"])
    assert TAP_BATCH_MESSAGES + 3 < REROUTE_EVERY
    for value in range(TAP_BATCH_MESSAGES + 3):
        publisher.publish(Float64(data=float(value)))
    bus.deliver()
    assert [len(m.topics) for m in tap_node.published] == [TAP_BATCH_MESSAGES, 3]


class _FakeDiagnostics:
    def __init__(self) -> None:
        self.counted: list[tuple[str, str | None]] = []

    def count(self, key: str, message: str | None = None) -> None:
        self.counted.append((key, message))


class _ReadingNode(_FakeNode):
    def __init__(self) -> None:
        super().__init__()
        self.diagnostics = _FakeDiagnostics()

    def create_timer(self, *_args: Any, **_kwargs: Any) -> None:
        return None


def test_a_tap_reader_hands_its_node_the_messages_of_its_topics_and_skips_what_is_malformed() -> None:
    from array import array

    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64

    from dcsteer_common.composition import TapReader
    from dcsteer_msgs.msg import SerializedMessages

    node = _ReadingNode()
    reader = TapReader(node)  # type: ignore[arg-type]
    got: list[Any] = []
    raw: list[bytes] = []
    reader.add("/a", Float64, got.append, raw=False)
    reader.add("/b", Float64, raw.append, raw=True)
    one, two = serialize_message(Float64(data=1.0)), serialize_message(Float64(data=2.0))
    data = one + two + b"\x00\x01"
    reader.receive(SerializedMessages(topics=["/a", "/b", "/c", "/a"], ends=array("I", [12, 24, 24, 26]),
                                      data=array("B", data)))
    assert [m.data for m in got] == [1.0]  # the last /a is 2 bytes of nothing: counted, skipped
    assert raw == [two]  # /c is nobody's here
    assert [key for key, _ in node.diagnostics.counted] == ["malformed process tap message"]
    reader.receive(SerializedMessages(topics=["/a", "/a"], ends=array("I", [12]), data=array("B", one)))
    assert "2 topics, ends [12]" in (node.diagnostics.counted[-1][1] or "")
    assert [m.data for m in got] == [1.0]


def test_a_publication_from_another_thread_than_the_hosts_goes_to_dds() -> None:
    import threading

    from std_msgs.msg import Float64

    bus, publisher, real, tap_node = _tapped_bus(["recorder"])
    thread = threading.Thread(target=lambda: publisher.publish(Float64(data=1.0)))
    thread.start()
    thread.join()
    publisher.publish(Float64(data=2.0))
    bus.deliver()
    assert [m.data for m in real.written] == [1.0]
    assert [len(m.topics) for m in tap_node.published] == [1]


def test_a_message_queued_from_another_thread_wakes_the_host_once_until_it_delivers() -> None:
    import threading

    bus = IntraProcessBus()
    got: list[float] = []
    publisher, _real, _node = _wire(bus, "/a", got.append)
    bus.link()
    wakes: list[int] = []
    bus.wake = lambda: wakes.append(1)
    publisher.publish(0.5)  # the host's own thread: it delivers after this callback anyway
    assert wakes == []
    thread = threading.Thread(target=lambda: [publisher.publish(v) for v in (1.0, 2.0)])
    thread.start()
    thread.join()
    assert wakes == [1]
    bus.deliver()
    assert got == [0.5, 1.0, 2.0]
    threading.Thread(target=lambda: publisher.publish(3.0)).start()
    for _ in range(1000):
        if len(wakes) == 2:
            break
        threading.Event().wait(0.01)
    assert wakes == [1, 1]


def test_a_pass_of_delivery_ends_after_its_share_of_messages_that_beget_each_other() -> None:
    """A lockstep chain in one process: each message's callback publishes the next, for ever. A pass must end
    so that its host spins its executor and sees a stop; the rest waits, in order, for the next pass."""
    bus = IntraProcessBus()
    got: list[float] = []
    publisher: list[IntraProcessPublisher] = []

    def step(value: float) -> None:
        got.append(value)
        publisher[0].publish(value + 1.0)

    publisher.append(_wire(bus, "/a", step)[0])
    bus.link()
    publisher[0].publish(0.0)
    bus.deliver(max_messages=10)
    assert got == [float(k) for k in range(10)]
    assert len(bus.queue) == 1
    bus.deliver()
    assert got == [float(k) for k in range(10 + DELIVER_PASS_MESSAGES)]
