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
  supervisor) is matched, so what the bag records is unchanged;
* when every such reader is a node that reads the process's
  :class:`ProcessTap` (the recorder; a ComposableNode of another process,
  through its :class:`TapReader`), it is serialized into the tap instead,
  which sends what a pass of :meth:`IntraProcessBus.deliver` gathered in
  one write. A message goes one way or the other, so a reader gets it once
  either way (rosbag2's recorder composed into the process would save the
  copy altogether, but neither the recorder nor the supervisor may share
  the loop they watch).

Subscribers share the published object and must not change it (as
rclcpp's intra-process subscribers get a const message). A subscription
whose topic is published in the process hears only that publisher: a
second publisher of the same topic in another process would not be heard,
which in this graph is a wiring error (two plants). Raw subscriptions
(serialized bytes) keep their DDS reader.
"""

from __future__ import annotations

import threading
import zlib
from array import array
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from dcsteer_common.cdr import CdrSerializer

#: The type of a process tap's messages (a reader knows a tap by it).
TAP_TYPE_NAME = "dcsteer_msgs/msg/SerializedMessages"
#: Topics of process taps: hidden (a leading underscore), one per process.
TAP_TOPIC_PREFIX = "/_process_tap/"
#: A tap's stream: every pass of a 1 kHz chain, kept until its readers have it (as the streams it carries).
TAP_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
#: Messages in one tap message at most; each pass of in-process delivery ends with a flush anyway. 256 rather
#: than 16 (about a step): a 10 s sim takes 11 % less CPU (fewer writes, fewer wake-ups of the readers) in the
#: same wall time.
TAP_BATCH_MESSAGES = 256
#: Publications between two looks at who reads a topic (a reader's node name may come after its match). Each
#: publisher looks at its own phase of them (:func:`reroute_phase`): the chain's publishers, all at 1 kHz and
#: started together, once looked in the same step, a 1-2 ms burst of graph queries every second in real time.
REROUTE_EVERY = 1000
#: Messages one pass of in-process delivery runs at most: in lockstep the chain's messages beget each other
#: step after step, and an unbounded pass never gave its host back its executor and its stop check (a
#: composed sim ran on 5 s after Ctrl-C and was killed). About ten steps of the composed chain.
DELIVER_PASS_MESSAGES = 256
#: How often a node looks for the taps of other processes, s (steady clock; until then it hears DDS).
TAP_DISCOVERY_PERIOD_S = 0.2


def reroute_phase(topic: str) -> int:
    """Where in REROUTE_EVERY publications ``topic``'s publisher looks at its readers again: spread by topic."""
    return zlib.crc32(topic.encode()) % REROUTE_EVERY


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

    def __init__(self, bus: IntraProcessBus, node: Node, publisher: Any, msg_type: Any,
                 latched: bool = False) -> None:
        self._bus = bus
        self.node = node
        self._publisher = publisher
        self.msg_type = msg_type
        self.topic_name: str = publisher.topic_name  # asked at every publication: not through rcl each time
        # The C publisher's count itself, without rclpy's wrapper: asked at every publication too.
        self._matched_readers = publisher.handle.get_subscription_count
        self.local: list[_Subscriber] = []
        self._latched = latched  # a late reader needs the DDS history: never through the tap
        self._routed_readers = -1
        self._publications = reroute_phase(self.topic_name)
        self._via_tap = False

    def publish(self, msg: Any) -> None:
        """Queue ``msg`` for the process's subscribers; send it to the readers outside it (DDS or the tap)."""
        bus = self._bus
        for subscriber in self.local:
            bus.queue.append((subscriber, msg))
        on_host = threading.get_ident() == bus.host_thread_id
        if self.local and not on_host:
            bus.wake_host()
        readers = self.external_subscription_count()
        if self.local and readers == 0:
            return
        tap = bus.tap
        # Another thread (the CAN bridge's receiver) writes to DDS, which runs without the GIL; serializing
        # into the tap would hold it against the host's thread.
        if tap is not None and readers and on_host and self._only_tap_readers_read(tap, readers):
            tap.add(self.topic_name, msg)
        else:
            self._publisher.publish(msg)

    def _only_tap_readers_read(self, tap: ProcessTap, readers: int) -> bool:
        """True when each of the ``readers`` matched readers is a node that listens to ``tap``.

        Looked at again when the number of readers changes and every REROUTE_EVERY publications; a
        reader the graph cannot name yet counts as another reader (DDS), so nothing is lost meanwhile.
        """
        self._publications += 1
        if readers != self._routed_readers or self._publications % REROUTE_EVERY == 0:
            self._routed_readers = readers
            infos = self.node.get_subscriptions_info_by_topic(self.topic_name)
            tap_readers = tap.readers()
            self._via_tap = (not self._latched and len(infos) == readers
                             and all((i.node_namespace, i.node_name) in tap_readers for i in infos))
        return self._via_tap

    def get_subscription_count(self) -> int:
        """Subscribers in the process and matched readers outside it."""
        return self.external_subscription_count() + len(self.local)

    def external_subscription_count(self) -> int:
        """Matched DDS readers (outside the process, or not served in it)."""
        return int(self._matched_readers())

    def __getattr__(self, name: str) -> Any:
        return getattr(self._publisher, name)


class ProcessTap:
    """What the process sends only to nodes that read its tap, gathered and sent as one SerializedMessages.

    ``node`` is the tap's own node (a plain rclpy Node, so its publisher is not tapped itself).
    """

    def __init__(self, node: Node, topic: str) -> None:
        from dcsteer_msgs.msg import SerializedMessages

        self.node = node
        self._message = SerializedMessages
        self.publisher = node.create_publisher(SerializedMessages, topic, TAP_QOS)
        self._serializer = CdrSerializer()  # used on the host's thread only
        self._topics: list[str] = []
        self._ends = array("I")
        self._data = bytearray()
        self.sent_messages = 0

    def readers(self) -> set[tuple[str, str]]:
        """(namespace, name) of the nodes that read the tap, once every one of them is matched."""
        infos = self.node.get_subscriptions_info_by_topic(self.publisher.topic_name)
        if len(infos) != self.publisher.get_subscription_count():
            return set()
        return {(i.node_namespace, i.node_name) for i in infos}

    def add(self, topic: str, msg: Any) -> None:
        """``msg`` of ``topic``, serialized (padding zeroed, as a DDS write pads), for the next write."""
        self._data += self._serializer.serialize(msg)
        self._topics.append(topic)
        self._ends.append(len(self._data))
        if len(self._topics) >= TAP_BATCH_MESSAGES:
            self.flush()

    def flush(self) -> None:
        """Send what was gathered, if anything, in one write."""
        if not self._topics:
            return
        self.publisher.publish(self._message(topics=self._topics, ends=self._ends, data=array("B", self._data)))
        self.sent_messages += len(self._topics)
        self._topics, self._ends, self._data = [], array("I"), bytearray()


def split_tapped(msg: Any) -> list[tuple[str, bytes]]:
    """(topic, serialized message) of each message a SerializedMessages carries; ValueError when its
    topics and ends do not describe its data."""
    data = bytes(msg.data)
    ends = list(msg.ends)
    if len(ends) != len(msg.topics) or ends != sorted(ends) or (ends and ends[-1] != len(data)):
        raise ValueError(f"a tap message with {len(msg.topics)} topics, ends {ends[:20]} and {len(data)} bytes "
                         f"of data: need one end a topic, rising, the last at {len(data)}")
    starts = [0, *ends[:-1]]
    return [(topic, data[start:end]) for topic, start, end in zip(msg.topics, starts, msg.ends, strict=True)]


class IntraProcessBus:
    """The publishers and subscriptions of the nodes of one process, and the messages on their way."""

    def __init__(self) -> None:
        self.publishers: list[IntraProcessPublisher] = []
        self.subscribers: list[_Subscriber] = []
        self.queue: deque[tuple[_Subscriber, Any]] = deque()
        self.tap: ProcessTap | None = None
        #: The host's thread, which spins the executor and delivers; built on it.
        self.host_thread_id = threading.get_ident()
        #: Wakes the host's executor (set by the host): a message queued from another thread is delivered
        #: at once, not when the executor next has something of its own to do.
        self.wake: Callable[[], None] | None = None
        self._wake_pending = False

    def wake_host(self) -> None:
        """From another thread: have the host deliver what was queued (one wake until it has)."""
        if self.wake is not None and not self._wake_pending:
            self._wake_pending = True
            self.wake()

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

    def deliver(self, max_messages: int = DELIVER_PASS_MESSAGES) -> None:
        """Run the callback of the queued messages, oldest first, and of those they publish, at most
        ``max_messages`` of them (the rest stay queued for the next pass); then send what the tap gathered."""
        self._wake_pending = False
        queue = self.queue
        for _ in range(max_messages):
            if not queue:
                break
            subscriber, msg = queue.popleft()
            subscriber.callback(msg)
        if self.tap is not None:
            self.tap.flush()


class _ThisProcess:
    """The bus of this process, if its host enabled one."""

    bus: IntraProcessBus | None = None


def enable_intra_process() -> IntraProcessBus:
    """Give the nodes built from now on in this process one IntraProcessBus (a host of several nodes)."""
    _ThisProcess.bus = IntraProcessBus()
    return _ThisProcess.bus


def flush_process_tap() -> None:
    """Send what this process's tap gathered now, not at the end of the pass (on the host's thread): a
    node outside the process is to answer the step while the process steps on."""
    bus = _ThisProcess.bus
    if bus is not None and bus.tap is not None:
        bus.tap.flush()


def _participant(gid: Any) -> bytes:
    """The DDS participant (so, the process) of an endpoint: the GUID prefix of its gid."""
    return bytes(gid[:12])


class TapReader:
    """A node's share of the other processes' taps: what they carry for the node's subscriptions, handed to
    those subscriptions' callbacks.

    The node's DDS subscriptions stay: they are what asks for a topic, and they get what a tap's process
    writes to DDS instead (a message comes one way only: :meth:`IntraProcessPublisher.publish`).
    """

    def __init__(self, node: Node) -> None:
        self.node = node
        self.callbacks: dict[str, list[tuple[Any, Callable[[Any], None], bool]]] = {}
        self.taps: dict[str, Any] = {}
        node.create_timer(TAP_DISCOVERY_PERIOD_S, self.discover, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def add(self, topic: str, msg_type: Any, callback: Callable[[Any], None], raw: bool) -> None:
        """A subscription of the node: its messages in a tap go to ``callback`` (bytes when ``raw``)."""
        self.callbacks.setdefault(topic, []).append((msg_type, callback, raw))

    def discover(self) -> None:
        """Read each tap of another process that publishes a topic the node subscribes to."""
        from dcsteer_msgs.msg import SerializedMessages

        bus = _ThisProcess.bus
        own = bus.tap.publisher.topic_name if bus is not None and bus.tap is not None else None
        taps = [topic for topic, types in self.node.get_topic_names_and_types()
                if types == [TAP_TYPE_NAME] and topic != own and topic not in self.taps]
        if not taps:
            return
        # A process's endpoints share its DDS participant, the first 12 bytes of their GUIDs.
        sources = {_participant(p.endpoint_gid) for topic in self.callbacks
                   for p in self.node.get_publishers_info_by_topic(topic)}
        for topic in taps:
            if any(_participant(p.endpoint_gid) in sources for p in self.node.get_publishers_info_by_topic(topic)):
                self.taps[topic] = Node.create_subscription(self.node, SerializedMessages, topic, self.receive,
                                                            TAP_QOS)

    def receive(self, msg: Any) -> None:
        """Each message of a tap that a subscription of the node reads, to its callback, in order; a malformed
        one is counted on the node's /diagnostics (or logged) and skipped."""
        try:
            messages = split_tapped(msg)
        except ValueError as exc:
            self._malformed(str(exc))
            return
        for topic, data in messages:
            for msg_type, callback, raw in self.callbacks.get(topic, ()):
                if raw:
                    callback(data)
                    continue
                try:
                    decoded = deserialize_message(data, msg_type)
                except Exception as exc:  # rclpy says RuntimeError or others for bytes that are no such message
                    self._malformed(f"{len(data)} bytes on {topic} are no {msg_type.__name__}: {exc}")
                    continue
                callback(decoded)

    def _malformed(self, message: str) -> None:
        diagnostics = getattr(self.node, "diagnostics", None)
        if diagnostics is not None:
            diagnostics.count("malformed process tap message", message=message)
        else:
            self.node.get_logger().warning(f"malformed process tap message: {message}")


class ComposableNode(Node):
    """An rclpy Node whose publishers and subscriptions join the process's IntraProcessBus, if it has one,
    and whose subscriptions hear the taps of other processes (:class:`TapReader`)."""

    _tap_reader: TapReader | None = None

    def create_publisher(self, msg_type: Any, topic: str, qos_profile: Any, **kwargs: Any) -> Any:
        """rclpy's create_publisher; in a process with a bus, an IntraProcessPublisher around it."""
        publisher = super().create_publisher(msg_type, topic, qos_profile, **kwargs)
        bus = _ThisProcess.bus
        if bus is None:
            return publisher
        latched = publisher.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
        wrapped = IntraProcessPublisher(bus, self, publisher, msg_type, latched)
        bus.publishers.append(wrapped)
        return wrapped

    def create_subscription(self, msg_type: Any, topic: str, callback: Callable[..., Any], qos_profile: Any,
                            **kwargs: Any) -> Any:
        """rclpy's create_subscription, also heard from other processes' taps; in a process with a bus,
        also registered with it."""
        subscription = super().create_subscription(msg_type, topic, callback, qos_profile, **kwargs)
        raw = bool(kwargs.get("raw", False))
        if self._tap_reader is None:
            self._tap_reader = TapReader(self)
        self._tap_reader.add(subscription.topic_name, msg_type, callback, raw)
        bus = _ThisProcess.bus
        if bus is not None and not raw:
            bus.subscribers.append(_Subscriber(self, subscription, msg_type, callback, subscription.topic_name))
        return subscription
