"""Real-time inputs: a slow stream is as fresh within its own period as a fast one at once, and a step is computed
once the input a step produces last is in."""

from __future__ import annotations

from typing import Any

import pytest

from dcsteer_common.diagnostics import Diagnostics
from dcsteer_common.qos import COMMAND_QOS, SENSOR_QOS
from dcsteer_common.step_inputs import InputStream, StepInputs, stamp_ns, to_time_msg
from dcsteer_msgs.msg import ActuatorState, ControllerState, ValveCommand, VehicleState

STEP_NS = 1_000_000
NOW_NS = 10_000_000_000


def _stamped(msg: Any, age_ms: float) -> Any:
    msg.header.stamp = to_time_msg(NOW_NS - round(age_ms * 1e6))
    return msg


@pytest.fixture
def inputs(ros_node: Any) -> StepInputs:
    streams = [InputStream("actuator", ActuatorState, "actuator/state", SENSOR_QOS),
               InputStream("vehicle", VehicleState, "vehicle/state", SENSOR_QOS, period_steps=10)]
    return StepInputs(ros_node, streams, lambda *_: None, trigger="actuator", mode="realtime", step_ns=STEP_NS,
                      max_age_s=0.005, diagnostics=Diagnostics(ros_node))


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


def test_lockstep_a_repeat_of_the_last_step_asks_for_its_answer_again_without_computing_it(ros_node: Any) -> None:
    """A lost answer to step 0 (a subscription still matching) must not stall the graph: a repeat says it again."""
    steps: list[int] = []
    repeats: list[str] = []
    streams = [InputStream("actuator", ActuatorState, "actuator/state", SENSOR_QOS),
               InputStream("vehicle", VehicleState, "vehicle/state", SENSOR_QOS, period_steps=10)]
    inputs = StepInputs(ros_node, streams, lambda stamp, _values: steps.append(stamp), trigger="actuator",
                        mode="lockstep",
                        step_ns=STEP_NS, max_age_s=0.005, diagnostics=Diagnostics(ros_node),
                        on_repeat=lambda: repeats.append("again"))
    receive = {name: callback for name, callback in zip(("actuator", "vehicle"),
                                                         (s.callback for s in inputs._subscriptions), strict=True)}

    def at(msg: Any, step: int) -> Any:
        msg.header.stamp = to_time_msg(step * STEP_NS)
        return msg

    receive["vehicle"](at(VehicleState(), 0))
    receive["actuator"](at(ActuatorState(), 0))
    assert steps == [0] and repeats == []
    receive["vehicle"](at(VehicleState(), 0))  # the plant says step 0 again
    receive["actuator"](at(ActuatorState(), 0))
    assert steps == [0] and repeats == ["again"]  # answered again, not computed again
    receive["actuator"](at(ActuatorState(), 1))
    assert steps == [0, 1_000_000] and repeats == ["again"]


def test_real_time_paced_by_the_last_input_of_a_step_sees_one_step_even_when_steps_come_in_a_burst(
        ros_node: Any) -> None:
    """Three steps in one burst (a tap message of a chain catching up), each step's controller state before its
    valve command: paced by the valve, every computed step has both of its own step (paced by the controller
    state, each would see the last step's valve command, and the first none)."""
    seen: list[tuple[int, int | None, int | None]] = []

    def on_step(stamp: int, values: Any) -> None:
        state, valve = values["controller_state"], values["valve"]
        seen.append((stamp, state and stamp_ns(state), valve and stamp_ns(valve)))

    streams = [InputStream("controller_state", ControllerState, "steering/controller_state", SENSOR_QOS),
               InputStream("valve", ValveCommand, "pump/valve_command", COMMAND_QOS)]
    inputs = StepInputs(ros_node, streams, on_step, trigger="valve", mode="realtime", step_ns=STEP_NS,
                        max_age_s=0.005, diagnostics=Diagnostics(ros_node))
    receive = dict(zip(("controller_state", "valve"), (s.callback for s in inputs._subscriptions), strict=True))
    first = ros_node.get_clock().now().nanoseconds - 3 * STEP_NS  # a burst 1-3 ms late: all fresh
    for k in range(3):
        stamp = to_time_msg(first + k * STEP_NS)
        receive["controller_state"](_at(ControllerState(), stamp))
        receive["valve"](_at(ValveCommand(), stamp))
    assert seen == [(first + k * STEP_NS,) * 3 for k in range(3)]


def _at(msg: Any, stamp: Any) -> Any:
    msg.header.stamp = stamp
    return msg


def test_the_trigger_must_be_one_of_the_fastest_inputs(ros_node: Any) -> None:
    streams = [InputStream("actuator", ActuatorState, "actuator/state", SENSOR_QOS),
               InputStream("vehicle", VehicleState, "vehicle/state", SENSOR_QOS, period_steps=10)]
    with pytest.raises(ValueError, match="trigger 'vehicle' is not one of the fastest inputs \\(actuator\\)"):
        StepInputs(ros_node, streams, lambda *_: None, trigger="vehicle", mode="realtime", step_ns=STEP_NS,
                   max_age_s=0.005, diagnostics=Diagnostics(ros_node))
