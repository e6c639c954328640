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

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from rclpy.executors import Executor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from dcsteer_common.diagnostics import ERROR, WARN, Diagnostics
from dcsteer_common.graph import GRAPH_PREFIX, GraphTiming
from dcsteer_common.node_main import make_executor, run, running
from dcsteer_common.parameters import declare
from dcsteer_common.qos import CLOCK_QOS, COMMAND_QOS, SENSOR_QOS
from dcsteer_common.spec import ParameterError, choice, integer, quantity, text
from dcsteer_common.step_inputs import stamp_ns, to_time_msg
from dcsteer_msgs.msg import (
    ActuatorState,
    ChargePumpCommand,
    ClutchCommand,
    FaultInjection,
    GroundTruth,
    HandwheelState,
    HandwheelTorqueCommand,
    PumpState,
    RearAxleCommand,
    RearAxleState,
    ValveCommand,
    VehicleState,
    YawMomentRequest,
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
        "command streams waited for each step: "
        + ", ".join(("valve", "charge_pump", "handwheel_torque", "rear_axle", "clutch", "yaw_request"))
    )


@dataclass(frozen=True)
class CommandStream:
    """A command topic of the plant and how its message sets the truck's commands."""

    name: str
    msg_type: Any
    topic: str
    slow: bool  # once per vehicle period (from the supervisor), else every step
    apply: Callable[[TruckCommands, Any], TruckCommands]


COMMAND_STREAMS = (
    CommandStream(
        "valve", ValveCommand, "pump/valve_command", False, lambda c, m: replace(c, valve_voltage_v=m.voltage_v)
    ),
    CommandStream(
        "charge_pump",
        ChargePumpCommand,
        "pump/charge_pump_command",
        False,
        lambda c, m: replace(c, charge_pump_speed_rpm=m.speed_rpm),
    ),
    CommandStream(
        "handwheel_torque",
        HandwheelTorqueCommand,
        "handwheel/torque_command",
        False,
        lambda c, m: replace(c, handwheel_torque_command_nm=m.torque_nm),
    ),
    CommandStream(
        "rear_axle",
        RearAxleCommand,
        "rear_axle/command",
        True,
        lambda c, m: replace(c, rear_wheel_angle_command_rad=m.angle_rad, rear_axle_active=m.active),
    ),
    CommandStream("clutch", ClutchCommand, "clutch/command", True, lambda c, m: replace(c, clutch_engaged=m.engaged)),
    CommandStream(
        "yaw_request",
        YawMomentRequest,
        "brake/yaw_request",
        True,
        lambda c, m: replace(c, yaw_moment_request_nm=m.yaw_moment_nm if m.active else 0.0),
    ),
)


#: The truck's sensor topics and their message types.
SENSOR_TOPICS: dict[str, Any] = {
    "actuator/state": ActuatorState,
    "pump/state": PumpState,
    "handwheel/state": HandwheelState,
    "vehicle/state": VehicleState,
    "rear_axle/state": RearAxleState,
}


class TruckSimNode(Node):
    """The simulated FL60 on the graph's topics."""

    def __init__(self) -> None:
        super().__init__("plant")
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
        self.waited = [known[n] for n in names] if self.timing.mode == "lockstep" else []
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
        self._by_step: dict[str, dict[int, Any]] = {s.name: {} for s in self.waited}
        self._rejected_seen = 0
        self._measurement: tuple[int, Measurements] | None = None

        self.clock_pub = self.create_publisher(Clock, "/clock", CLOCK_QOS)
        self.truth_pub = self.create_publisher(GroundTruth, "sim/ground_truth", SENSOR_QOS)
        self.create_subscription(FaultInjection, "sim/fault", self._on_fault, COMMAND_QOS)
        self.connect_io()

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
            stamp = stamp_ns(msg)
            if stream.name in self._by_step:
                step, remainder = divmod(stamp, self.timing.step_ns)
                if remainder:
                    self.diagnostics.count(f"off-step stamp on {stream.topic}")
                    return
                self._by_step[stream.name][step] = msg
            self._latest[stream.name] = msg

        return receive

    def _on_fault(self, msg: FaultInjection) -> None:
        when = stamp_ns(msg) * 1e-9 or self.truck.time_s
        try:
            self.truck.inject(Fault(msg.kind, msg.target, msg.magnitude, msg.active, when))
        except ValueError as exc:
            self.diagnostics.count("refused fault injection", message=str(exc))

    def _due(self, stream: CommandStream, step: int) -> bool:
        return not stream.slow or step % self.timing.vehicle_period_steps == 0

    def commands_complete(self, step: int) -> bool:
        """True when every waited stream due at ``step`` has its command of ``step``."""
        return all(step in self._by_step[s.name] for s in self.waited if self._due(s, step))

    def commands_for(self, step: int) -> TruckCommands:
        """The truck's commands for ``step``: the step's own where waited for, else the latest."""
        commands = self.truck.commands
        for stream in COMMAND_STREAMS:
            buffer = self._by_step.get(stream.name)
            msg = buffer.pop(step, None) if buffer is not None else self._latest.get(stream.name)
            if buffer is not None:
                for old in [s for s in buffer if s < step]:
                    del buffer[old]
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

    # ---- loops
    def run_lockstep(self) -> None:
        """Step the truck in lockstep with the controllers until the duration is simulated."""
        executor = make_executor(self)
        step_ns = self.timing.step_ns
        self.wait_for_subscribers(executor)
        self.publish_step(0)
        started = time.monotonic()
        next_resend = started + STARTUP_RESEND_S
        next_progress = started + PROGRESS_PERIOD_S
        while running(self) and self.step < self.total_steps:
            deadline = time.monotonic() + self.timing.command_timeout_s
            while not self.commands_complete(self.step):
                if not running(self):
                    return
                now = time.monotonic()
                if self.step == 0 and now - started > self.sim.startup_timeout_s:
                    silent = [s.topic for s in self.waited if 0 not in self._by_step[s.name]]
                    message = f"no answer to step 0 on {', '.join(silent)} after {self.sim.startup_timeout_s:g} s"
                    self.diagnostics.count("startup timeout", level=ERROR, message=message)
                    self.diagnostics.publish()
                    self.get_logger().error(message)
                    raise SystemExit(4)
                if self.step == 0 and now >= next_resend:
                    self.publish_step(0)  # subscriptions may still be matching: say step 0 again
                    next_resend = now + STARTUP_RESEND_S
                    deadline = now + self.timing.command_timeout_s
                if now >= deadline and self.step > 0:
                    missing = [s.name for s in self.waited if self.step not in self._by_step[s.name]]
                    self.diagnostics.count(f"command timeout ({', '.join(missing)}); last held", level=WARN)
                    break
                self.wait_for_input(executor, 0.001)
            self.advance(self.commands_for(self.step))
            self.publish_step(self.step * step_ns)
            executor.spin_once(timeout_sec=0.0)
            if time.monotonic() >= next_progress:
                self.get_logger().info(f"simulated {self.step * self.timing.control_period_s:.1f} of "
                                       f"{self.sim.duration_s:g} s")
                next_progress += PROGRESS_PERIOD_S
        # The answer to the last step is part of the run: wait for it so every run ends alike.
        deadline = time.monotonic() + self.timing.command_timeout_s
        while not self.commands_complete(self.step) and time.monotonic() < deadline and running(self):
            self.wait_for_input(executor, 0.001)
        simulated_s = self.step * self.timing.control_period_s
        wall_s = time.monotonic() - started
        self.diagnostics.set_value("lockstep real-time factor", f"{simulated_s / wall_s:.3f}")
        self.get_logger().info(f"simulated {simulated_s:.3f} s in {wall_s:.3f} s of wall time "
                               f"(real-time factor {simulated_s / wall_s:.3f})")
        self.diagnostics.publish()

    def wait_for_subscribers(self, executor: Executor) -> None:
        """Hold step 0 until every output has a subscriber, so the recorder misses nothing."""
        if self.sim.wait_for_subscribers_s <= 0.0:
            return
        outputs = [self.clock_pub, *self.sensor_pubs.values(), self.truth_pub]
        deadline = time.monotonic() + self.sim.wait_for_subscribers_s
        while running(self) and time.monotonic() < deadline:
            if all(p.get_subscription_count() > 0 for p in outputs) and self.commands_connected():
                settled = time.monotonic() + SUBSCRIPTION_SETTLE_S  # matching of the last ones completes
                while time.monotonic() < settled:
                    executor.spin_once(timeout_sec=0.01)
                return
            executor.spin_once(timeout_sec=0.05)
        lonely = [p.topic_name for p in outputs if p.get_subscription_count() == 0]
        lonely += [] if self.commands_connected() else ["the command bus"]
        self.diagnostics.count(f"started without subscribers on {', '.join(lonely)}", level=WARN)

    def wait_for_input(self, executor: Executor, timeout_s: float) -> None:
        """Take what came for the step, waiting up to ``timeout_s`` for the first of it."""
        executor.spin_once(timeout_sec=timeout_s)

    def commands_connected(self) -> bool:
        """True when commands can reach the truck: on topics always (the CAN-wired truck overrides this)."""
        return True

    def run_realtime(self) -> None:
        """Step the truck on a wall-clock timer with the latest commands until the duration."""
        executor = make_executor(self)
        self.wait_for_subscribers(executor)
        start = time.monotonic()
        period = self.timing.control_period_s
        while running(self) and self.step < self.total_steps:
            self.advance(self.commands_for(self.step))
            self.publish_step(self.get_clock().now().nanoseconds)
            due = start + self.step * period
            while (remaining := due - time.monotonic()) > 0:
                executor.spin_once(timeout_sec=remaining)
            if time.monotonic() - due > 10 * period:
                self.diagnostics.count("overrun: real time lost", level=WARN)
                start = time.monotonic() - self.step * period

    def run(self) -> None:
        """Run in the configured mode."""
        if self.timing.mode == "lockstep":
            self.run_lockstep()
        else:
            self.run_realtime()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``truck_sim``: simulates ``sim.duration_s``, then ends."""
    return run(TruckSimNode, args, body=lambda node: node.run())
