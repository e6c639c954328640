"""Shared test fixtures: a private ROS domain per run, a probe node, spinning until a condition holds."""

from __future__ import annotations

import fcntl
import ipaddress
import os
import socket
import struct

import pytest


@pytest.fixture(scope="session", autouse=True)
def _private_ros_domain() -> object:
    """Every test session gets a ROS_DOMAIN_ID no other run on this machine holds, and the graph's DDS
    profile (shared memory and 127.0.0.1 only), for its own nodes and every process it starts."""
    from dcsteer_common.dds import dds_environment
    from dcsteer_common.domain import reserve_domain_id

    reservation = reserve_domain_id()
    os.environ["ROS_DOMAIN_ID"] = str(reservation.domain_id)
    os.environ.update(dds_environment())
    yield reservation
    reservation.release()


@pytest.fixture
def ros_node() -> object:
    """An rclpy node of the test process, in its own context, on the run's private domain."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("test_probe", context=context)
    yield node
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def spin_until(node: object, predicate: object, timeout_s: float) -> bool:
    """Spin ``node`` until ``predicate()`` is true or the timeout passes."""
    import time

    import rclpy

    executor = rclpy.executors.SingleThreadedExecutor(context=node.context)  # type: ignore[attr-defined]
    executor.add_node(node)
    deadline = time.monotonic() + timeout_s
    try:
        while time.monotonic() < deadline:
            if predicate():  # type: ignore[operator]
                return True
            executor.spin_once(timeout_sec=0.05)
        return bool(predicate())  # type: ignore[operator]
    finally:
        executor.remove_node(node)


@pytest.fixture
def spin() -> object:
    """``spin(node, predicate, timeout_s)``: spin until the predicate holds."""
    return spin_until


SIOCGIFADDR = 0x8915


def machine_addresses() -> list[str]:
    """The IPv4 address of each interface of this machine, read from the kernel (nothing is sent)."""
    found = []
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        for _, name in socket.if_nameindex():
            try:
                answer = fcntl.ioctl(probe.fileno(), SIOCGIFADDR, struct.pack("256s", name.encode()[:15]))
            except OSError:  # an interface without an IPv4 address
                continue
            found.append(socket.inet_ntoa(answer[20:24]))
    return found


@pytest.fixture
def external_address() -> str:
    """An address of this machine outside 127.0.0.0/8 (the machine needs one: it downloaded its packages)."""
    external = [a for a in machine_addresses() if not ipaddress.IPv4Address(a).is_loopback]
    assert external, f"this machine has no IPv4 address outside loopback: {machine_addresses()}"
    return external[0]
