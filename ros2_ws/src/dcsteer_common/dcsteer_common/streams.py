"""The streams of the steering graph and what each node reads and writes of them: one description (no rclpy).

Every topic the graph steps on is here once, with its message type, its
role (which QoS it travels with, :mod:`dcsteer_common.qos`) and its rate:
every control step, every ``graph.vehicle_period_steps`` (the 100 Hz vehicle
data and the supervisor's commands), or on change (the fail-safe status).
The truck applies a command of step k at step k, but a command of the
vehicle's rate one vehicle period later (:meth:`Stream.applied_late_steps`):
its ECU acts on the frame of the last CAN cycle, so the supervisor, in a
process of its own, has a period to answer while the 1 kHz chain steps on.
Each node's inputs, by the names its core reads them under, and its outputs
are named here once too. The nodes subscribe and publish from it
(:meth:`dcsteer_common.graph_node.GraphNode.subscribe_steps`), the plant and
the CAN bridge take their topics and types from it, a replay feeds a node's
inputs from a bag and awaits its outputs by it (``dcsteer_bag.contract``),
and a bag is checked against the rates (``contract.missing_steps``).
Topics are relative, as a node names them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from dcsteer_msgs.msg import (
    ActuatorState,
    ChargePumpCommand,
    ClutchCommand,
    ControllerState,
    FailSafeStatus,
    GroundTruth,
    HandwheelState,
    HandwheelTorqueCommand,
    PumpState,
    RearAxleCommand,
    RearAxleState,
    SteeringSetpoint,
    SwashPlateCommand,
    ValveCommand,
    VehicleState,
    YawMomentRequest,
)

#: Rates: once a control step; once every ``graph.vehicle_period_steps``; when the value changes.
PER_STEP = "per_step"
PER_VEHICLE_PERIOD = "per_vehicle_period"
ON_CHANGE = "on_change"
#: Roles, each with its QoS (dcsteer_common.qos.QOS_OF_ROLE).
SENSOR = "sensor"
COMMAND = "command"
STATUS = "status"


@dataclass(frozen=True)
class Stream:
    """A topic of the graph: its message type, role and rate."""

    topic: str
    msg_type: Any
    role: str
    rate: str

    def period_steps(self, vehicle_period_steps: int) -> int:
        """Steps between two messages (1 or the vehicle period); ValueError for an on-change stream."""
        if self.rate == ON_CHANGE:
            raise ValueError(f"/{self.topic} comes on change, not every so many steps")
        return vehicle_period_steps if self.rate == PER_VEHICLE_PERIOD else 1

    def due_at(self, step: int, vehicle_period_steps: int) -> bool:
        """True if the stream carries a message of ``step`` (a slow one at k mod N = 0); ValueError on change."""
        return step % self.period_steps(vehicle_period_steps) == 0

    def applied_late_steps(self, vehicle_period_steps: int) -> int:
        """Steps from a command's stamp to the step the truck applies it: one vehicle period for a command of
        the vehicle's rate (the supervisor's, acted on in the next CAN cycle), else 0."""
        return vehicle_period_steps if self.role == COMMAND and self.rate == PER_VEHICLE_PERIOD else 0


STREAMS: dict[str, Stream] = {s.topic: s for s in (
    Stream("actuator/state", ActuatorState, SENSOR, PER_STEP),
    Stream("pump/state", PumpState, SENSOR, PER_STEP),
    Stream("handwheel/state", HandwheelState, SENSOR, PER_STEP),
    Stream("vehicle/state", VehicleState, SENSOR, PER_VEHICLE_PERIOD),
    Stream("rear_axle/state", RearAxleState, SENSOR, PER_VEHICLE_PERIOD),
    Stream("sim/ground_truth", GroundTruth, SENSOR, PER_VEHICLE_PERIOD),
    Stream("steering/setpoint", SteeringSetpoint, COMMAND, PER_STEP),
    Stream("handwheel/torque_command", HandwheelTorqueCommand, COMMAND, PER_STEP),
    Stream("pump/swash_plate_command", SwashPlateCommand, COMMAND, PER_STEP),
    Stream("steering/controller_state", ControllerState, SENSOR, PER_STEP),
    Stream("pump/valve_command", ValveCommand, COMMAND, PER_STEP),
    Stream("pump/charge_pump_command", ChargePumpCommand, COMMAND, PER_STEP),
    Stream("rear_axle/command", RearAxleCommand, COMMAND, PER_VEHICLE_PERIOD),
    Stream("clutch/command", ClutchCommand, COMMAND, PER_VEHICLE_PERIOD),
    Stream("brake/yaw_request", YawMomentRequest, COMMAND, PER_VEHICLE_PERIOD),
    Stream("failsafe/status", FailSafeStatus, STATUS, ON_CHANGE),
)}


@dataclass(frozen=True)
class NodeStreams:
    """A node's inputs (the name its core reads each under, and the topic) and its output topics."""

    inputs: tuple[tuple[str, str], ...]
    outputs: tuple[str, ...]


#: What a truck's sensors give, from the simulated plant or through the CAN bridge.
TRUCK_SENSORS = ("actuator/state", "pump/state", "handwheel/state", "vehicle/state", "rear_axle/state")
#: The commands a truck takes, by the names ``sim.lockstep_inputs`` uses, from the plant or the bridge.
TRUCK_COMMANDS = (("valve", "pump/valve_command"), ("charge_pump", "pump/charge_pump_command"),
                  ("handwheel_torque", "handwheel/torque_command"), ("rear_axle", "rear_axle/command"),
                  ("clutch", "clutch/command"), ("yaw_request", "brake/yaw_request"))

#: The simulated plant also says the truth (never on a bus).
NODE_STREAMS: dict[str, NodeStreams] = {
    "plant": NodeStreams(TRUCK_COMMANDS, (*TRUCK_SENSORS, "sim/ground_truth")),
    "handwheel_feedback": NodeStreams(
        (("handwheel", "handwheel/state"), ("actuator", "actuator/state"), ("vehicle", "vehicle/state")),
        ("steering/setpoint", "handwheel/torque_command"),
    ),
    "steering_controller": NodeStreams(
        (("setpoint", "steering/setpoint"), ("actuator", "actuator/state"), ("pump", "pump/state")),
        ("pump/swash_plate_command", "steering/controller_state"),
    ),
    "swash_plate_controller": NodeStreams(
        (("command", "pump/swash_plate_command"), ("pump", "pump/state")),
        ("pump/valve_command", "pump/charge_pump_command"),
    ),
    "failsafe_supervisor": NodeStreams(
        (("controller_state", "steering/controller_state"), ("valve", "pump/valve_command"),
         ("pump", "pump/state"), ("setpoint", "steering/setpoint"), ("vehicle", "vehicle/state"),
         ("rear_axle", "rear_axle/state"), ("actuator", "actuator/state")),
        ("rear_axle/command", "clutch/command", "brake/yaw_request", "failsafe/status"),
    ),
}


def _producers() -> dict[str, str]:
    """The node that writes each topic."""
    return {topic: name for name, io in NODE_STREAMS.items() for topic in io.outputs}


def step_order() -> tuple[str, ...]:
    """The nodes in the order one control step computes them: the plant's readings first, then each node
    after every node whose outputs it reads (the plant reads the step's commands only to go to the next)."""
    producer = _producers()
    order = ["plant"]
    waiting = [name for name in NODE_STREAMS if name != "plant"]
    while waiting:
        ready = [n for n in waiting if all(producer[t] in order for _, t in NODE_STREAMS[n].inputs)]
        if not ready:
            raise ValueError(f"nodes {waiting} read each other's outputs in a cycle within one step")
        order += ready
        waiting = [n for n in waiting if n not in ready]
    return tuple(order)


def pacing_input(node: str) -> str:
    """The input that paces ``node`` in real time: of its every-step inputs, one of the node computed last in
    a step (:func:`step_order`; the first listed of that node's), so the node computes once all of a step's
    inputs are in. Paced by an earlier input (the supervisor by the controller state, before the valve
    command) it would compare the step's first messages with the last step's others, and a tap message that
    carries several steps (a chain catching up) leaves those others a stall old."""
    if node not in NODE_STREAMS:
        raise ValueError(f"node {node!r} is none of the graph's ({', '.join(NODE_STREAMS)})")
    order = step_order()
    producer = _producers()
    every_step = [(name, topic) for name, topic in NODE_STREAMS[node].inputs if STREAMS[topic].rate == PER_STEP]
    if not every_step:
        raise ValueError(f"node {node!r} reads no stream of every step: nothing paces it")
    last = max(order.index(producer[topic]) for _, topic in every_step)
    return next(name for name, topic in every_step if order.index(producer[topic]) == last)


def streams_at(rate: str) -> tuple[str, ...]:
    """The topics of one rate, in the order above."""
    return tuple(t for t, s in STREAMS.items() if s.rate == rate)
