"""The padding-zeroing serializer: the bytes a DDS write would carry, the same every time."""

from __future__ import annotations

import subprocess
import sys

from rclpy.serialization import deserialize_message
from std_msgs.msg import String

from dcsteer_common.cdr import CdrSerializer
from dcsteer_msgs.msg import ActuatorState, ControllerState

#: A message whose CDR has padding (after the frame id, before the first float64), serialized in a process
#: whose heap was dirtied first; prints its bytes in hex.
_SERIALIZE_IN_A_FRESH_PROCESS = """
from dcsteer_common.cdr import CdrSerializer
from dcsteer_msgs.msg import ActuatorState
junk = [bytes([i % 251]) * 200 for i in range(2000)]
del junk
msg = ActuatorState(position_m=0.25)
msg.header.stamp.nanosec = 2_000_000
print(CdrSerializer().serialize(msg).hex())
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
