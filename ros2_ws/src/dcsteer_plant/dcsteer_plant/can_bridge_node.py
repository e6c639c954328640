"""The CAN bridge (executable ``can_bridge``, node ``can_bridge``): the plant's topics on a CAN bus.

It speaks the simulated plant's side of the contract, so the graph swaps the
one for the other and nothing else changes: the truck's frames become
/actuator/state, /pump/state, /handwheel/state, /vehicle/state and
/rear_axle/state (stamped with their receipt on the node's clock), and the
command topics become frames. Frame layouts are dcsteer.dbc's
(:mod:`dcsteer_plant.can_codec`). A command frame goes out with the first
message after its cycle time has passed, so a 1 kHz topic feeds a 10 ms
frame at 10 ms.

Frames are received in a thread of their own, filtered to the identifiers
the bridge reads. A malformed frame (wrong length or format, a signal outside
its range, an error frame), a topic whose frames of a cycle did not all come,
and a command the database cannot carry (55 V for the valve) are counted in
/diagnostics and dropped, never passed on and never fatal; the truck's I/O
module then falls back to its safe value when a command stops. In real time
a command stamped more than ``limits.input_timeout_s`` from now is stale (it
answers sensor data the controllers themselves would refuse as missing): it
is dropped and counted too, so a bridge that fell behind never drives the
truck with a backlog. A bus that fails is reported and reopened.

The bus is opened by the receive thread, after the outputs have their
subscribers (simulation: ``can.wait_for_subscribers_s``), so the bridge's
constructor never blocks the other nodes of a shared process; a bus that
cannot be opened within ``can.open_timeout_s`` ends the node (code 2) with
the reason.
"""

from __future__ import annotations

import json
import math
import sys
import threading
import time
from collections import Counter
from types import SimpleNamespace
from typing import Any

import can

from dcsteer_common.composition import ComposableNode
from dcsteer_common.diagnostics import ERROR, WARN, Diagnostics
from dcsteer_common.graph import GRAPH_PREFIX, GraphTiming
from dcsteer_common.latency import TimingSamples
from dcsteer_common.limits import LIMITS_PREFIX, SteeringLimits
from dcsteer_common.lockstep import step_of
from dcsteer_common.lockstep_node import SUBSCRIPTION_SETTLE_S
from dcsteer_common.node_main import end_node, run, running
from dcsteer_common.parameters import declare
from dcsteer_common.qos import COMMAND_QOS, SENSOR_QOS
from dcsteer_common.spec import REFUSED_EXIT_CODE, ParameterError
from dcsteer_common.step_inputs import stamp_ns, to_time_msg
from dcsteer_common.streams import NODE_STREAMS, STREAMS
from dcsteer_plant.can_bus import (
    OPEN_RETRY_S,
    CanBusParameters,
    close_bus,
    open_bus,
    open_can_log,
    parse_accepted_sources,
    to_frame,
    to_message,
)
from dcsteer_plant.can_codec import (
    SIMULATION_COMMAND_STEP,
    SIMULATION_STEP,
    STEERING_TO_TRUCK,
    TRUCK_TO_STEERING,
    CanCodec,
    FrameError,
    FrameGroup,
    default_dbc_path,
)
from dcsteer_plant.can_receive import ACCEPTED, CanReceiver
from dcsteer_plant.front_silence import FrontSilenceParameters, graph_front_silence, report_silence

#: The valve's frame: the end of the 1 kHz chain, whose latency from the sensors the bridge measures; silenced
#: once the supervisor has declared the front lost.
VALVE_FRAME = "ValveCommand"
#: How long the receive thread blocks on the bus before it looks whether the node is stopping.
RECEIVE_POLL_S = 0.1


def check_topics(codec: CanCodec) -> None:
    """Refuse a database whose frames do not carry exactly the fields of the topics (ParameterError)."""
    for group in (*TRUCK_TO_STEERING, *STEERING_TO_TRUCK):
        fields = set(STREAMS[group.topic].msg_type.get_fields_and_field_types()) - {"header"}
        signals = {s.name for name in group.frames for s in codec.data_signals(name)}
        if signals != fields:
            raise ParameterError(
                f"parameter 'can.dbc_file': frames {', '.join(group.frames)} carry {', '.join(sorted(signals))}; "
                f"/{group.topic} has {', '.join(sorted(fields))}"
            )


class CanBridgeNode(ComposableNode):
    """Topics to frames and frames to topics, counting what it cannot convert."""

    def __init__(self, **node_options: Any) -> None:
        super().__init__("can_bridge", **node_options)
        self.timing = declare(self, GraphTiming, GRAPH_PREFIX)
        self.bus_params = declare(self, CanBusParameters, "can.")
        self.limits = declare(self, SteeringLimits, LIMITS_PREFIX)
        try:
            accepted = parse_accepted_sources(self.bus_params.accepted_sources)
        except ValueError as exc:
            raise ParameterError(f"parameter 'can.accepted_sources': {exc}") from None
        try:
            self.codec = CanCodec(self.bus_params.dbc_file or default_dbc_path(), accepted)
        except FrameError as exc:
            raise ParameterError(f"parameters 'can.dbc_file', 'can.accepted_sources': {exc}") from None
        self.diagnostics = Diagnostics(self)
        check_topics(self.codec)
        self._log_lock = threading.Lock()  # frames are logged by the receive thread and by the senders
        try:
            self._log = open_can_log(self.bus_params.log_file) if self.bus_params.log_file else None
        except ValueError as exc:
            raise ParameterError(f"parameter 'can.log_file': {exc}") from None
        self.lockstep = self.timing.mode == "lockstep"
        self.receiver = CanReceiver(self.codec, self.timing.step_ns, needs_step=self.lockstep)
        self.publishers_by_topic = {
            g.topic: self.create_publisher(STREAMS[g.topic].msg_type, g.topic, SENSOR_QOS) for g in TRUCK_TO_STEERING
        }
        self._last_sent_s: dict[str, float] = {}
        self._max_command_age_ns = round(self.limits.input_timeout_s * 1e9)
        self.valve_latency = TimingSamples()
        # A frame is due once its cycle time, less half a control step of arrival jitter, has passed;
        # in lockstep the simulated truck waits for every step's commands, so each one goes out.
        jitter_s = 0.5 * self.timing.control_period_s
        self._min_interval_s = {
            g.frames[0]: 0.0 if self.lockstep else self.codec.cycle_time_s(g.frames[0]) - jitter_s
            for g in STEERING_TO_TRUCK
        }
        # The frames the bridge reads: the truck's, and in lockstep the truck's step (never on a real bus).
        names = [f for g in TRUCK_TO_STEERING for f in g.frames] + ([SIMULATION_STEP] if self.lockstep else [])
        self.receive_filters = self.codec.receive_filters(names)
        self._stop_receiving = threading.Event()
        self._bus_up = threading.Event()  # clear until the bus is open, and while it is lost: commands not sent
        self.bus: can.BusABC | None = None
        self.front_silence = graph_front_silence(declare(self, FrontSilenceParameters, "front_silence."),
                                                 self.timing)
        for group in STEERING_TO_TRUCK:
            self.create_subscription(STREAMS[group.topic].msg_type, group.topic, self._sender(group), COMMAND_QOS)
        self._counts_lock = threading.Lock()
        self.frames_received = 0
        self.frames_sent: Counter[str] = Counter()  # by command frame: a test sees when one stream has gone quiet
        self._receiver = threading.Thread(target=self._receive_loop, name="can-receive", daemon=True)
        self._receiver.start()
        self.create_timer(1.0, self._report_counts)

    # ---- commands to frames
    def _sender(self, group: FrameGroup) -> Any:
        (frame_name,) = group.frames
        fields = [s.name for s in self.codec.data_signals(frame_name)]
        from_supervisor = group.topic in NODE_STREAMS["failsafe_supervisor"].outputs

        def send(msg: Any) -> None:
            stamp = stamp_ns(msg)
            not_available = False
            if from_supervisor:
                self.front_silence.on_supervisor_command(group.topic, stamp, msg)
            if frame_name == VALVE_FRAME:
                allowed, event = self.front_silence.allows(stamp)
                report_silence(self.diagnostics, self.get_logger(), WARN, allowed, event)
                if not allowed:
                    if not self.lockstep:
                        return  # no frame: the truck's watchdog parks the valve
                    # Lockstep: the truck waits for every step's command, so it gets one without a value
                    # ("not available"), on which its I/O module acts as its watchdog would.
                    msg = SimpleNamespace(header=msg.header, **dict.fromkeys(fields, math.nan))
                    not_available = True
            now = time.monotonic()
            # Real time: stamped with the receipt of the sensor frames it answers, on the same wall clock.
            age_ns = 0 if self.lockstep else time.time_ns() - stamp
            if frame_name == VALVE_FRAME and not self.lockstep:
                self.valve_latency.add(age_ns)
            if now - self._last_sent_s.get(frame_name, -1e9) < self._min_interval_s[frame_name]:
                return
            if abs(age_ns) > self._max_command_age_ns:  # it answers sensor data the controllers would refuse
                self.diagnostics.count(
                    f"stale /{group.topic} dropped", level=WARN,
                    message=f"stale /{group.topic} dropped: stamped {age_ns * 1e-9:.3f} s ago, allowed "
                            f"{self.limits.input_timeout_s:g} s (limits.input_timeout_s)")
                return
            bus = self.bus  # the step frame and its command go on one bus, even if it is reopened meanwhile
            if bus is None or not self._bus_up.is_set():
                self.diagnostics.count("CAN send failed", level=ERROR, message="CAN send failed: the bus is down")
                return
            # Encoded only now: each frame encoded counts on its E2E counter, so none may be dropped after.
            try:
                frames = [self.codec.encode(frame_name, {f: getattr(msg, f) for f in fields},
                                            not_available=not_available)]
                if self.lockstep:
                    # The step this command answers goes first, so the truck files it under that step.
                    try:
                        step = step_of(stamp, self.timing.step_ns)
                    except ValueError as exc:
                        raise FrameError(str(exc)) from None
                    frames.insert(0, self.codec.encode(SIMULATION_COMMAND_STEP, {"step": float(step)}))
            except FrameError as exc:
                self.diagnostics.count(f"refused /{group.topic}", level=ERROR, message=f"refused /{group.topic}: {exc}")
                return
            try:
                for frame in frames:
                    message = to_message(frame, time.time())
                    bus.send(message)
                    self._log_frame(message)
            except Exception as exc:  # a driver's own errors too: a command must not end the node
                self.diagnostics.count("CAN send failed", level=ERROR, message=f"CAN send failed: {exc}")
                return
            self._last_sent_s[frame_name] = now
            with self._counts_lock:
                self.frames_sent[frame_name] += 1

        return send

    # ---- frames to topics
    def _wait_for_subscribers(self) -> bool:
        """Hold the bus until every output has a subscriber, so the recorder misses no step (simulation);
        True when the node stopped meanwhile."""
        if self.bus_params.wait_for_subscribers_s <= 0.0:
            return False
        deadline = time.monotonic() + self.bus_params.wait_for_subscribers_s
        publishers = list(self.publishers_by_topic.values())
        while time.monotonic() < deadline:
            if all(p.get_subscription_count() > 0 for p in publishers):
                return self._stopped(SUBSCRIPTION_SETTLE_S)  # matching of the last ones completes
            if self._stopped(0.05):
                return True
        lonely = [p.topic_name for p in publishers if p.get_subscription_count() == 0]
        self.diagnostics.count(f"started without subscribers on {', '.join(lonely)}", level=WARN)
        return False

    def _stopped(self, wait_s: float) -> bool:
        """Wait ``wait_s``; True when the node is stopping (a signal, end_node, or destroy_node)."""
        return self._stop_receiving.wait(wait_s) or not running(self)

    def _connect(self) -> bool:
        """Wait for the subscribers, then open the bus (retried for ``can.open_timeout_s``); False when the
        node stopped meanwhile, or could not open it: then it ends with code 2 and says why."""
        if self._wait_for_subscribers():
            return False
        try:
            bus = open_bus(self.bus_params, self._stopped, self.receive_filters)
        except OSError as exc:
            message = f"parameters 'can.*': {exc}"
            self.get_logger().error(message)
            print(f"[{self.get_name()}] refused to start: {message}", file=sys.stderr, flush=True)
            end_node(self, REFUSED_EXIT_CODE)
            return False
        if bus is None:
            return False
        if self._stop_receiving.is_set():
            close_bus(bus)  # destroy_node came while it opened: nobody would close it
            return False
        self.bus = bus
        self._bus_up.set()
        return True

    def _receive_loop(self) -> None:
        if not self._connect():
            return
        while running(self) and not self._stop_receiving.is_set():
            bus = self.bus
            assert bus is not None  # _connect opened it; _reconnect replaces it before this loop goes on
            try:
                message = bus.recv(RECEIVE_POLL_S)
            except Exception as exc:  # a driver's own errors too (python-can-remote: WebsocketClosed)
                self._reconnect(exc)
                continue
            if message is None:
                continue
            try:
                self.on_frame(message)
            except Exception as exc:  # nothing a frame holds may end the receive thread
                self.diagnostics.count("frame handling failed", level=ERROR,
                                       message=f"frame handling failed: {type(exc).__name__}: {exc}")

    def _reconnect(self, exc: Exception) -> None:
        """The bus failed: report it once, then reopen it until it is back or the node stops."""
        self._bus_up.clear()
        self.diagnostics.count("CAN bus lost", level=ERROR, message=f"CAN bus lost: {type(exc).__name__}: {exc}")
        close_bus(self.bus)
        self.receiver.reset()
        while not self._stopped(OPEN_RETRY_S) and running(self):
            try:
                bus = open_bus(self.bus_params, self._stopped, self.receive_filters)
            except Exception:  # not up within open_timeout_s, or a driver's own error: try again
                continue
            if bus is None:
                return
            if self._stop_receiving.is_set():
                close_bus(bus)  # destroy_node came while it opened: nobody would close it
                return
            self.bus = bus
            self._bus_up.set()
            self.diagnostics.count("CAN bus reopened", level=WARN)
            return

    def on_frame(self, message: can.Message) -> None:
        """Decode one received frame and publish the topic it completes; count what is wrong with it."""
        with self._counts_lock:
            self.frames_received += 1
        self._log_frame(message)
        received = self.receiver.receive(to_frame(message), float(message.timestamp))
        for note in received.notes:  # a J1939 special value (that signal NaN, the rest used), an E2E timeout
            self.diagnostics.count(note, level=WARN)
        if received.outcome != ACCEPTED:
            self.diagnostics.count(received.outcome, level=WARN, message=received.detail)
            return
        if received.topic is None:
            return
        out = STREAMS[received.topic].msg_type(**received.fields)
        # Real time: the receipt; lockstep: the step, so the controllers answer it as they answer the plant.
        out.header.stamp = (to_time_msg(received.stamp_ns) if received.stamp_ns is not None
                            else self.get_clock().now().to_msg())
        self.publishers_by_topic[received.topic].publish(out)

    def _log_frame(self, message: can.Message) -> None:
        """Write ``message`` to ``can.log_file``, if one is kept."""
        if self._log is not None:
            with self._log_lock:
                self._log.on_message_received(message)

    def _report_counts(self) -> None:
        with self._counts_lock:
            self.diagnostics.set_value("frames received", self.frames_received)
            for frame_name, sent in self.frames_sent.items():
                self.diagnostics.set_value(f"frames sent ({frame_name})", sent)

    def destroy_node(self) -> None:
        """Stop receiving and close the bus before the node goes; log the real-time figures."""
        if not self.lockstep:
            figures = {"sensor_to_valve": self.valve_latency.summary()}
            self.get_logger().info(f"real-time figures {json.dumps(figures)}")
        self._stop_receiving.set()
        self._receiver.join(timeout=2 * RECEIVE_POLL_S + 1.0)
        if self.bus is not None:
            close_bus(self.bus)
        if self._log is not None:
            with self._log_lock:
                self._log.stop()
                self._log = None
        super().destroy_node()


#: The class a process that hosts several nodes builds (dcsteer_bringup.container).
NODE_CLASS = CanBridgeNode


def main(args: list[str] | None = None) -> int:
    """Entry point of ``can_bridge``."""
    return run(CanBridgeNode, args)
