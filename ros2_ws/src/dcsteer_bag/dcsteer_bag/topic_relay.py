"""Relays topics byte for byte: serialized CDR in, the same bytes out.

Parameter ``routes`` lists "pkg/msg/Type input_topic output_topic" entries.
Used to check that every message of the contract crosses processes intact,
and to bridge a recorded topic onto a new name.
"""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import IntegerRange, ParameterDescriptor, ParameterType
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from dcsteer_bag.message_types import message_class
from dcsteer_common.diagnostics import Diagnostics
from dcsteer_common.node_main import run
from dcsteer_common.spec import ParameterError


class TopicRelay(Node):
    """Republishes the serialized messages of each route unchanged."""

    def __init__(self) -> None:
        super().__init__("topic_relay")
        routes = self.declare_parameter(
            "routes",
            [""],
            ParameterDescriptor(
                type=ParameterType.PARAMETER_STRING_ARRAY,
                description='routes, each "pkg/msg/Type input_topic output_topic" [-]',
                read_only=True,
            ),
        ).value
        depth = self.declare_parameter(
            "depth",
            10,
            ParameterDescriptor(
                type=ParameterType.PARAMETER_INTEGER,
                description="queue depth of each relayed stream [messages]",
                integer_range=[IntegerRange(from_value=1, to_value=1000, step=1)],
                read_only=True,
            ),
        ).value
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE)
        self._diagnostics = Diagnostics(self)
        self._keep: list[Any] = []
        for route in (r for r in routes if r.strip()):
            fields = route.split()
            if len(fields) != 3:
                raise ParameterError(f"parameter 'routes' entry {route!r} is not 'pkg/msg/Type input output'")
            type_name, source, target = fields
            try:
                msg_type = message_class(type_name)
            except ValueError as exc:
                raise ParameterError(f"parameter 'routes' entry {route!r}: {exc}") from None
            publisher = self.create_publisher(msg_type, target, qos)
            self._keep.append(
                self.create_subscription(msg_type, source, self._forwarder(publisher, source), qos, raw=True)
            )

    def _forwarder(self, publisher: Any, source: str) -> Any:
        def forward(data: bytes) -> None:
            publisher.publish(data)
            self._diagnostics.count(f"relayed {source}", level=0)

        return forward


def main(args: list[str] | None = None) -> int:
    """Entry point of ``topic_relay``."""
    return run(TopicRelay, args, executor_kind="single")
