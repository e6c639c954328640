"""Nodes that share a process hand each other their messages as Python objects (intra-process delivery).

rclpy has no intra-process delivery: a message between two nodes of one
process is serialized, passed through Fast DDS and deserialized once per
subscriber. rclcpp's intra-process mode hands the subscriber the
publisher's object instead; this module does the same for dcsteer's nodes.

Every dcsteer node derives from :class:`ComposableNode`. Alone in its
process it is a plain rclpy Node. In a process whose host called
:func:`enable_intra_process` before building the nodes, each of its
publishers and subscriptions is also registered with the process's
:class:`IntraProcessBus`; once every node is built the host calls
:meth:`IntraProcessBus.link`, which serves every subscription whose topic
a node of the process publishes (same type) from that publisher and
removes its DDS reader. A publication then:

* queues the message object for each such subscriber (the host calls
  :meth:`IntraProcessBus.deliver` between executor callbacks, in the
  order of publication, so no callback runs inside another);
* is written to DDS only if a reader outside the process (the recorder, the
  supervisor) is matched, so what the bag records is unchanged.

Subscribers share the published object and must not change it (as
rclcpp's intra-process subscribers get a const message). A subscription
whose topic is published in the process hears only that publisher: a
second publisher of the same topic in another process would not be heard,
which in this graph is a wiring error (two plants). Raw subscriptions
(serialized bytes) keep their DDS reader.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rclpy.node import Node


@dataclass
class _Subscriber:
    node: Node
    subscription: Any
    msg_type: Any
    callback: Callable[[Any], None]
    topic: str
    served: bool = False  # served by a publisher of the process; its DDS reader is gone


class IntraProcessPublisher:
    """A publisher that hands its messages to subscribers of the same process, and to DDS when a reader
    outside the process is matched. Everything else is the rclpy publisher's (``topic_name``,
    ``get_subscription_count``, ``wait_for_all_acked``, ...)."""

    def __init__(self, bus: IntraProcessBus, node: Node, publisher: Any, msg_type: Any) -> None:
        self._bus = bus
        self.node = node
        self._publisher = publisher
        self.msg_type = msg_type
        self.local: list[_Subscriber] = []

    def publish(self, msg: Any) -> None:
        """Queue ``msg`` for the process's subscribers; write it to DDS for readers outside it."""
        for subscriber in self.local:
            self._bus.queue.append((subscriber, msg))
        if not self.local or self.external_subscription_count() > 0:
            self._publisher.publish(msg)

    def get_subscription_count(self) -> int:
        """Subscribers in the process and matched readers outside it."""
        return self.external_subscription_count() + len(self.local)

    def external_subscription_count(self) -> int:
        """Matched DDS readers (outside the process, or not served in it)."""
        return int(self._publisher.get_subscription_count())

    def __getattr__(self, name: str) -> Any:
        return getattr(self._publisher, name)


class IntraProcessBus:
    """The publishers and subscriptions of the nodes of one process, and the messages on their way."""

    def __init__(self) -> None:
        self.publishers: list[IntraProcessPublisher] = []
        self.subscribers: list[_Subscriber] = []
        self.queue: deque[tuple[_Subscriber, Any]] = deque()

    def link(self) -> list[str]:
        """Serve each subscription from the process's publishers of its topic; the topics served."""
        served = set()
        for subscriber in self.subscribers:
            sources = [p for p in self.publishers if p.topic_name == subscriber.topic
                       and p.msg_type is subscriber.msg_type]
            if not sources or subscriber.served:
                continue
            subscriber.node.destroy_subscription(subscriber.subscription)
            subscriber.served = True
            for publisher in sources:
                publisher.local.append(subscriber)
            served.add(subscriber.topic)
        return sorted(served)

    def forget(self, node: Node) -> None:
        """``node`` is leaving the process: nothing more is delivered to it."""
        for publisher in self.publishers:
            publisher.local = [s for s in publisher.local if s.node is not node]
        self.subscribers = [s for s in self.subscribers if s.node is not node]
        self.publishers = [p for p in self.publishers if p.node is not node]
        self.queue = deque(item for item in self.queue if item[0].node is not node)

    def deliver(self) -> None:
        """Run the callback of every queued message, oldest first, and of those they publish."""
        queue = self.queue
        while queue:
            subscriber, msg = queue.popleft()
            subscriber.callback(msg)


class _ThisProcess:
    """The bus of this process, if its host enabled one."""

    bus: IntraProcessBus | None = None


def enable_intra_process() -> IntraProcessBus:
    """Give the nodes built from now on in this process one IntraProcessBus (a host of several nodes)."""
    _ThisProcess.bus = IntraProcessBus()
    return _ThisProcess.bus


class ComposableNode(Node):
    """An rclpy Node whose publishers and subscriptions join the process's IntraProcessBus, if it has one."""

    def create_publisher(self, msg_type: Any, topic: str, qos_profile: Any, **kwargs: Any) -> Any:
        """rclpy's create_publisher; in a process with a bus, an IntraProcessPublisher around it."""
        publisher = super().create_publisher(msg_type, topic, qos_profile, **kwargs)
        bus = _ThisProcess.bus
        if bus is None:
            return publisher
        wrapped = IntraProcessPublisher(bus, self, publisher, msg_type)
        bus.publishers.append(wrapped)
        return wrapped

    def create_subscription(self, msg_type: Any, topic: str, callback: Callable[..., Any], qos_profile: Any,
                            **kwargs: Any) -> Any:
        """rclpy's create_subscription; in a process with a bus, also registered with it."""
        subscription = super().create_subscription(msg_type, topic, callback, qos_profile, **kwargs)
        bus = _ThisProcess.bus
        if bus is not None and not kwargs.get("raw", False):
            bus.subscribers.append(_Subscriber(self, subscription, msg_type, callback, subscription.topic_name))
        return subscription
