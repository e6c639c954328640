"""In-process delivery: what a process's publishers hand over, in which order, and what still goes to DDS."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

from dcsteer_common import composition
from dcsteer_common.composition import ComposableNode, IntraProcessBus, IntraProcessPublisher, _Subscriber


class _FakePublisher:
    def __init__(self, topic: str, external_readers: int = 0) -> None:
        self.topic_name = topic
        self.external_readers = external_readers
        self.written: list[Any] = []

    def get_subscription_count(self) -> int:
        return self.external_readers

    def publish(self, msg: Any) -> None:
        self.written.append(msg)


class _FakeNode:
    def __init__(self) -> None:
        self.destroyed: list[Any] = []

    def destroy_subscription(self, subscription: Any) -> None:
        self.destroyed.append(subscription)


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
