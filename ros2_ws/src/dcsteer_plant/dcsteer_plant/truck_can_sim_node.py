"""The simulated truck wired to a CAN bus (executable ``truck_can_sim``, node ``plant``).

The same truck as :mod:`dcsteer_plant.truck_sim_node` with another transport
(:class:`CanTruckTransport`), seen from the bus:
its I/O module, brake and engine controllers and rear-axle controller send
the sensor frames of dcsteer.dbc at their cycle times and take the command
frames. It serves the bus itself, on 127.0.0.1 (:class:`BusServer`), so the
CAN bridge connects to it as it would to the truck's SocketCAN. Ground
truth, fault injection and diagnostics stay on ROS topics: they are the
simulation's, not the truck's.

In real time a command frame missing for ``can_server.command_timeout_cycles``
cycle times falls back to its safe value, as an I/O module's watchdog does:
the valve is parked (the plate held at neutral,
:data:`dcsteer_plant.truck_io.PARKED_VALVE`), the others take their
signals' start values. A command whose values are "not available" is taken
for none at all and gets the same safe value. In lockstep the truck sends a SimulationStep frame
(simulation only) before each step's sensor frames and waits, as with
topics, until the command frames of that step are in (the bridge names each
command's step in a SimulationCommandStep frame before it); a lost one is
held and counted. Frames are read by the CAN bridge's own receive core
(:class:`dcsteer_plant.can_receive.CanReceiver`), the other way: a refused
frame is counted under its reason and dropped.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from types import SimpleNamespace
from typing import Any

import can

from dcsteer_common.diagnostics import WARN
from dcsteer_common.node_main import run
from dcsteer_common.parameters import declare
from dcsteer_common.spec import ParameterError
from dcsteer_common.streams import STREAMS
from dcsteer_plant.can_bus import (
    BusServer,
    SimulatedBusParameters,
    close_bus,
    to_frame,
    to_message,
)
from dcsteer_plant.can_codec import (
    SIMULATION_STEP,
    STEERING_TO_TRUCK,
    TRUCK_TO_STEERING,
    CanCodec,
    FrameError,
    default_dbc_path,
)
from dcsteer_plant.can_receive import ACCEPTED, CanReceiver
from dcsteer_plant.truck_io import PARKED_VALVE
from dcsteer_plant.truck_sim_node import COMMAND_STREAMS, TruckSimNode

#: How long the receive thread blocks on the bus before it looks whether the node is stopping.
RECEIVE_POLL_S = 0.1


class CanTruckTransport:
    """The truck's I/O on a CAN bus it serves: sensor frames out at their cycle times, command frames in."""

    def __init__(self, node: TruckSimNode) -> None:
        self.node = node
        timing = node.timing
        self.bus_params = declare(node, SimulatedBusParameters, "can_server.")
        try:
            self.codec = CanCodec(self.bus_params.dbc_file or default_dbc_path())
        except FrameError as exc:
            raise ParameterError(f"parameter 'can_server.dbc_file': {exc}") from None
        # Each frame goes out every so many steps (J1939-71's cycle times): the last of a group, which completes
        # the topic's message, at the topic's rate, the others at whole multiples of it.
        self.frame_steps: dict[str, int] = {}
        for group in TRUCK_TO_STEERING:
            steps = STREAMS[group.topic].period_steps(timing.vehicle_period_steps)
            period_s = timing.control_period_s * steps
            for name in group.frames:
                cycle_s = self.codec.cycle_time_s(name)
                multiple = round(cycle_s / period_s)
                if multiple < 1 or abs(cycle_s - multiple * period_s) > 1e-9 or (
                        name == group.frames[-1] and multiple != 1):
                    raise ParameterError(
                        f"CAN frame {name} has a cycle time of {cycle_s * 1e3:g} ms; /{group.topic} comes every "
                        f"{period_s * 1e3:g} ms in this graph (graph.*): its last frame "
                        f"({group.frames[-1]}) must come as often, the others at whole multiples of it")
                self.frame_steps[name] = multiple * steps
        self.groups = {g.topic: g for g in TRUCK_TO_STEERING}
        by_topic = {s.topic: s for s in COMMAND_STREAMS}
        self.command_streams = {g.topic: by_topic[g.topic] for g in STEERING_TO_TRUCK}
        # The bridge's receive core, the other way: in lockstep each command is stamped with the step the
        # bridge named in the SimulationCommandStep frame before it.
        self.receiver = CanReceiver(self.codec, timing.step_ns, STEERING_TO_TRUCK, needs_step=timing.mode == "lockstep")
        self.safe_commands: dict[str, Any] = {
            by_topic[g.topic].name: SimpleNamespace(**self.codec.safe_values(g.frames[0])) for g in STEERING_TO_TRUCK}
        self.safe_commands["valve"] = PARKED_VALVE
        self.command_timeout_s = {
            by_topic[g.topic].name: self.bus_params.command_timeout_cycles * self.codec.cycle_time_s(g.frames[0])
            for g in STEERING_TO_TRUCK
        }
        self._received_s: dict[str, float] = {}
        try:
            self.server = BusServer(self.bus_params)
        except OSError as exc:
            raise ParameterError(f"parameter 'can_server.port': {exc}") from None
        self.bus = can.Bus(interface="virtual", channel=self.bus_params.channel)
        # Frames are read in a thread and handed to the executor, so the node never blocks the others.
        self._frames: deque[can.Message] = deque()
        self._frames_waiting = node.create_guard_condition(self.take_frames)
        self._stop_receiving = threading.Event()
        self._frame_reader = threading.Thread(target=self._receive_loop, name="can-truck-receive", daemon=True)
        self._frame_reader.start()
        node.diagnostics.set_value("CAN bus", self.server.url)

    def outputs(self) -> list[Any]:
        """No sensor topics: the bus carries them."""
        return []

    def connected(self) -> bool:
        """True once a client (the bridge) is on the bus."""
        return self.server.clients > 0

    def write(self, step: int, stamp_msg: Any, readings: dict[str, dict[str, Any]]) -> None:
        """Each reading as its frames (lockstep: after the step's sync frame); a dropped sensor goes as NaN."""
        if self.node.timing.mode == "lockstep":
            self.bus.send(to_message(self.codec.encode(SIMULATION_STEP, {"step": float(step)})))
        for topic, fields in readings.items():
            for name in self.groups[topic].frames:
                if step % self.frame_steps[name]:
                    continue  # a slower source (J1939-71: CCVS1 every 100 ms): not in this cycle
                try:
                    self.bus.send(to_message(self.codec.encode(name, fields, not_available=True)))
                except FrameError as exc:
                    self.node.diagnostics.count(f"sensor frame {name} not sent", level=WARN, message=str(exc))

    def _receive_loop(self) -> None:
        while not self._stop_receiving.is_set():
            message = self.bus.recv(RECEIVE_POLL_S)
            if message is not None:
                self._frames.append(message)
                self._frames_waiting.trigger()

    def take_frames(self) -> None:
        """Every frame the receive thread has read (lockstep: each may complete the step)."""
        while self._frames:
            self.on_frame(self._frames.popleft())

    def read(self) -> None:
        """Real time: the frames that came since the last step, and safe values for silent commands (the I/O
        module's watchdog)."""
        self.take_frames()
        now = time.time()  # the clock of the frames' timestamps (python-can: epoch seconds)
        for name, received_s in list(self._received_s.items()):
            if now - received_s > self.command_timeout_s[name]:
                self.node.hold_command(name, self.safe_commands[name])
                del self._received_s[name]
                self.node.diagnostics.count(f"command frames stopped ({name}); safe value applied", level=WARN)

    def on_frame(self, message: can.Message) -> None:
        """One command frame: into the stream's latest command, or counted under why it was refused."""
        node = self.node
        # The sender's time (the virtual bus stamps a frame as it is sent), not when this loop took it.
        sent_s = float(message.timestamp)
        received = self.receiver.receive(to_frame(message), sent_s)
        for note in received.notes:
            node.diagnostics.count(note, level=WARN)
        if received.outcome != ACCEPTED:  # never acted on: a silent command falls back to its safe value
            node.diagnostics.count(received.outcome, level=WARN, message=received.detail)
            return
        if received.topic is None:
            return
        stream = self.command_streams[received.topic]
        self._received_s[stream.name] = sent_s
        command = (self.safe_commands[stream.name] if any(math.isnan(v) for v in received.fields.values())
                   else SimpleNamespace(**received.fields))
        node.offer_command(stream, received.stamp_ns or 0, command)

    def close(self) -> None:
        """Stop receiving, close the bus and stop serving it."""
        self._stop_receiving.set()
        self._frame_reader.join(timeout=2 * RECEIVE_POLL_S + 1.0)
        close_bus(self.bus)
        self.server.close()


class TruckCanSimNode(TruckSimNode):
    """The simulated FL60 on a CAN bus of its own."""

    transport_class = CanTruckTransport
    #: The receive thread wakes the executor with a guard condition, which rclpy's EventsExecutor lacks.
    executor_kind = "single"


#: The class a process that hosts several nodes builds (dcsteer_bringup.container).
NODE_CLASS = TruckCanSimNode


def main(args: list[str] | None = None) -> int:
    """Entry point of ``truck_can_sim``: simulates ``sim.duration_s`` in real time, then ends."""
    return run(TruckCanSimNode, args)
