"""Shared test fixtures: a private ROS domain per run, a probe node, spinning until a condition holds."""

from __future__ import annotations

import os

import pytest


@pytest.fixture(scope="session", autouse=True)
def _private_ros_domain() -> object:
    """Every test session gets a ROS_DOMAIN_ID no other run on this machine holds."""
    from dcsteer_common.domain import reserve_domain_id

    reservation = reserve_domain_id()
    os.environ["ROS_DOMAIN_ID"] = str(reservation.domain_id)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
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
