"""The simulated truck as a node (executable ``truck_sim``, node ``plant``).

Publishes the plant's side of the contract (actuator, pump and handwheel
state every control step; vehicle, rear axle and ground truth every
``graph.vehicle_period_steps``) and consumes the commands. In lockstep it
owns time: it publishes /clock and the sensors of step k, waits until the
commands of every stream in ``sim.lockstep_inputs`` it applies at step k
are in (stamped k; the supervisor's stamped a vehicle period earlier,
``Stream.applied_late_steps``; at most ``graph.command_timeout_s`` of wall
time, then it holds the last ones and counts a lost frame, as a bus
would), then advances the core. In real
time a wall timer steps it with the latest commands.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from rosgraph_msgs.msg import Clock

from dcsteer_common.diagnostics import ERROR, WARN, Diagnostics
from dcsteer_common.graph import GRAPH_PREFIX, GraphTiming
from dcsteer_common.latency import TimingSamples
from dcsteer_common.lockstep import LockstepProducer, StepInput
from dcsteer_common.lockstep_node import STARTUP_RESEND_S, LockstepProducerNode
from dcsteer_common.node_main import end_node, run
from dcsteer_common.parameters import declare
from dcsteer_common.qos import CLOCK_QOS, COMMAND_QOS, SENSOR_QOS
from dcsteer_common.spec import ParameterError, choice, integer, quantity, text
from dcsteer_common.step_inputs import stamp_ns, to_time_msg
from dcsteer_common.streams import NODE_STREAMS, STREAMS, TRUCK_COMMANDS, TRUCK_SENSORS
from dcsteer_msgs.msg import (
    FaultInjection,
    GroundTruth,
)
from dcsteer_plant import driver
from dcsteer_plant.fault_schedule import parse_schedule
from dcsteer_plant.faults import Fault
from dcsteer_plant.front_silence import FrontSilenceParameters, graph_front_silence, report_silence
from dcsteer_plant.truck import Measurements, Truck, TruckCommands
from dcsteer_plant.truck_io import PARKED_VALVE, apply_commands, readings, sensor_topics_at
from dcsteer_plant.truck_parameters import TruckParameters

#: Real time: steps a late tick makes up at most; a longer stall is dropped (counted as real time lost).
MAX_CATCH_UP_STEPS = 10


@dataclass(frozen=True)
class SimulationParameters:
    """The run: scenario, seed, duration, scheduled faults (prefix ``sim.``)."""

    scenario: str = choice(driver.KINDS, "what the simulated driver does")
    speed_m_s: float = quantity(0.0, 35.0, "m/s", "truck speed")
    engine_speed_rpm: float = quantity(0.0, 3000.0, "rev/min", "engine speed (drives the pump)")
    path_size_m: float = quantity(0.0, 500.0, "m", "lane offset of the lane change, loop radius of the figure 8")
    amplitude_rad: float = quantity(0.0, 20.0, "rad", "handwheel amplitude of the open-loop profiles")
    frequency_hz: float = quantity(0.0, 10.0, "Hz", "handwheel frequency of the open-loop profiles")
    seed: int = integer(0, 2**31 - 1, "1", "seed of the sensor noise")
    duration_s: float = quantity(0.001, 36000.0, "s", "simulated time after which the node ends (and the run); "
                                 "earlier if the truck stands on the fail-safe's stop request")
    faults: str = text("scheduled faults, KIND[:TARGET[:MAGNITUDE]]@SECONDS separated by ';'")
    wait_for_subscribers_s: float = quantity(
        0.0,
        600.0,
        "s",
        "wait up to this long until every output topic has a subscriber (the recorder) "
        "and the commands can reach the truck, before step 0; 0: do not wait",
    )
    startup_timeout_s: float = quantity(0.5, 600.0, "s", "lockstep: wall time the graph has to answer step 0 "
                                        "before the run ends with an error naming the silent streams")
    lockstep_inputs: str = text(
        "command streams waited for each step: " + ", ".join(name for name, _ in TRUCK_COMMANDS)
    )


@dataclass(frozen=True)
class CommandStream:
    """A command topic of the truck (dcsteer_common.streams.TRUCK_COMMANDS; what it sets: truck_io.APPLY)."""

    name: str
    msg_type: Any
    topic: str

    def step_input(self, vehicle_period_steps: int) -> StepInput:
        """What lockstep waits for of the stream: its period, and the steps the truck applies it after."""
        stream = STREAMS[self.topic]
        return StepInput(self.name, stream.period_steps(vehicle_period_steps),
                         stream.applied_late_steps(vehicle_period_steps))


COMMAND_STREAMS = tuple(CommandStream(name, STREAMS[topic].msg_type, topic) for name, topic in TRUCK_COMMANDS)
#: The truck's sensor topics and their message types.
SENSOR_TOPICS: dict[str, Any] = {topic: STREAMS[topic].msg_type for topic in TRUCK_SENSORS}


class TruckTransport(Protocol):
    """How the truck's sensors leave it and its commands reach it: its hardware interface, as ros2_control
    splits one from its controller (``write`` the state out, ``read`` the commands in).

    Built with the node (``TruckSimNode.transport_class``); it hands each command to ``node.offer_command(stream,
    stamp_ns, msg)``, or ``node.hold_command(name, msg)`` for one that answers no step (a watchdog's safe
    value). The simulated truck on topics, the simulated truck on its CAN bus and the real truck behind the
    CAN bridge are then three transports of one contract.
    """

    def outputs(self) -> list[Any]:
        """The publishers whose readers step 0 waits for."""
        ...

    def connected(self) -> bool:
        """True when commands can reach the truck."""
        ...

    def write(self, step: int, stamp_msg: Any, readings: dict[str, dict[str, Any]]) -> None:
        """Send each topic's reading of ``step``, stamped ``stamp_msg``."""
        ...

    def read(self) -> None:
        """Real time, before a step: take in what came since the last one."""
        ...

    def close(self) -> None:
        """Stop: the node is going."""
        ...


class TopicTransport:
    """The truck on the graph's topics: a publisher per sensor topic, a subscription per command stream.

    It stands for the CAN bridge and the truck's I/O module in one, so it parks a lost front's valve as
    they do (:mod:`dcsteer_plant.front_silence`).
    """

    def __init__(self, node: TruckSimNode) -> None:
        self.sensor_pubs = {
            topic: node.create_publisher(msg_type, topic, SENSOR_QOS) for topic, msg_type in SENSOR_TOPICS.items()
        }
        self.front_silence = graph_front_silence(declare(node, FrontSilenceParameters, "front_silence."), node.timing)
        for stream in COMMAND_STREAMS:
            node.create_subscription(stream.msg_type, stream.topic, self._receiver(node, stream), COMMAND_QOS)

    def _receiver(self, node: TruckSimNode, stream: CommandStream) -> Callable[[Any], None]:
        from_supervisor = stream.topic in NODE_STREAMS["failsafe_supervisor"].outputs

        def receive(msg: Any) -> None:
            stamp = stamp_ns(msg)
            if from_supervisor:
                self.front_silence.on_supervisor_command(stream.topic, stamp, msg)
            if stream.name == "valve":
                allowed, event = self.front_silence.allows(stamp)
                report_silence(node.diagnostics, node.get_logger(), WARN, allowed, event)
                if not allowed:
                    msg = PARKED_VALVE
            node.offer_command(stream, stamp, msg)

        return receive

    def outputs(self) -> list[Any]:
        return list(self.sensor_pubs.values())

    def connected(self) -> bool:
        return True

    def write(self, step: int, stamp_msg: Any, readings: dict[str, dict[str, Any]]) -> None:
        for topic, fields in readings.items():
            msg = SENSOR_TOPICS[topic](**fields)
            msg.header.stamp = stamp_msg
            self.sensor_pubs[topic].publish(msg)

    def read(self) -> None:
        """Topics deliver on their own."""

    def close(self) -> None:
        """The node's publishers and subscriptions go with it."""


class TruckSimNode(LockstepProducerNode):
    """The simulated FL60 on the graph's topics (or, with another ``transport``, on a CAN bus)."""

    held_answer_is = "command"
    #: The truck's I/O, built with the node.
    transport_class: Callable[[TruckSimNode], TruckTransport] = TopicTransport

    def __init__(self, **node_options: Any) -> None:
        super().__init__("plant", **node_options)
        self.timing = declare(self, GraphTiming, GRAPH_PREFIX)
        self.sim = declare(self, SimulationParameters, "sim.")
        self.truck_params = declare(self, TruckParameters)
        try:
            scheduled = parse_schedule(self.sim.faults)
        except ValueError as exc:
            raise ParameterError(f"parameter 'sim.faults': {exc}") from None
        names = [n.strip() for n in self.sim.lockstep_inputs.split(",") if n.strip()]
        known = {s.name: s for s in COMMAND_STREAMS}
        unknown = [n for n in names if n not in known]
        if unknown:
            raise ParameterError(
                f"parameter 'sim.lockstep_inputs' names {', '.join(unknown)}; allowed: {', '.join(known)}"
            )
        # Real time takes the latest command of every stream; only lockstep waits.
        waited = [known[n] for n in names] if self.timing.mode == "lockstep" else []
        self.producer: LockstepProducer[Any] = LockstepProducer(
            self.timing.step_ns, [s.step_input(self.timing.vehicle_period_steps) for s in waited],
            command_timeout_s=self.timing.command_timeout_s, startup_timeout_s=self.sim.startup_timeout_s,
            resend_s=STARTUP_RESEND_S)
        scenario = driver.Scenario(
            self.sim.scenario,
            self.sim.speed_m_s,
            self.sim.engine_speed_rpm,
            self.sim.path_size_m,
            self.sim.amplitude_rad,
            self.sim.frequency_hz,
        )
        try:
            scenario.check()
        except ValueError as exc:
            raise ParameterError(f"parameters 'sim.*': {exc}") from None
        self.truck = Truck(self.truck_params, scenario, self.sim.seed)
        for fault in scheduled:
            self.truck.inject(fault)
        self.diagnostics = Diagnostics(self)
        self.step = 0
        self.end_step = round(self.sim.duration_s / self.timing.control_period_s)
        self._latest: dict[str, Any] = {}
        self.overruns = 0  # real time: steps begun more than a period late
        self.dropped_steps = 0  # real time: steps of a stall too long to make up, never computed
        # Real time: a valve command's arrival after the sensors it answers, and each step's lateness.
        self.valve_latency = TimingSamples()
        self.step_lateness = TimingSamples()
        self._rejected_seen = 0
        self._measurement: tuple[int, Measurements] | None = None

        self.clock_pub = self.create_publisher(Clock, "/clock", CLOCK_QOS)
        self.truth_pub = self.create_publisher(GroundTruth, "sim/ground_truth", SENSOR_QOS)
        self.create_subscription(FaultInjection, "sim/fault", self._on_fault, COMMAND_QOS)
        self.transport = type(self).transport_class(self)
        self.await_graph(self.sim.wait_for_subscribers_s)

    # ---- inputs
    def _on_fault(self, msg: FaultInjection) -> None:
        when = stamp_ns(msg) * 1e-9 or self.truck.time_s
        try:
            self.truck.inject(Fault(msg.kind, msg.target, msg.magnitude, msg.active, when))
        except ValueError as exc:
            self.diagnostics.count("refused fault injection", message=str(exc))

    def commands_for(self, step: int) -> TruckCommands:
        """The truck's commands for ``step``: the step's own where waited for, else the latest (in real time
        what the transport took in since the last step)."""
        if self.timing.mode == "realtime":
            self.transport.read()
        waited, current = self.producer.waited, step == self.producer.step
        return apply_commands(self.truck.commands, {
            s.name: (self.producer.take(s.name) if current else None) if s.name in waited else self._latest.get(s.name)
            for s in COMMAND_STREAMS})

    # ---- outputs
    def publish_step(self, stamp: int) -> None:
        """Publish /clock (lockstep) and the sensors of the current state, stamped ``stamp``."""
        stamp_msg = to_time_msg(stamp)
        if self.timing.mode == "lockstep":
            self.clock_pub.publish(Clock(clock=stamp_msg))
        lever_m_rad = self.truck_params.actuator.piston_per_wheel_m_rad
        topics = sensor_topics_at(self.step, self.timing.vehicle_period_steps)
        self.transport.write(self.step, stamp_msg, readings(self._step_measurement(), lever_m_rad, topics))
        if not STREAMS["sim/ground_truth"].due_at(self.step, self.timing.vehicle_period_steps):
            return
        s = self.truck.true_state()
        truth = GroundTruth(
            x_m=s.x_m,
            y_m=s.y_m,
            heading_rad=s.heading_rad,
            speed_m_s=s.speed_m_s,
            lateral_velocity_m_s=s.lateral_velocity_m_s,
            yaw_rate_rad_s=s.yaw_rate_rad_s,
            front_wheel_angle_rad=s.front_wheel_angle_rad,
            rear_wheel_angle_rad=s.rear_wheel_angle_rad,
            piston_position_m=s.piston_position_m,
            piston_velocity_m_s=s.piston_velocity_m_s,
            beta=s.beta,
            pressure_a_pa=s.pressure_a_pa,
            pressure_b_pa=s.pressure_b_pa,
        )
        truth.header.stamp = stamp_msg
        self.truth_pub.publish(truth)
        self.diagnostics.set_value("sim time s", f"{s.time_s:.3f}")
        self.diagnostics.set_value("active faults", ",".join(s.active_faults) or "none")

    def _step_measurement(self) -> Measurements:
        """The sensors of the current step, read once: a resent step repeats the same noisy readings."""
        if self._measurement is None or self._measurement[0] != self.step:
            self._measurement = (self.step, self.truck.measure())
        return self._measurement[1]

    def advance(self, commands: TruckCommands) -> None:
        """One control step of the core, counting refused commands; the run ends early once the truck stands
        on the fail-safe's stop request (SAFE_STOP and standstill: nothing is left to simulate)."""
        self.truck.step(commands, self.timing.control_period_s)
        if self.truck.rejected_commands != self._rejected_seen:
            self.diagnostics.count(
                "refused command", level=ERROR,
                message=f"refused command: {self.truck.last_refusal}; last valid held (valve: parked)")
            self._rejected_seen = self.truck.rejected_commands
        self.step += 1
        if self.truck.stands_braked and self.step < self.end_step:
            self.end_step = self.step
            message = f"the truck stands on the fail-safe's stop request at {self.truck.time_s:.3f} s: the run ends"
            self.diagnostics.set_value("ended", message)
            self.get_logger().warning(message)

    # ---- stepping (callbacks only: the node runs alone or beside others on one executor)
    def on_graph_connected(self, now_s: float) -> None:
        """Lockstep begins, or the wall-clock timer of real time."""
        if self.timing.mode == "lockstep":
            super().on_graph_connected(now_s)
            return
        self._realtime_start_s = now_s
        self._ticker = self.create_timer(self.timing.control_period_s, self._realtime_step, clock=self._wall_clock)

    def lockstep_unconnected(self) -> list[str]:
        """Outputs nobody reads yet, and the command bus while the bridge is not on it."""
        outputs = [self.clock_pub, *self.transport.outputs(), self.truth_pub]
        lonely = [p.topic_name for p in outputs if p.get_subscription_count() == 0]
        lacking = [f"subscribers on {', '.join(lonely)}"] if lonely else []
        return lacking + ([] if self.transport.connected() else ["the command bus"])

    def hold_command(self, name: str, msg: Any) -> None:
        """The latest command of stream ``name``, answering no step (a watchdog's safe value, or a lockstep
        command whose step is unknown)."""
        self._latest[name] = msg

    def waits_for(self, name: str) -> bool:
        """True when lockstep waits for stream ``name`` at every step."""
        return name in self.producer.waited

    def offer_command(self, stream: CommandStream, stamp: int, msg: Any) -> None:
        """A command of ``stream`` stamped ``stamp``: kept for its step; lockstep steps on once all are in."""
        self._latest[stream.name] = msg
        if stream.name == "valve" and self.timing.mode == "realtime" and stamp:
            self.valve_latency.add(time.time_ns() - stamp)  # stamped with the sensors' wall time it answers
        if stream.name in self.producer.waited:
            self.offer_answer(stream.name, stamp, msg)

    def publish_lockstep_step(self, step: int) -> None:
        """The sensors of ``step`` (the truck is at it), stamped with its simulated time."""
        self.publish_step(step * self.timing.step_ns)

    def compute_lockstep_step(self, step: int) -> None:
        """The truck goes on with the step's commands."""
        self.advance(self.commands_for(step))

    def lockstep_topics(self, names: list[str]) -> list[str]:
        """The topics of the command streams ``names``."""
        by_name = {s.name: s.topic for s in COMMAND_STREAMS}
        return [by_name[n] for n in names]

    def lockstep_progress(self) -> str:
        """Simulated seconds so far."""
        return f"simulated {self.step * self.timing.control_period_s:.1f} of {self.sim.duration_s:g} s"

    def lockstep_finished(self, wall_s: float) -> None:
        """The duration is simulated (and its last step answered, or given up): the real-time factor."""
        simulated_s = self.step * self.timing.control_period_s
        self.diagnostics.set_value("lockstep real-time factor", f"{simulated_s / wall_s:.3f}")
        self.get_logger().info(f"simulated {simulated_s:.3f} s in {wall_s:.3f} s of wall time "
                               f"(real-time factor {simulated_s / wall_s:.3f})")

    def _realtime_step(self) -> None:
        """The steps due on the wall clock, with the latest commands.

        Step k is due ``k`` periods after the start; a step begun more than a
        period after it was due is an overrun. A tick the timer skipped is
        made up in the next one (the truck keeps the wall clock's time), up to
        MAX_CATCH_UP_STEPS; beyond that the backlog is dropped and counted as
        real time lost.
        """
        period = self.timing.control_period_s
        now = time.monotonic()
        due = int((now - self._realtime_start_s) / period) + 1
        if due - self.step > MAX_CATCH_UP_STEPS:
            self.diagnostics.count("overrun: real time lost", level=WARN)
            self.dropped_steps += due - self.step - 1
            self._realtime_start_s = now - self.step * period
            due = self.step + 1
        while self.step < min(due, self.end_step):
            late_s = time.monotonic() - (self._realtime_start_s + self.step * period)
            self.step_lateness.add(max(0, int(late_s * 1e9)))
            if late_s > period:
                self.overruns += 1
            self.advance(self.commands_for(self.step))
            self.publish_step(self.get_clock().now().nanoseconds)
        self.diagnostics.set_value("overruns", self.overruns + self.dropped_steps)
        if self.step >= self.end_step:
            self.destroy_timer(self._ticker)
            self.report_realtime()
            end_node(self)

    def report_realtime(self) -> None:
        """Log the real-time figures of the run (the bench reads them): overruns (late steps and dropped
        ones), lateness, valve latency."""
        figures = {"steps": self.step, "dropped_steps": self.dropped_steps,
                   "overruns": self.overruns + self.dropped_steps, "step_lateness": self.step_lateness.summary(),
                   "sensor_to_valve": self.valve_latency.summary()}
        self.get_logger().info(f"real-time figures {json.dumps(figures)}")


    def destroy_node(self) -> None:
        """Close the transport before the node goes."""
        self.transport.close()
        super().destroy_node()


#: The class a process that hosts several nodes builds (dcsteer_bringup.container).
NODE_CLASS = TruckSimNode


def main(args: list[str] | None = None) -> int:
    """Entry point of ``truck_sim``: simulates ``sim.duration_s``, then ends."""
    return run(TruckSimNode, args)
