"""Counters and health of a node, published on /diagnostics."""

from __future__ import annotations

import threading
import time
from collections import Counter

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.duration import Duration
from rclpy.node import Node

from dcsteer_common.qos import DIAGNOSTICS_QOS

# DiagnosticStatus's constants are one-byte bytes objects; levels are compared as ints here.
OK = DiagnosticStatus.OK[0]
WARN = DiagnosticStatus.WARN[0]
ERROR = DiagnosticStatus.ERROR[0]
STALE = DiagnosticStatus.STALE[0]

#: How long a node that exits on an error waits for /diagnostics readers to match and take its last report, s.
LAST_REPORT_WAIT_S = 10.0


class Diagnostics:
    """Counts events (malformed messages, held commands, ...) and reports them.

    The level is the worst one raised since the last report, so a single
    rejected message is seen even if it happened between two reports. Safe
    to call from a node's own threads (the CAN bridge receives in one).
    """

    def __init__(self, node: Node, period_s: float = 1.0) -> None:
        self._node = node
        self._publisher = node.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        self._counts: Counter[str] = Counter()
        self._values: dict[str, str] = {}
        self._level = OK
        self._message = "ok"
        self._lock = threading.Lock()
        self._timer = node.create_timer(period_s, self.publish)

    def count(self, key: str, level: int = WARN, message: str | None = None) -> None:
        """Count one event of kind ``key`` and raise the level to at least ``level``."""
        with self._lock:
            self._counts[key] += 1
            self._raise(level, message or key)

    def raise_level(self, level: int, message: str) -> None:
        """Raise the reported level (never lowers it before the next report)."""
        with self._lock:
            self._raise(level, message)

    def _raise(self, level: int, message: str) -> None:
        if level >= self._level:
            self._level = level
            self._message = message

    def set_value(self, key: str, value: object) -> None:
        """Report ``key: value`` with every publication."""
        with self._lock:
            self._values[key] = str(value)

    def counts(self) -> dict[str, int]:
        """The counters so far."""
        with self._lock:
            return dict(self._counts)

    def publish(self) -> None:
        """Publish the status now and start a new reporting period."""
        with self._lock:
            status = DiagnosticStatus(
                level=bytes([self._level]),
                name=self._node.get_fully_qualified_name(),
                message=self._message,
                hardware_id=self._node.get_name(),
            )
            status.values = [KeyValue(key=k, value=str(v)) for k, v in sorted(self._counts.items())]
            status.values += [KeyValue(key=k, value=v) for k, v in sorted(self._values.items())]
            self._level = OK
            self._message = "ok"
        array = DiagnosticArray(status=[status])
        array.header.stamp = self._node.get_clock().now().to_msg()
        self._publisher.publish(array)

    def publish_last_report(self, level: int, message: str, max_wait_s: float = LAST_REPORT_WAIT_S) -> bool:
        """Publish ``message`` as the node's last report before it exits; True once every reader has it.

        A node that exits on an error has often only just started, and a
        report published before discovery has matched a reader is lost
        (/diagnostics is volatile). So this waits, at most ``max_wait_s``,
        until a reader of another node is known and every known reader has
        matched, then publishes and waits for their acknowledgements.
        """
        deadline = time.monotonic() + max_wait_s
        while not self._readers_matched() and time.monotonic() < deadline:
            time.sleep(0.01)
        self.raise_level(level, message)
        self.publish()
        return self._publisher.wait_for_all_acked(Duration(seconds=max(1.0, deadline - time.monotonic())))

    def _readers_matched(self) -> bool:
        readers = self._node.get_subscriptions_info_by_topic(self._publisher.topic_name)
        own = self._node.get_fully_qualified_name()
        others = [r for r in readers if f"{r.node_namespace.rstrip('/')}/{r.node_name}" != own]
        return bool(others) and self._publisher.get_subscription_count() >= len(readers)
