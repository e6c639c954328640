"""Where the graph's DDS participants open sockets: shared memory and 127.0.0.1, unless told otherwise.

ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST limits discovery, not sockets: under
it the rmw of Jazzy adds a UDPv4 transport of its own on every interface.
Every process of a graph therefore gets the Fast DDS profile
``share/dcsteer_common/config/fastdds_loopback.xml`` (shared memory, UDP on
127.0.0.1, no multicast) with the range SYSTEM_DEFAULT, under which the rmw
leaves the profile's transports alone. ``--ros-interface ADDRESS`` adds one
interface of this machine for a graph spread over hosts or a viewer on
another one; that traffic is neither authenticated nor encrypted (the Fast
DDS of the wheels has no security plugins: docs/security.md).
"""

from __future__ import annotations

import contextlib
import ipaddress
import socket
import time
from pathlib import Path
from xml.etree import ElementTree

from dcsteer_common.config import share_path

#: The interface every graph uses unless --ros-interface names another.
LOOPBACK = "127.0.0.1"
#: The variables :func:`dds_environment` sets; a launch profile may not set them itself.
DDS_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "ROS_AUTOMATIC_DISCOVERY_RANGE")
#: What is printed once when the graph is reachable from the network.
UNPROTECTED_WARNING = ("warning: the graph is reachable on {address}: its DDS traffic is neither authenticated "
                       "nor encrypted (no DDS Security in these wheels; docs/security.md)")

_NAMESPACE = "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"
#: RTPS's well-known ports (specification 9.6.1.1): domain d's are PORT_BASE + DOMAIN_GAIN * d and the next 249.
PORT_BASE, DOMAIN_GAIN = 7400, 250
#: Where Fast DDS keeps its shared-memory segments.
SHM_DIR = Path("/dev/shm")
#: An empty port segment older than this is no segment being created: its creator died first.
BROKEN_PORT_MIN_AGE_S = 10.0


def loopback_profile() -> Path:
    """The installed Fast DDS profile of a graph on this machine alone."""
    return share_path("dcsteer_common", "config/fastdds_loopback.xml")


def check_interface(address: str) -> str:
    """``address`` as an IPv4 address of this machine; ValueError naming it and why not.

    Binding a UDP socket to it (port 0, nothing sent) tells whether the machine has it.
    """
    try:
        parsed = ipaddress.IPv4Address(address)
    except ValueError:
        raise ValueError(f"--ros-interface {address!r}: not an IPv4 address (a.b.c.d)") from None
    if parsed.is_loopback:
        return LOOPBACK
    if parsed.is_multicast or parsed.is_unspecified or parsed == ipaddress.IPv4Address("255.255.255.255"):
        raise ValueError(f"--ros-interface {address}: not the address of one interface (multicast, broadcast "
                         f"or 0.0.0.0); give an address this machine has")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.bind((str(parsed), 0))
        except OSError as exc:
            raise ValueError(f"--ros-interface {address}: not an address of this machine ({exc.strerror})") from None
    return str(parsed)


def network_profile(address: str, loopback: Path) -> str:
    """The loopback profile with interface ``address`` added: its UDP beside 127.0.0.1, and discovery by
    Fast DDS's defaults (multicast and unicast on those two interfaces), so other hosts find the graph."""
    ElementTree.register_namespace("", _NAMESPACE)
    tree = ElementTree.parse(loopback)
    ns = {"p": _NAMESPACE}
    whitelist = tree.find(".//p:transport_descriptor[p:type='UDPv4']/p:interfaceWhiteList", ns)
    rtps = tree.find(".//p:participant/p:rtps", ns)
    builtin = tree.find(".//p:participant/p:rtps/p:builtin", ns)
    if whitelist is None or rtps is None or builtin is None:
        raise ValueError(f"{loopback}: not the loopback profile (no UDPv4 interfaceWhiteList or builtin section)")
    ElementTree.SubElement(whitelist, f"{{{_NAMESPACE}}}address").text = address
    rtps.remove(builtin)
    return ElementTree.tostring(tree.getroot(), encoding="unicode", xml_declaration=True)


def dds_environment(ros_interface: str = LOOPBACK, work_dir: Path | None = None) -> dict[str, str]:
    """The DDS variables of every process of a graph on ``ros_interface`` (checked by
    :func:`check_interface`); the profile of another interface is written into ``work_dir``."""
    profile = loopback_profile()
    if ros_interface != LOOPBACK:
        if work_dir is None:
            raise ValueError(f"--ros-interface {ros_interface}: its DDS profile needs a directory to be written to")
        work_dir.mkdir(parents=True, exist_ok=True)
        written = work_dir / f"fastdds_{ros_interface}.xml"
        written.write_text(network_profile(ros_interface, profile))
        profile = written
    return {"FASTRTPS_DEFAULT_PROFILES_FILE": str(profile), "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}


def remove_broken_shm_ports(domain_id: int, shm_dir: Path = SHM_DIR,
                            min_age_s: float = BROKEN_PORT_MIN_AGE_S) -> list[Path]:
    """Delete domain ``domain_id``'s shared-memory port segments that are empty and older than ``min_age_s``;
    return them.

    A process killed while Fast DDS 2.14 created a port segment leaves the
    file empty, and the next participant that takes that port spins in
    boost's open_or_create forever (measured: a node hung 3 minutes in
    rcl_node_init on a segment left 11 hours before). A live segment is never
    empty for longer than its creation takes.
    """
    first = PORT_BASE + DOMAIN_GAIN * domain_id
    removed = []
    now = time.time()
    for port in range(first, first + DOMAIN_GAIN):
        path = shm_dir / f"fastrtps_port{port}"
        try:
            status = path.stat()
        except OSError:  # no segment on this port (nearly all)
            continue
        if status.st_size == 0 and now - status.st_mtime > min_age_s:
            with contextlib.suppress(FileNotFoundError):
                path.unlink()
                removed.append(path)
    return removed
