"""The padding-zeroing serializer: the bytes a DDS write would carry, the same every time."""

from __future__ import annotations

import inspect
import subprocess
import sys
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message
from rosidl_parser.definition import AbstractNestedType, AbstractString, BasicType, NamespacedType
from std_msgs.msg import Float64MultiArray, String

import dcsteer_msgs.msg
from dcsteer_common.cdr import CdrSerializer
from dcsteer_msgs.msg import ActuatorState, ControllerState

_NUMBERS = {
    "boolean": st.booleans(), "float": st.floats(width=32), "double": st.floats(), "uint8": st.integers(0, 255),
    "int8": st.integers(-128, 127), "uint16": st.integers(0, 65535), "int16": st.integers(-32768, 32767),
    "uint32": st.integers(0, 2**32 - 1), "int32": st.integers(-(2**31), 2**31 - 1), "uint64": st.integers(0, 2**64 - 1),
    "int64": st.integers(-(2**63), 2**63 - 1), "octet": st.binary(min_size=1, max_size=1),
}


def _values(slot: Any) -> st.SearchStrategy[Any]:
    """Values of one field; sequences hold at least one element (see the empty-sequence test below)."""
    if isinstance(slot, BasicType):
        return _NUMBERS[slot.typename]
    if isinstance(slot, AbstractString):
        return st.text(st.characters(min_codepoint=1, max_codepoint=0x2FF), max_size=12)
    if isinstance(slot, NamespacedType):
        return _messages(getattr(__import__(".".join(slot.namespaces), fromlist=[slot.name]), slot.name))
    assert isinstance(slot, AbstractNestedType), slot
    size = getattr(slot, "size", None)
    bound = getattr(slot, "maximum_size", None) or 5
    exact = size if type(slot).__name__ == "Array" else None
    return st.lists(_values(slot.value_type), min_size=exact or 1, max_size=exact or min(bound, 5))


def _messages(msg_type: Any) -> st.SearchStrategy[Any]:
    fields = dict(zip(msg_type.get_fields_and_field_types(), msg_type.SLOT_TYPES, strict=True))
    values = st.fixed_dictionaries({name: _values(slot) for name, slot in fields.items()})
    return st.builds(lambda kwargs: msg_type(**kwargs), values)


_GRAPH_TYPES = [t for _, t in inspect.getmembers(dcsteer_msgs.msg, inspect.isclass) if hasattr(t, "SLOT_TYPES")]

#: A message whose CDR has padding (after the frame id, before the first float64), serialized in a process
#: whose heap was dirtied first; prints its bytes in hex.
_SERIALIZE_IN_A_FRESH_PROCESS = """
from dcsteer_common.cdr import CdrSerializer
from dcsteer_msgs.msg import ActuatorState
junk = [bytes([i % 251]) * 200 for i in range(2000)]
del junk
msg = ActuatorState(position_m=0.25)
msg.header.stamp.nanosec = 2_000_000
print(CdrSerializer().serialize_by_rmw(msg).hex())  # the path whose buffer the heap could dirty
"""


def _fresh() -> str:
    return subprocess.run([sys.executable, "-c", _SERIALIZE_IN_A_FRESH_PROCESS], capture_output=True,
                          text=True, check=True, timeout=60).stdout.strip()


def test_every_process_serializes_a_message_to_the_same_bytes_with_zero_padding() -> None:
    runs = {_fresh() for _ in range(3)}
    assert len(runs) == 1
    data = bytes.fromhex(runs.pop())
    # Encapsulation (4), stamp (8), frame id length (4) and its NUL (1), then 7 bytes to align position_m to 8.
    assert data[17:24] == bytes(7)
    assert deserialize_message(data, ActuatorState).position_m == 0.25


def test_messages_of_several_types_and_sizes_round_trip_and_repeat_exactly() -> None:
    serializer = CdrSerializer(capacity_bytes=64)  # the string below makes it grow
    actuator = ActuatorState(position_m=-0.1, pressure_a_pa=1.2e7)
    actuator.header.frame_id = "abc"
    first = serializer.serialize(actuator)
    long_text = String(data="x" * 5000)
    assert deserialize_message(serializer.serialize(long_text), String) == long_text
    assert deserialize_message(serializer.serialize(ControllerState()), ControllerState) == ControllerState()
    assert serializer.serialize(actuator) == first
    assert deserialize_message(first, ActuatorState) == actuator
    odd = serializer.serialize(String(data="ab"))  # 4 + 4 + 3 bytes of CDR, padded as a DDS payload
    assert len(odd) == 12 and odd.endswith(bytes(1))


@pytest.mark.parametrize("msg_type", [*_GRAPH_TYPES, DiagnosticArray, Float64MultiArray], ids=lambda t: t.__name__)
def test_the_packer_writes_the_bytes_of_the_rmw_for_every_message_of_the_graph(msg_type: Any) -> None:
    serializer = CdrSerializer()

    @settings(max_examples=60, deadline=None)
    @given(_messages(msg_type))
    def packs_as_the_rmw(msg: Any) -> None:
        assert serializer.serialize(msg) == serializer.serialize_by_rmw(msg)

    packs_as_the_rmw()


_PUBLISH_TWO_CONTROLLER_STATES = """
import sys, time
import rclpy
from rclpy.node import Node
from dcsteer_msgs.msg import ControllerState
rclpy.init()
node = Node("cdr_probe_publisher")
publisher = node.create_publisher(ControllerState, "/cdr_probe/controller_state", 10)
deadline = time.monotonic() + 30
while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
    time.sleep(0.01)
publisher.publish(ControllerState(controller="arc2", parameter_names=["theta"], saturated=True))
publisher.publish(ControllerState(parameter_names=["a"], parameter_estimates=[1.0]))
publisher.wait_for_all_acked()
"""


def test_an_empty_sequence_of_float64_is_packed_as_dds_carries_it_between_processes(ros_node: Any, spin: Any) -> None:
    """rmw_serialize pads an empty float64 sequence as though it held one (4 bytes more than a DDS payload);
    the packer writes what a reader in another process receives."""
    received: list[bytes] = []
    ros_node.create_subscription(ControllerState, "/cdr_probe/controller_state", received.append, 10, raw=True)
    publisher = subprocess.Popen([sys.executable, "-c", _PUBLISH_TWO_CONTROLLER_STATES])
    try:
        assert spin(ros_node, lambda: len(received) == 2, 60.0)
    finally:
        publisher.communicate(timeout=30)
    serializer = CdrSerializer()
    sent = [ControllerState(controller="arc2", parameter_names=["theta"], saturated=True),
            ControllerState(parameter_names=["a"], parameter_estimates=[1.0])]
    assert [serializer.serialize(m) for m in sent] == received
    assert len(serializer.serialize_by_rmw(sent[0])) == len(received[0]) + 4
