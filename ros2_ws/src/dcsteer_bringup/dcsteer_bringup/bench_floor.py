"""The floor of a lockstep step on this machine: a ring of four minimal nodes, plant -> a -> b -> c -> plant.

Each hop is a Float64MultiArray of 11 values (reliable, depth 1000); the
plant sends step k+1 when step k came back round. Layouts:

* ``processes``: four processes (as the graph's ``isolated`` layout);
* ``one``: four nodes on one EventsExecutor in one process, every message
  through Fast DDS (rclpy's own composition);
* ``one_intra``: the same with dcsteer's in-process delivery
  (:mod:`dcsteer_common.composition`, as the ``composed`` layout).

With ``listener`` a raw subscriber in a second process hears all four
topics, as the recorder does. ``python -m dcsteer_bringup.bench_floor``
runs one layout; :func:`ring_steps_per_s` runs one and returns its rate.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from typing import Any

HOPS = ("ring0", "ring1", "ring2", "ring3")
#: Steps timed (after the first), and the wall time a run may take at most.
STEPS = 10000
RUN_TIMEOUT_S = 120.0


def _nodes(steps: int, intra: bool, which: tuple[int, ...] = (0, 1, 2, 3)) -> tuple[Any, list[Any]]:
    """The ring's nodes ``which`` (0: the plant, 1..3: the relays), and the bus when ``intra``."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray

    from dcsteer_common.composition import ComposableNode, enable_intra_process

    bus = enable_intra_process() if intra else None
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)

    class Relay(ComposableNode):
        def __init__(self, index: int) -> None:
            super().__init__(f"ring_relay{index}")
            self.publisher = self.create_publisher(Float64MultiArray, HOPS[index + 1], qos)
            self.create_subscription(Float64MultiArray, HOPS[index], self.publisher.publish, qos)

    class Plant(ComposableNode):
        def __init__(self) -> None:
            super().__init__("ring_plant")
            self.publisher = self.create_publisher(Float64MultiArray, HOPS[0], qos)
            self.create_subscription(Float64MultiArray, HOPS[3], self.back, qos)
            self.step, self.started_s, self.elapsed_s = 0, 0.0, 0.0

        def send(self) -> None:
            self.publisher.publish(Float64MultiArray(data=[float(self.step)] + [0.0] * 10))

        def back(self, msg: Any) -> None:
            if msg.data[0] != self.step:
                return
            self.step += 1
            if self.step == 1:
                self.started_s = time.perf_counter()
            if self.step > steps:
                self.elapsed_s = time.perf_counter() - self.started_s
                return
            self.send()

    return bus, [Plant() if index == 0 else Relay(index - 1) for index in which]


def _spin_for(executor: Any, seconds: float) -> None:
    """A helper's life: spin until ``seconds`` passed or the bench ends it (SIGTERM)."""
    from rclpy.executors import ExternalShutdownException

    deadline = time.monotonic() + seconds
    try:
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        return


def _dds_readers(publisher: Any) -> int:
    """Readers a ring publisher reaches through DDS (an in-process publisher's own, not its local ones)."""
    from dcsteer_common.composition import IntraProcessPublisher

    if isinstance(publisher, IntraProcessPublisher):
        return publisher.external_subscription_count()
    return int(publisher.get_subscription_count())


def _run(role: str, steps: int, seconds: float, listener: bool = False) -> None:
    import rclpy
    from rclpy.experimental import EventsExecutor

    rclpy.init()
    executor = EventsExecutor()
    if role == "listener":
        from rclpy.node import Node
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Float64MultiArray

        node = Node("ring_listener")
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
        for topic in HOPS:
            node.create_subscription(Float64MultiArray, topic, lambda _data: None, qos, raw=True)
        executor.add_node(node)
        _spin_for(executor, seconds)
        return
    if role.startswith("relay"):
        _bus, (relay,) = _nodes(steps, False, (1 + int(role[5:]),))
        executor.add_node(relay)
        _spin_for(executor, seconds)
        return
    bus, nodes = _nodes(steps, role == "one_intra", (0, 1, 2, 3) if role in ("one", "one_intra") else (0,))
    plant = nodes[0]
    for node in nodes:
        executor.add_node(node)
    if bus is not None:
        bus.link()
    deadline = time.monotonic() + RUN_TIMEOUT_S
    if listener:
        # Every hop reaches the listener before the clock starts (a ring of 10,000 steps can end in 0.1 s).
        wanted = 1 if bus is not None else 2  # the listener, and the next relay's DDS reader unless in-process
        while any(_dds_readers(n.publisher) < wanted for n in nodes) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
    # Until the ring is matched all the way round, step 0 is said again.
    next_send = 0.0
    while not plant.elapsed_s and time.monotonic() < deadline:
        if plant.step == 0 and time.monotonic() >= next_send:
            plant.send()
            next_send = time.monotonic() + 0.3
        if bus is not None and bus.queue:
            bus.deliver()
        executor.spin_once(timeout_sec=0.0 if bus is not None and bus.queue else 0.1)
    if not plant.elapsed_s:
        raise SystemExit(f"the ring did not complete {steps} steps in {RUN_TIMEOUT_S:g} s (at step {plant.step})")
    print(f"steps_per_s {steps / plant.elapsed_s:.1f}", flush=True)


def ring_steps_per_s(layout: str, listener: bool, steps: int = STEPS) -> float:
    """Steps per second of the ring in ``layout`` (``processes``, ``one``, ``one_intra``), in fresh processes
    on a ROS domain of their own."""
    from dcsteer_common.dds import dds_environment
    from dcsteer_common.domain import reserve_domain_id

    reservation = reserve_domain_id()
    env = {**os.environ, "ROS_DOMAIN_ID": str(reservation.domain_id), **dds_environment()}
    command = [sys.executable, "-m", "dcsteer_bringup.bench_floor"]
    helpers = []
    try:
        roles = (["relay0", "relay1", "relay2"] if layout == "processes" else []) + (["listener"] if listener else [])
        helpers = [subprocess.Popen([*command, role, "--seconds", str(RUN_TIMEOUT_S)], env=env) for role in roles]
        plant_role = "plant" if layout == "processes" else layout
        result = subprocess.run([*command, plant_role, "--steps", str(steps), *(["--listener"] if listener else [])],
                                env=env, capture_output=True,
                                text=True, timeout=RUN_TIMEOUT_S + 30, check=False)
        if result.returncode != 0:
            raise RuntimeError(f"ring {layout}: {result.stderr[-2000:]}")
        return float(result.stdout.split("steps_per_s", 1)[1].split()[0])
    finally:
        for helper in helpers:
            helper.terminate()
        for helper in helpers:
            helper.wait(timeout=20)
        reservation.release()


def main(argv: list[str] | None = None) -> int:
    """One role of a ring run: plant, one, one_intra, relay0..2, listener."""
    parser = argparse.ArgumentParser(prog="python -m dcsteer_bringup.bench_floor")
    parser.add_argument("role", choices=("plant", "one", "one_intra", "relay0", "relay1", "relay2", "listener"))
    parser.add_argument("--steps", type=int, default=STEPS)
    parser.add_argument("--seconds", type=float, default=RUN_TIMEOUT_S, help="how long a helper runs")
    parser.add_argument("--listener", action="store_true", help="wait until a listener hears every hop")
    args = parser.parse_args(argv)
    _run(args.role, args.steps, args.seconds, args.listener)
    return 0


if __name__ == "__main__":
    sys.exit(main())
