"""The CAN bridge (executable ``can_bridge``, node ``can_bridge``): the plant's topics on a CAN bus.

It speaks the simulated plant's side of the contract, so the graph swaps the
one for the other and nothing else changes: the truck's frames become
/actuator/state, /pump/state, /handwheel/state, /vehicle/state and
/rear_axle/state (stamped with their receipt on the node's clock), and the
command topics become frames. Frame layouts are dcsteer.dbc's
(:mod:`dcsteer_plant.can_codec`). A command frame goes out with the first
message after its cycle time has passed, so a 1 kHz topic feeds a 10 ms
frame at 10 ms.

Frames are received in a thread of their own. A malformed frame (unknown
identifier, wrong length, a signal outside its range, an error frame) and a
command the database cannot carry (55 V for the valve) are counted in
/diagnostics and dropped, never passed on and never fatal; the truck's I/O
module then falls back to its safe value when a command stops.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import can
from rclpy.node import Node

from dcsteer_common.diagnostics import ERROR, WARN, Diagnostics
from dcsteer_common.graph import GRAPH_PREFIX, GraphTiming
from dcsteer_common.node_main import run, running, wait_unless_stopped
from dcsteer_common.parameters import declare
from dcsteer_common.qos import COMMAND_QOS, SENSOR_QOS
from dcsteer_common.spec import ParameterError
from dcsteer_common.step_inputs import to_time_msg
from dcsteer_plant.can_bus import (
    CanBusParameters,
    close_bus,
    open_bus,
    to_frame,
    to_message,
)
from dcsteer_plant.can_codec import (
    SIMULATION_STEP,
    STEERING_TO_TRUCK,
    TRUCK_TO_STEERING,
    CanCodec,
    FrameError,
    FrameGroup,
    GroupAssembler,
    default_dbc_path,
)
from dcsteer_plant.truck_sim_node import COMMAND_STREAMS, SENSOR_TOPICS

#: The message type of every topic the bus carries: the simulated truck's, which the bridge stands in for.
TOPIC_TYPES: dict[str, Any] = {**SENSOR_TOPICS, **{s.topic: s.msg_type for s in COMMAND_STREAMS}}

#: How long the receive thread blocks on the bus before it looks whether the node is stopping.
RECEIVE_POLL_S = 0.1


def check_topics(codec: CanCodec) -> None:
    """Refuse a database whose frames do not carry exactly the fields of the topics (ParameterError)."""
    for group in (*TRUCK_TO_STEERING, *STEERING_TO_TRUCK):
        fields = set(TOPIC_TYPES[group.topic].get_fields_and_field_types()) - {"header"}
        signals = {s.name for name in group.frames for s in codec.message(name).signals}
        if signals != fields:
            raise ParameterError(
                f"parameter 'can.dbc_file': frames {', '.join(group.frames)} carry {', '.join(sorted(signals))}; "
                f"/{group.topic} has {', '.join(sorted(fields))}"
            )


class CanBridgeNode(Node):
    """Topics to frames and frames to topics, counting what it cannot convert."""

    def __init__(self) -> None:
        super().__init__("can_bridge")
        self.timing = declare(self, GraphTiming, GRAPH_PREFIX)
        self.bus_params = declare(self, CanBusParameters, "can.")
        try:
            self.codec = CanCodec(self.bus_params.dbc_file or default_dbc_path())
        except FrameError as exc:
            raise ParameterError(f"parameter 'can.dbc_file': {exc}") from None
        self.diagnostics = Diagnostics(self)
        check_topics(self.codec)
        self.assembler = GroupAssembler(TRUCK_TO_STEERING)
        self.publishers_by_topic = {
            g.topic: self.create_publisher(TOPIC_TYPES[g.topic], g.topic, SENSOR_QOS) for g in TRUCK_TO_STEERING
        }
        self._last_sent_s: dict[str, float] = {}
        # A frame is due once its cycle time, less half a control step of arrival jitter, has passed;
        # in lockstep the simulated truck waits for every step's commands, so each one goes out.
        lockstep = self.timing.mode == "lockstep"
        self._min_interval_s = {
            g.frames[0]: 0.0 if lockstep else self.codec.cycle_time_s(g.frames[0]) - 0.5 * self.timing.control_period_s
            for g in STEERING_TO_TRUCK
        }
        self._step_stamp: Any = None  # lockstep: the stamp of the step the truck's last sync frame named
        try:
            self.bus = open_bus(self.bus_params, wait_unless_stopped)
        except OSError as exc:
            raise ParameterError(f"parameters 'can.*': {exc}") from None
        for group in STEERING_TO_TRUCK:
            self.create_subscription(TOPIC_TYPES[group.topic], group.topic, self._sender(group), COMMAND_QOS)
        self._counts_lock = threading.Lock()
        self.frames_received = 0
        self.frames_sent = 0
        self._receiver = threading.Thread(target=self._receive_loop, name="can-receive", daemon=True)
        self._receiver.start()
        self.create_timer(1.0, self._report_counts)

    # ---- commands to frames
    def _sender(self, group: FrameGroup) -> Any:
        (frame_name,) = group.frames
        fields = [s.name for s in self.codec.message(frame_name).signals]

        def send(msg: Any) -> None:
            now = time.monotonic()
            if now - self._last_sent_s.get(frame_name, -1e9) < self._min_interval_s[frame_name]:
                return
            try:
                frame = self.codec.encode(frame_name, {f: getattr(msg, f) for f in fields})
            except FrameError as exc:
                self.diagnostics.count(f"refused /{group.topic}", level=ERROR, message=f"refused /{group.topic}: {exc}")
                return
            try:
                self.bus.send(to_message(frame))
            except Exception as exc:  # a driver's own errors too: a command must not end the node
                self.diagnostics.count("CAN send failed", level=ERROR, message=f"CAN send failed: {exc}")
                return
            self._last_sent_s[frame_name] = now
            with self._counts_lock:
                self.frames_sent += 1

        return send

    # ---- frames to topics
    def _receive_loop(self) -> None:
        while running(self):
            try:
                message = self.bus.recv(RECEIVE_POLL_S)
            except Exception as exc:  # a driver's own errors too (python-can-remote: WebsocketClosed)
                self.diagnostics.count("CAN receive failed", level=ERROR,
                                       message=f"CAN receive failed: {type(exc).__name__}: {exc}")
                wait_unless_stopped(RECEIVE_POLL_S)
                continue
            if message is not None:
                self.on_frame(message)

    def on_frame(self, message: can.Message) -> None:
        """Decode one received frame and publish the topic it completes; count what is wrong with it."""
        with self._counts_lock:
            self.frames_received += 1
        try:
            name, signals = self.codec.decode(to_frame(message))
            if name == SIMULATION_STEP:
                self._step_stamp = to_time_msg(int(signals["step"]) * self.timing.step_ns)
                return
            if not self.assembler.carries(name):
                self.diagnostics.count(f"frames not for the bridge ({name})", level=WARN)
                return
            completed = self.assembler.offer(name, signals)
        except FrameError as exc:
            self.diagnostics.count("malformed CAN frame", level=WARN, message=f"malformed CAN frame: {exc}")
            return
        if completed is None:
            return
        group, fields = completed
        out = TOPIC_TYPES[group.topic](**fields)
        # Real time: the receipt; lockstep: the step, so the controllers answer it as they answer the plant.
        out.header.stamp = self._step_stamp if self._step_stamp is not None else self.get_clock().now().to_msg()
        self.publishers_by_topic[group.topic].publish(out)

    def _report_counts(self) -> None:
        with self._counts_lock:
            self.diagnostics.set_value("frames received", self.frames_received)
            self.diagnostics.set_value("frames sent", self.frames_sent)

    def destroy_node(self) -> None:
        """Stop receiving and close the bus before the node goes."""
        self._receiver.join(timeout=2 * RECEIVE_POLL_S + 1.0)
        close_bus(self.bus)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``can_bridge``."""
    return run(CanBridgeNode, args)
