"""What each control node reads and writes: the part of the topic contract a replay needs."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mcap.reader import make_reader

from dcsteer_tools.bag import header_stamp_ns, mcap_file


@dataclass(frozen=True)
class NodeIO:
    """A node of the graph, its package and executable, its input and output topics."""

    package: str
    executable: str
    config: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]


CONTROL_NODES = {
    "handwheel_feedback": NodeIO(
        "dcsteer_control", "handwheel_feedback", "package://dcsteer_control/config/handwheel_feedback.yaml",
        ("/handwheel/state", "/actuator/state", "/vehicle/state"),
        ("/steering/setpoint", "/handwheel/torque_command"),
    ),
    "steering_controller": NodeIO(
        "dcsteer_control", "steering_controller", "package://dcsteer_control/config/arc_controller.yaml",
        ("/steering/setpoint", "/actuator/state", "/pump/state"),
        ("/pump/swash_plate_command", "/steering/controller_state"),
    ),
    "swash_plate_controller": NodeIO(
        "dcsteer_control", "swash_plate_controller", "package://dcsteer_control/config/swash_plate_controller.yaml",
        ("/pump/swash_plate_command", "/pump/state"),
        ("/pump/valve_command", "/pump/charge_pump_command"),
    ),
    "failsafe_supervisor": NodeIO(
        "dcsteer_failsafe", "failsafe_supervisor", "package://dcsteer_failsafe/config/failsafe_supervisor.yaml",
        ("/steering/controller_state", "/pump/valve_command", "/pump/state", "/steering/setpoint", "/vehicle/state",
         "/rear_axle/state"),
        ("/rear_axle/command", "/clutch/command", "/brake/yaw_request", "/failsafe/status"),
    ),
}


def replay_topics(nodes: list[str]) -> tuple[list[str], list[str]]:
    """Topics a replay through ``nodes`` feeds from the bag, and the topics the nodes answer with."""
    unknown = [n for n in nodes if n not in CONTROL_NODES]
    if unknown:
        raise ValueError(f"cannot replay through {', '.join(unknown)}; known: {', '.join(CONTROL_NODES)}")
    outputs = [t for n in nodes for t in CONTROL_NODES[n].outputs]
    feeds = sorted({t for n in nodes for t in CONTROL_NODES[n].inputs} - set(outputs))
    return feeds, outputs


#: Streams with one message a step (1 kHz) and one every ten steps, as the lockstep graph sends them.
EVERY_STEP = ("/actuator/state", "/pump/state", "/handwheel/state", "/steering/setpoint", "/steering/controller_state",
              "/pump/swash_plate_command", "/pump/valve_command", "/pump/charge_pump_command",
              "/handwheel/torque_command")
EVERY_TENTH_STEP = ("/vehicle/state", "/rear_axle/state", "/sim/ground_truth", "/rear_axle/command", "/clutch/command",
                    "/brake/yaw_request")


def missing_steps(bag: Path, steps: int, step_ns: int = 1_000_000, slow_period_steps: int = 10) -> int:
    """Steps 0..steps of the lockstep streams that the bag does not hold (each step once is enough).

    ``step_ns`` and ``slow_period_steps`` are the graph's ``graph.control_period_s`` and
    ``graph.vehicle_period_steps`` (1 ms and 10 in graph_lockstep.yaml).
    """
    stamps: dict[str, set[int]] = {t: set() for t in (*EVERY_STEP, *EVERY_TENTH_STEP)}
    with open(mcap_file(bag), "rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(topics=list(stamps)):
            stamps[channel.topic].add(header_stamp_ns(message.data) // step_ns)
    expected = {t: set(range(steps + 1)) for t in EVERY_STEP}
    expected.update({t: set(range(0, steps + 1, slow_period_steps)) for t in EVERY_TENTH_STEP})
    return sum(len(expected[t] - stamps[t]) for t in stamps)


def last_sensor_step(bag: Path, step_ns: int = 1_000_000) -> int | None:
    """The last step of the plant's sensors in the bag (None if there are none).

    The plant publishes the sensors of step k + 1 only once every command of
    step k is in, so in a whole bag the streams of every step before it are complete.
    """
    last = None
    with open(mcap_file(bag), "rb") as stream:
        for _, _, message in make_reader(stream).iter_messages(topics=["/actuator/state"]):
            step = header_stamp_ns(message.data) // step_ns
            last = step if last is None else max(last, step)
    return last
