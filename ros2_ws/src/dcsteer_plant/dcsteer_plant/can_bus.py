"""Opening the CAN bus with python-can, and serving the simulated one on 127.0.0.1.

On the truck the bridge opens SocketCAN (``can0``). In simulation the
simulated truck serves its bus with python-can-remote: a virtual python-can
channel inside the truck's process, reachable by the bridge (and by tests
that inject frames) at ``ws://127.0.0.1:PORT/``. Nothing binds to another
address.

This module does not import rclpy.
"""

from __future__ import annotations

import contextlib
import logging
import socket
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import can
from can.io.generic import MessageWriter
from can_remote.server import ClientRequestHandler, RemoteServer

from dcsteer_common.spec import choice, flag, integer, quantity, text
from dcsteer_plant.can_codec import Frame

#: The interfaces the graph knows: the truck's SocketCAN, the simulated bus, an in-process one for tests.
INTERFACES = ("socketcan", "remote", "virtual")
#: Only loopback: the simulated bus is never reachable from another machine.
SERVE_HOST = "127.0.0.1"


@dataclass(frozen=True)
class CanBusParameters:
    """Where the bridge finds the CAN bus (prefix ``can.``)."""

    interface: str = choice(INTERFACES, "python-can interface: socketcan on the truck, remote for the simulated bus")
    channel: str = text("python-can channel: can0 for socketcan, ws://127.0.0.1:PORT/ for remote, a name for virtual")
    fd: bool = flag("open the bus for CAN FD (the 1 ms steering frames of dcsteer.dbc are CAN FD)")
    dbc_file: str = text("the frame database; empty: share/dcsteer_plant/config/dcsteer.dbc")
    open_timeout_s: float = quantity(0.0, 600.0, "s", "retry opening the bus this long (the bus may come up "
                                     "after the node) before the node ends with an error")
    wait_for_subscribers_s: float = quantity(0.0, 600.0, "s", "simulation: before opening the bus, wait up to "
                                             "this long until every topic the bridge publishes has a subscriber "
                                             "(the recorder), as the simulated plant does; 0 on the truck")
    accepted_sources: str = text("J1939 source addresses accepted for each standard group, FRAME:ADDR,ADDR;... "
                                 "(e.g. CCVS1:0x00;VDC2:0x0b); a group not named: any address")
    log_file: str = text("write every frame received and sent to this CAN log, its format by its extension "
                         "(.log candump, .asc Vector ASCII, .blf Vector binary); empty: none")


#: The CAN log formats the bridge writes and ``replay-can`` reads (python-can's writers and readers).
LOG_SUFFIXES = (".log", ".asc", ".blf")


def _log_suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in LOG_SUFFIXES:
        raise ValueError(f"{str(path)!r}: a CAN log is {', '.join(LOG_SUFFIXES)} (by its extension), not "
                         f"{suffix or 'without one'}")
    return suffix


def open_can_log(path_text: str) -> MessageWriter:
    """A python-can writer of the log ``path_text`` (its format by its extension); ValueError naming the
    path and why it cannot be written."""
    path = Path(path_text)
    _log_suffix(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return can.Logger(str(path))
    except OSError as exc:
        raise ValueError(f"{path_text!r}: cannot be written: {exc}") from None


def read_can_log(path: Path) -> Iterator[can.Message]:
    """The frames of the log ``path`` in its order (python-can's readers); ValueError for a path that is not
    a readable CAN log, naming it."""
    _log_suffix(path)
    if not path.is_file():
        raise ValueError(f"{str(path)!r}: no such file")
    yield from can.LogReader(str(path))


def parse_accepted_sources(text_value: str) -> dict[str, list[int]]:
    """``FRAME:ADDR,ADDR;...`` as {frame: [address, ...]}; ValueError naming the item that is malformed."""
    accepted: dict[str, list[int]] = {}
    for item in (part.strip() for part in text_value.split(";")):
        if not item:
            continue
        name, sep, addresses = item.partition(":")
        try:
            values = [int(a.strip(), 0) for a in addresses.split(",")]
        except ValueError:
            values = []
        if not sep or not name.strip() or not values:
            raise ValueError(f"{item!r}: write FRAME:ADDRESS[,ADDRESS...], addresses as 0x0b or 11")
        accepted[name.strip()] = values
    return accepted


@dataclass(frozen=True)
class SimulatedBusParameters:
    """The simulated truck's side of the bus (prefix ``can_server.``)."""

    port: int = integer(1024, 65535, "1", "TCP port on 127.0.0.1 where the simulated bus is served")
    channel: str = text("name of the virtual python-can channel inside the truck's process")
    dbc_file: str = text("the frame database; empty: share/dcsteer_plant/config/dcsteer.dbc")
    command_timeout_cycles: int = integer(1, 100, "cycles", "a command frame missing for this many of its cycle "
                                          "times is replaced by its safe value (the signal's GenSigStartValue, 0)")


#: Wall time between two attempts to open a bus that is not up yet.
OPEN_RETRY_S = 0.2


def _sleep(wait_s: float) -> bool:
    time.sleep(wait_s)
    return False


def open_bus(params: CanBusParameters, stopped: Callable[[float], bool] = _sleep,
             receive_filters: Iterable[tuple[int, int, bool]] = ()) -> can.BusABC | None:
    """The bus ``params`` names, retried for ``open_timeout_s``; None if ``stopped`` said stop.

    ``stopped(wait_s)`` waits between attempts and says whether to give up (a node that is stopping).
    ``receive_filters`` (identifier, mask, extended; ``CanCodec.receive_filters``) filter what the bus
    delivers: a truck's bus carries other ECUs' traffic too. Raises OSError naming the bus and why it could
    not be opened.
    """
    filters = [{"can_id": i, "can_mask": mask, "extended": extended} for i, mask, extended in receive_filters]
    deadline = time.monotonic() + params.open_timeout_s
    while True:
        try:
            return can.Bus(interface=params.interface, channel=params.channel, fd=params.fd,
                           can_filters=filters or None)
        except Exception as exc:  # drivers raise their own kinds (python-can-remote: AssertionError)
            if time.monotonic() >= deadline:
                raise OSError(f"cannot open CAN bus {params.interface}:{params.channel} "
                              f"(tried for {params.open_timeout_s:g} s): {type(exc).__name__}: {exc}") from None
            if stopped(OPEN_RETRY_S):
                return None


class _BusOnlyHandler(ClientRequestHandler):
    """python-can-remote's handler without its trace web page, whose file lookup takes any path."""

    def send_trace_webpage(self) -> None:
        self.send_error(404, "only the CAN bus (websocket) is served here")


class BusServer:
    """Serves the virtual channel ``channel`` on ``ws://127.0.0.1:port/`` in a daemon thread."""

    def __init__(self, params: SimulatedBusParameters) -> None:
        logging.getLogger("can_remote").setLevel(logging.WARNING)  # it logs every connection at INFO
        try:
            self._server = RemoteServer(host=SERVE_HOST, port=params.port, bustype="virtual",
                                        channel=params.channel, fd=True)
        except OSError as exc:
            raise OSError(f"cannot serve the simulated CAN bus on {SERVE_HOST}:{params.port}: {exc}") from None
        self._server.RequestHandlerClass = _BusOnlyHandler
        self.url = f"ws://{SERVE_HOST}:{params.port}/"
        self._thread = threading.Thread(target=self._server.serve_forever, kwargs={"poll_interval": 0.1},
                                        name="can-bus-server", daemon=True)
        self._thread.start()

    @property
    def clients(self) -> int:
        """Clients connected now (the bridge, test injectors)."""
        return len(self._server.clients)

    def close(self) -> None:
        """Stop serving and close the listening socket."""
        self._server.shutdown()
        self._server.server_close()


#: Longest wait for a bus to shut down, s: python-can-remote's client reads until its server closes.
CLOSE_TIMEOUT_S = 0.5


def close_bus(bus: can.BusABC, timeout_s: float = CLOSE_TIMEOUT_S) -> None:
    """Shut ``bus`` down within ``timeout_s``; a peer that went first, or one slow to answer, is no error.

    python-can-remote's ``shutdown`` reads until the server closes the connection, which a server whose
    process is still ending (the simulated truck waits for its readers) may not do for seconds; the
    node that closes must still end inside the launcher's grace (dcsteer_bringup.launcher.STOP_GRACE_S).
    """

    def shut_down() -> None:
        try:
            bus.shutdown()
        except Exception:
            # python-can-remote raises (OSError, ValueError) when the server closed first: mark the bus shut
            # down for its finalizer, which would try again.
            can.BusABC.shutdown(bus)

    closer = threading.Thread(target=shut_down, name="can-close", daemon=True)
    closer.start()
    closer.join(timeout_s)
    if closer.is_alive():
        # Cut the connection under the waiting read (python-can-remote's RemoteBus.socket), so the thread
        # ends and nothing leaks while the bridge reconnects; mark the bus shut down for its finalizer.
        connection = getattr(bus, "socket", None)
        if isinstance(connection, socket.socket):
            with contextlib.suppress(OSError):
                connection.shutdown(socket.SHUT_RDWR)
            connection.close()
        can.BusABC.shutdown(bus)
        closer.join(timeout_s)


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now, for one run's simulated bus."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind((SERVE_HOST, 0))
        return int(probe.getsockname()[1])


def to_frame(message: can.Message) -> Frame:
    """python-can's message as a codec frame."""
    return Frame(message.arbitration_id, message.is_extended_id, message.is_fd, bytes(message.data),
                 is_error=message.is_error_frame, is_remote=message.is_remote_frame)


def to_message(frame: Frame, timestamp_s: float = 0.0) -> can.Message:
    """A codec frame as python-can's message to send (CAN FD frames switch bit rate), stamped ``timestamp_s``
    for a log."""
    return can.Message(timestamp=timestamp_s, arbitration_id=frame.arbitration_id, is_extended_id=frame.is_extended,
                       is_fd=frame.is_fd, bitrate_switch=frame.is_fd, data=frame.data, is_rx=False)
