"""The simulated truck as a node (executable ``truck_sim``, node ``plant``).

Publishes the plant's side of the contract (actuator, pump and handwheel
state every control step; vehicle, rear axle and ground truth every
``graph.vehicle_period_steps``) and consumes the commands. In lockstep it
owns time: it publishes /clock and the sensors of step k, waits until the
commands stamped k of every stream in ``sim.lockstep_inputs`` are in (at
most ``graph.command_timeout_s`` of wall time, then it holds the last ones
and counts a lost frame, as a bus would), then advances the core. In real
time a wall timer steps it with the latest commands.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rosgraph_msgs.msg import Clock

from dcsteer_common.composition import ComposableNode
from dcsteer_common.diagnostics import ERROR, WARN, Diagnostics
from dcsteer_common.graph import GRAPH_PREFIX, GraphTiming
from dcsteer_common.latency import TimingSamples
from dcsteer_common.lockstep import LockstepProducer, StepInput, StepWait
from dcsteer_common.node_main import end_node, run
from dcsteer_common.parameters import declare
from dcsteer_common.qos import CLOCK_QOS, COMMAND_QOS, SENSOR_QOS
from dcsteer_common.spec import ParameterError, choice, integer, quantity, text
from dcsteer_common.step_inputs import stamp_ns, to_time_msg
from dcsteer_common.streams import PER_VEHICLE_PERIOD, STREAMS, TRUCK_COMMANDS, TRUCK_SENSORS
from dcsteer_msgs.msg import (
    FaultInjection,
    GroundTruth,
)
from dcsteer_plant import driver
from dcsteer_plant.fault_schedule import parse_schedule
from dcsteer_plant.faults import Fault
from dcsteer_plant.parameters import TruckParameters
from dcsteer_plant.truck import Measurements, Truck, TruckCommands

#: Wall time between resends of step 0 while the graph's subscriptions are still matching.
STARTUP_RESEND_S = 0.2
#: Wall time between two progress lines of a lockstep run.
PROGRESS_PERIOD_S = 2.0
#: Wall time given to the last subscriptions to match once every output has one.
SUBSCRIPTION_SETTLE_S = 0.3
#: Real time: steps a late tick makes up at most; a longer stall is dropped (counted as real time lost).
MAX_CATCH_UP_STEPS = 10
#: Wall time between two looks of the lockstep watch (resend, lost command): far below its 0.2 s and 0.5 s.
TICK_S = 0.01
#: Lockstep: steps one callback computes at most, so that a stop signal or a command is seen between them.
MAX_STEPS_PER_CALL = 100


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
    duration_s: float = quantity(0.001, 36000.0, "s", "simulated time after which the node ends (and the run)")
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
    """A command topic of the truck (dcsteer_common.streams.TRUCK_COMMANDS) and how it sets the commands."""

    name: str
    msg_type: Any
    topic: str
    slow: bool  # once per vehicle period (from the supervisor), else every step
    apply: Callable[[TruckCommands, Any], TruckCommands]


#: How each command the truck takes sets its commands.
_APPLY: dict[str, Callable[[TruckCommands, Any], TruckCommands]] = {
    "valve": lambda c, m: replace(c, valve_voltage_v=m.voltage_v),
    "charge_pump": lambda c, m: replace(c, charge_pump_speed_rpm=m.speed_rpm),
    "handwheel_torque": lambda c, m: replace(c, handwheel_torque_command_nm=m.torque_nm),
    "rear_axle": lambda c, m: replace(c, rear_wheel_angle_command_rad=m.angle_rad, rear_axle_active=m.active),
    "clutch": lambda c, m: replace(c, clutch_engaged=m.engaged),
    "yaw_request": lambda c, m: replace(c, yaw_moment_request_nm=m.yaw_moment_nm if m.active else 0.0),
}
COMMAND_STREAMS = tuple(CommandStream(name, STREAMS[topic].msg_type, topic, STREAMS[topic].rate == PER_VEHICLE_PERIOD,
                                      _APPLY[name]) for name, topic in TRUCK_COMMANDS)
#: The truck's sensor topics and their message types.
SENSOR_TOPICS: dict[str, Any] = {topic: STREAMS[topic].msg_type for topic in TRUCK_SENSORS}


class TruckSimNode(ComposableNode):
    """The simulated FL60 on the graph's topics."""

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
        slow_steps = self.timing.vehicle_period_steps
        self.producer: LockstepProducer[Any] = LockstepProducer(
            self.timing.step_ns, [StepInput(s.name, slow_steps if s.slow else 1) for s in waited],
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
        self.total_steps = round(self.sim.duration_s / self.timing.control_period_s)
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
        self.connect_io()
        self.start_stepping()

    def connect_io(self) -> None:
        """The truck's sensors and commands as topics (the CAN-wired truck overrides this)."""
        self.sensor_pubs = {
            topic: self.create_publisher(msg_type, topic, SENSOR_QOS) for topic, msg_type in SENSOR_TOPICS.items()
        }
        for stream in COMMAND_STREAMS:
            self.create_subscription(stream.msg_type, stream.topic, self._receiver(stream), COMMAND_QOS)

    # ---- inputs
    def _receiver(self, stream: CommandStream) -> Callable[[Any], None]:
        def receive(msg: Any) -> None:
            self.offer_command(stream, stamp_ns(msg), msg)

        return receive

    def _on_fault(self, msg: FaultInjection) -> None:
        when = stamp_ns(msg) * 1e-9 or self.truck.time_s
        try:
            self.truck.inject(Fault(msg.kind, msg.target, msg.magnitude, msg.active, when))
        except ValueError as exc:
            self.diagnostics.count("refused fault injection", message=str(exc))

    def commands_for(self, step: int) -> TruckCommands:
        """The truck's commands for ``step``: the step's own where waited for, else the latest."""
        commands = self.truck.commands
        for stream in COMMAND_STREAMS:
            if stream.name in self.producer.waited:
                msg = self.producer.take(stream.name) if step == self.producer.step else None
            else:
                msg = self._latest.get(stream.name)
            if msg is not None:
                commands = stream.apply(commands, msg)
        return commands

    # ---- outputs
    def publish_step(self, stamp: int) -> None:
        """Publish /clock (lockstep) and the sensors of the current state, stamped ``stamp``."""
        stamp_msg = to_time_msg(stamp)
        if self.timing.mode == "lockstep":
            self.clock_pub.publish(Clock(clock=stamp_msg))
        m = self._step_measurement()
        lever = self.truck_params.actuator.piston_per_wheel_m_rad
        slow = self.step % self.timing.vehicle_period_steps == 0
        readings: dict[str, dict[str, Any]] = {
            "actuator/state": m.actuator_fields(lever),
            "pump/state": m.pump_fields(),
            "handwheel/state": m.handwheel_fields(),
        }
        if slow:
            readings["vehicle/state"] = m.vehicle_fields(lever)
            readings["rear_axle/state"] = {"angle_rad": m.rear_wheel_angle_rad, "available": m.rear_axle_available}
        self.send_sensors(stamp_msg, readings)
        if not slow:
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

    def send_sensors(self, stamp_msg: Any, readings: dict[str, dict[str, Any]]) -> None:
        """Publish each topic's reading, stamped ``stamp_msg``."""
        for topic, fields in readings.items():
            msg = SENSOR_TOPICS[topic](**fields)
            msg.header.stamp = stamp_msg
            self.sensor_pubs[topic].publish(msg)

    def _step_measurement(self) -> Measurements:
        """The sensors of the current step, read once: a resent step repeats the same noisy readings."""
        if self._measurement is None or self._measurement[0] != self.step:
            self._measurement = (self.step, self.truck.measure())
        return self._measurement[1]

    def advance(self, commands: TruckCommands) -> None:
        """One control step of the core, counting refused commands."""
        self.truck.step(commands, self.timing.control_period_s)
        if self.truck.rejected_commands != self._rejected_seen:
            self.diagnostics.count("refused command", level=ERROR,
                                   message=f"refused command: {self.truck.last_refusal}; last valid held (valve: 0 V)")
            self._rejected_seen = self.truck.rejected_commands
        self.step += 1

    # ---- stepping (callbacks only: the node runs alone or beside others on one executor)
    def start_stepping(self) -> None:
        """Wait for the graph on a wall-clock timer, then step in the configured mode."""
        self._wall = RosClock(clock_type=ClockType.STEADY_TIME)
        self._wait_until_s = time.monotonic() + self.sim.wait_for_subscribers_s
        self._settle_until_s: float | None = None
        self._next_progress_s = 0.0
        self._ticker = self.create_timer(TICK_S, self._await_graph, clock=self._wall)

    def _await_graph(self) -> None:
        """Hold step 0 until every output has a subscriber, so the recorder misses nothing."""
        now = time.monotonic()
        if self.sim.wait_for_subscribers_s > 0.0 and self._settle_until_s is None:
            outputs = [self.clock_pub, *self.sensor_pubs.values(), self.truth_pub]
            if all(p.get_subscription_count() > 0 for p in outputs) and self.commands_connected():
                self._settle_until_s = now + SUBSCRIPTION_SETTLE_S  # matching of the last ones completes
            elif now >= self._wait_until_s:
                lonely = [p.topic_name for p in outputs if p.get_subscription_count() == 0]
                lonely += [] if self.commands_connected() else ["the command bus"]
                self.diagnostics.count(f"started without subscribers on {', '.join(lonely)}", level=WARN)
                self._settle_until_s = now
            else:
                return
        if self._settle_until_s is not None and now < self._settle_until_s:
            return
        self.destroy_timer(self._ticker)
        self._next_progress_s = now + PROGRESS_PERIOD_S
        if self.timing.mode == "lockstep":
            self.publish_step(0)
            self.producer.published(now)
            self._ticker = self.create_timer(TICK_S, self._watch_lockstep, clock=self._wall)
        else:
            self._realtime_start_s = now
            self._ticker = self.create_timer(self.timing.control_period_s, self._realtime_step, clock=self._wall)

    def commands_connected(self) -> bool:
        """True when commands can reach the truck: on topics always (the CAN-wired truck overrides this)."""
        return True

    def offer_command(self, stream: CommandStream, stamp: int, msg: Any) -> None:
        """A command of ``stream`` stamped ``stamp``: kept for its step; lockstep steps on once all are in."""
        self._latest[stream.name] = msg
        if stream.name == "valve" and self.timing.mode == "realtime" and stamp:
            self.valve_latency.add(time.time_ns() - stamp)  # stamped with the sensors' wall time it answers
        if stream.name not in self.producer.waited:
            return
        try:
            self.producer.offer(stream.name, stamp, msg)
        except ValueError:
            self.diagnostics.count(f"off-step stamp on {stream.topic}")
            return
        self.step_while_complete()

    def step_while_complete(self) -> None:
        """Lockstep: advance through the steps whose commands are all in, at most MAX_STEPS_PER_CALL of
        them (a graph whose waited streams are all lost leaves every step complete: the watch goes on)."""
        if not self.producer.started:
            return
        for _ in range(MAX_STEPS_PER_CALL):
            if not self.producer.complete():
                break
            if self.step >= self.total_steps:
                self.finish_lockstep()
                return
            self.advance(self.commands_for(self.step))
            self.producer.advance(time.monotonic())
            self.publish_step(self.step * self.timing.step_ns)
        self._progress()

    def _watch_lockstep(self) -> None:
        """Wall-clock watch of a waiting step: resend step 0, give up at start, hold a lost command; step on
        where a call stopped at MAX_STEPS_PER_CALL."""
        now = time.monotonic()
        if self.producer.started and self.producer.complete():
            self.step_while_complete()
            return
        action = self.producer.poll(now)
        if action == StepWait.RESEND:
            self.publish_step(0)  # subscriptions may still be matching: say step 0 again
            self.producer.published(now)
        elif action == StepWait.STARTUP_TIMEOUT:
            silent = ", ".join(self.waited_topics(self.producer.missing()))
            message = f"no answer to step 0 on {silent} after {self.sim.startup_timeout_s:g} s"
            self.diagnostics.count("startup timeout", level=ERROR, message=message)
            self.diagnostics.publish()
            self.get_logger().error(message)
            self.destroy_timer(self._ticker)
            end_node(self, 4)
        elif action == StepWait.HOLD:
            if self.step >= self.total_steps:
                self.finish_lockstep()
                return
            self.advance(self.commands_for(self.step))
            lost = ", ".join(self.producer.hold(now))
            # Held as a bus holds a silent node's last frame; not waited for again until it speaks.
            self.diagnostics.count(f"command timeout ({lost}); last held, not waited for until it comes again",
                                   level=WARN)
            self.publish_step(self.step * self.timing.step_ns)
            self.step_while_complete()

    def waited_topics(self, names: list[str]) -> list[str]:
        """The topics of the command streams ``names``."""
        by_name = {s.name: s.topic for s in COMMAND_STREAMS}
        return [by_name[n] for n in names]

    def _progress(self) -> None:
        now = time.monotonic()
        if now >= self._next_progress_s:
            self.get_logger().info(f"simulated {self.step * self.timing.control_period_s:.1f} of "
                                   f"{self.sim.duration_s:g} s")
            self._next_progress_s = now + PROGRESS_PERIOD_S

    def finish_lockstep(self) -> None:
        """The duration is simulated (and its last step answered, or given up): report and end."""
        self.destroy_timer(self._ticker)
        simulated_s = self.step * self.timing.control_period_s
        wall_s = self.producer.elapsed_s(time.monotonic())
        self.diagnostics.set_value("lockstep real-time factor", f"{simulated_s / wall_s:.3f}")
        self.get_logger().info(f"simulated {simulated_s:.3f} s in {wall_s:.3f} s of wall time "
                               f"(real-time factor {simulated_s / wall_s:.3f})")
        self.diagnostics.publish()
        end_node(self)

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
        while self.step < min(due, self.total_steps):
            late_s = time.monotonic() - (self._realtime_start_s + self.step * period)
            self.step_lateness.add(max(0, int(late_s * 1e9)))
            if late_s > period:
                self.overruns += 1
            self.advance(self.commands_for(self.step))
            self.publish_step(self.get_clock().now().nanoseconds)
        self.diagnostics.set_value("overruns", self.overruns + self.dropped_steps)
        if self.step >= self.total_steps:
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


#: The class a process that hosts several nodes builds (dcsteer_tools.container).
NODE_CLASS = TruckSimNode


def main(args: list[str] | None = None) -> int:
    """Entry point of ``truck_sim``: simulates ``sim.duration_s``, then ends."""
    return run(TruckSimNode, args)
