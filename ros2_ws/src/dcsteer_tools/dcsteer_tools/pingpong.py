"""The floor of any multi-process rclpy loop on this machine: a ping-pong round trip.

``python -m dcsteer_tools.pingpong echo`` answers every /bench/ping with a
/bench/pong; :func:`measure_round_trips` starts it as its own process and
times ``rounds`` round trips (reliable, depth 10, 11 doubles, like a
lockstep step's messages), both sides spinning the executor the graph's
nodes use. A lockstep step is four hops, two round trips.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64MultiArray

from dcsteer_common.node_main import make_executor, spin

QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)


def echo() -> None:
    """Answer pings until interrupted."""
    rclpy.init()
    node = rclpy.create_node("bench_echo")
    pong = node.create_publisher(Float64MultiArray, "/bench/pong", QOS)
    node.create_subscription(Float64MultiArray, "/bench/ping", pong.publish, QOS)
    try:
        spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()


def measure_round_trips(rounds: int = 2000, warmup: int = 200) -> dict[str, Any]:
    """Median, p99 and rate of rclpy round trips between this process and an echo process."""
    child = subprocess.Popen([sys.executable, "-m", "dcsteer_tools.pingpong", "echo"], env=dict(os.environ))
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node("bench_ping", context=context)
        executor = make_executor(node)
        received: list[int] = []
        ping = node.create_publisher(Float64MultiArray, "/bench/ping", QOS)
        node.create_subscription(Float64MultiArray, "/bench/pong", lambda m: received.append(1), QOS)
        deadline = time.monotonic() + 30
        while (ping.get_subscription_count() == 0 or node.count_publishers("/bench/pong") == 0) \
                and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        times_s = []
        message = Float64MultiArray(data=[float(i) for i in range(11)])
        for i in range(rounds + warmup):
            before = len(received)
            start = time.perf_counter()
            ping.publish(message)
            while len(received) == before:
                executor.spin_once(timeout_sec=1.0)
            if i >= warmup:
                times_s.append(time.perf_counter() - start)
    finally:
        rclpy.try_shutdown(context=context)
        child.terminate()
        child.wait(timeout=10)
    times_s.sort()
    median = statistics.median(times_s)
    return {
        "rounds": rounds,
        "round_trip_median_us": median * 1e6,
        "round_trip_p99_us": times_s[int(0.99 * (len(times_s) - 1))] * 1e6,
        "round_trips_per_s": 1.0 / statistics.mean(times_s),
        # Four hops a lockstep step: the fastest a 1 kHz lockstep graph can run against the wall clock.
        "lockstep_floor_real_time_factor": 1e-3 / (2 * median),
    }


if __name__ == "__main__":
    if sys.argv[1:] == ["echo"]:
        echo()
    else:
        print(measure_round_trips())
