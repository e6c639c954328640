"""The graph's DDS profile: loopback only by default, one more interface only when asked for."""

from __future__ import annotations

import os
import re
import time
from pathlib import Path
from xml.etree import ElementTree

import pytest

from dcsteer_common.dds import (
    DOMAIN_GAIN,
    LOOPBACK,
    PORT_BASE,
    check_interface,
    dds_environment,
    loopback_profile,
    network_profile,
    remove_broken_shm_ports,
)

NS = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
def _addresses(tree: ElementTree.ElementTree, path: str) -> list[str]:
    return [e.text or "" for e in tree.findall(path, NS)]


def test_the_loopback_profile_opens_udp_on_127_0_0_1_alone_and_no_multicast() -> None:
    tree = ElementTree.parse(loopback_profile())
    assert _addresses(tree, ".//p:transport_descriptor[p:type='UDPv4']/p:interfaceWhiteList/p:address") == [LOOPBACK]
    assert [e.text for e in tree.findall(".//p:transport_descriptor/p:type", NS)] == ["SHM", "UDPv4"]
    assert tree.findtext(".//p:participant/p:rtps/p:useBuiltinTransports", namespaces=NS) == "false"
    assert _addresses(tree, ".//p:builtin/p:metatrafficUnicastLocatorList//p:address") == [LOOPBACK]
    assert _addresses(tree, ".//p:builtin/p:initialPeersList//p:address") == [LOOPBACK]
    assert tree.find(".//p:metatrafficMulticastLocatorList", NS) is None


def test_the_default_environment_is_the_loopback_profile_under_a_range_the_rmw_leaves_alone() -> None:
    assert dds_environment() == {"FASTRTPS_DEFAULT_PROFILES_FILE": str(loopback_profile()),
                                 "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}
    assert dds_environment(check_interface("127.0.0.1")) == dds_environment()
    assert check_interface("127.0.0.5") == LOOPBACK


def test_another_interface_is_whitelisted_beside_loopback_with_the_default_discovery(
        tmp_path: Path, external_address: str) -> None:
    address = external_address
    assert check_interface(address) == address
    environment = dds_environment(address, tmp_path)
    written = Path(environment["FASTRTPS_DEFAULT_PROFILES_FILE"])
    assert written.parent == tmp_path
    tree = ElementTree.ElementTree(ElementTree.fromstring(written.read_text()))
    assert _addresses(tree, ".//p:transport_descriptor[p:type='UDPv4']/p:interfaceWhiteList/p:address") == [
        LOOPBACK, address]
    assert tree.find(".//p:builtin", NS) is None  # Fast DDS's discovery (multicast) on those interfaces
    assert tree.findtext(".//p:participant/p:rtps/p:useBuiltinTransports", namespaces=NS) == "false"
    assert network_profile(address, loopback_profile()) == written.read_text()


@pytest.mark.parametrize(("address", "reason"), [
    ("eth0", "not an IPv4 address"),
    ("::1", "not an IPv4 address"),
    ("0.0.0.0", "not the address of one interface"),
    ("239.255.0.1", "not the address of one interface"),
    ("255.255.255.255", "not the address of one interface"),
    ("198.51.100.7", "not an address of this machine"),  # TEST-NET-2: documentation only, nobody has it
])
def test_an_interface_that_is_not_one_of_this_machine_is_refused_by_name(address: str, reason: str) -> None:
    with pytest.raises(ValueError, match=rf"--ros-interface '?{re.escape(address)}'?: {reason}"):
        check_interface(address)


def test_only_an_empty_port_segment_of_the_domain_older_than_the_limit_is_removed(tmp_path: Path) -> None:
    domain = 16
    first = PORT_BASE + DOMAIN_GAIN * domain
    old = time.time() - 60.0
    broken = tmp_path / f"fastrtps_port{first + 13}"  # participant 1's user unicast port
    lock = tmp_path / f"fastrtps_port{first + 15}_el"  # the lock files are empty by design
    live = tmp_path / f"fastrtps_port{first + 11}"
    fresh = tmp_path / f"fastrtps_port{first + 17}"  # being created right now
    other_domain = tmp_path / f"fastrtps_port{first + DOMAIN_GAIN + 13}"
    for path in (broken, lock, live, fresh, other_domain):
        path.write_bytes(b"" if path is not live else b"\0" * 64)
        if path is not fresh:
            os.utime(path, (old, old))
    assert remove_broken_shm_ports(domain, tmp_path) == [broken]
    assert not broken.exists() and all(p.exists() for p in (lock, live, fresh, other_domain))
