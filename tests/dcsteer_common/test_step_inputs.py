"""Real-time inputs: a slow stream is as fresh within its own period as a fast one at once."""

from __future__ import annotations

from typing import Any

import pytest

from dcsteer_common.diagnostics import Diagnostics
from dcsteer_common.qos import SENSOR_QOS
from dcsteer_common.step_inputs import InputStream, StepInputs, to_time_msg
from dcsteer_msgs.msg import ActuatorState, VehicleState

STEP_NS = 1_000_000
NOW_NS = 10_000_000_000


def _stamped(msg: Any, age_ms: float) -> Any:
    msg.header.stamp = to_time_msg(NOW_NS - round(age_ms * 1e6))
    return msg


@pytest.fixture
def inputs(ros_node: Any) -> StepInputs:
    streams = [InputStream("actuator", ActuatorState, "actuator/state", SENSOR_QOS),
               InputStream("vehicle", VehicleState, "vehicle/state", SENSOR_QOS, period_steps=10)]
    return StepInputs(ros_node, streams, lambda *_: None, mode="realtime", step_ns=STEP_NS, max_age_s=0.005,
                      diagnostics=Diagnostics(ros_node))


@pytest.mark.parametrize(
    ("actuator_age_ms", "vehicle_age_ms", "beyond_ms"),
    [
        (3.0, 9.0, 3.0),   # the 10 ms stream 9 ms after its stamp is on time: the 1 ms one decides
        (0.5, 12.0, 3.0),  # 12 ms is 3 ms past the vehicle stream's own period (less one step)
        (0.5, 20.0, 11.0),  # a lost vehicle message: stale beyond the 5 ms timeout
        (6.0, 0.0, 6.0),
    ],
)
def test_age_beyond_period_counts_each_stream_from_its_own_period(inputs: StepInputs, actuator_age_ms: float,
                                                       vehicle_age_ms: float, beyond_ms: float) -> None:
    messages = {"actuator": _stamped(ActuatorState(), actuator_age_ms),
                "vehicle": _stamped(VehicleState(), vehicle_age_ms)}
    assert inputs.age_beyond_period_s(NOW_NS, messages) == pytest.approx(beyond_ms * 1e-3, abs=1e-9)


def test_a_missing_input_is_infinitely_old(inputs: StepInputs) -> None:
    messages = {"actuator": _stamped(ActuatorState(), 0.0), "vehicle": None}
    assert inputs.age_beyond_period_s(NOW_NS, messages) == float("inf")
