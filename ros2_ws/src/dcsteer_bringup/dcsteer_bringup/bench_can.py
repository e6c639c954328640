"""``scripts/dcsteer bench can``: the CAN path, from the codec to topics behind the bridge.

Five figures, each from its own runs:

* codec: cantools encode and decode time per frame of dcsteer.dbc;
* bus load: the contract's cyclic frames at 1 Mbit/s nominal, 5 Mbit/s data;
* transport: the simulated bus alone (python-can-remote serving a virtual
  channel on 127.0.0.1, in a process of its own) carrying frames between two
  clients at the graph's rate: frames per second, latency, losses;
* bridge: the simulated truck on its bus and the CAN bridge in real time
  (1 kHz), no controllers: messages per second on each topic against the
  truck's rates, the bridge's latency from its stamp to a subscriber, and
  the two processes' share of a core;
* the whole graph (``sim``) on the simulated plant (the baseline) and behind
  the bridge, in lockstep (real-time factor, steps missing, and how far the
  true piston positions of the two runs differ) and in real time (latency
  from a sensor message's stamp to the recorder's receipt of the valve
  command answering it, and the peak true tracking error);
* a noisy bus: the same lockstep run behind the bridge while a second client
  on the truck's bus sends random frames (random identifiers, the bridge's
  own command identifiers and the truck's sensor identifiers with random
  payloads): whether the run ends cleanly, what the truck and the bridge
  counted as refused, and the true tracking error against the clean run.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from dcsteer_bench.figure_table import machine
from dcsteer_bringup.bench_graph import run_lockstep_sim
from dcsteer_bringup.launcher import group_cpu_s

#: Frames the graph sends each millisecond on the truck's bus (actuator, pump, handwheel, valve, feel torque).
FRAMES_PER_MS = 5
#: Topics of the truck and the rate the truck sends them at in real time, Hz.
BRIDGE_RATES_HZ = {"/actuator/state": 1000.0, "/pump/state": 1000.0, "/handwheel/state": 1000.0,
                   "/vehicle/state": 100.0, "/rear_axle/state": 100.0}
#: The truck's ground truth, published by its own loop on ROS every vehicle period.
TRUTH_TOPIC, TRUTH_RATE_HZ = "/sim/ground_truth", 100.0


def codec_times_us(repeats: int = 2000) -> dict[str, float]:
    """Median encode and decode time per frame of the contract (E2E protection and check included: each
    frame encoded is decoded once, in order, one cycle apart), microseconds."""
    from dcsteer_plant.can_codec import CONTRACT_FRAMES, CanCodec, default_dbc_path

    codec = CanCodec(default_dbc_path())
    encode, decode = [], []
    for name in CONTRACT_FRAMES:
        fields = {s.name: (s.minimum + s.maximum) / 2 if s.length > 1 else True for s in codec.data_signals(name)}
        cycle_s = codec.cycle_time_s(name)
        start = time.perf_counter()
        frames = [codec.encode(name, fields) for _ in range(repeats)]
        middle = time.perf_counter()
        for i, frame in enumerate(frames):
            codec.decode(frame, i * cycle_s)
        encode.append((middle - start) / repeats * 1e6)
        decode.append((time.perf_counter() - middle) / repeats * 1e6)
    return {"encode_us_median": statistics.median(encode), "decode_us_median": statistics.median(decode)}


def transport(duration_s: float) -> dict[str, Any]:
    """The simulated bus alone: FRAMES_PER_MS frames each millisecond from one client to another."""
    import can

    from dcsteer_plant.can_bus import free_port

    port = free_port()
    server = subprocess.Popen([sys.executable, "-c", (
        "import time\nfrom dcsteer_plant.can_bus import BusServer, SimulatedBusParameters\n"
        f"BusServer(SimulatedBusParameters(port={port}, channel='bench', dbc_file='', command_timeout_cycles=3))\n"
        f"time.sleep({duration_s + 20.0})\n")], start_new_session=True)  # its own group: group_cpu_s
    try:
        url = f"ws://127.0.0.1:{port}/"
        deadline = time.monotonic() + 20.0
        while True:
            try:
                sender = can.Bus(interface="remote", channel=url)
                receiver = can.Bus(interface="remote", channel=url)
                break
            except Exception:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        total = int(duration_s * 1000) * FRAMES_PER_MS
        latencies_ns: list[int] = []

        def receive() -> None:
            while len(latencies_ns) < total:
                message = receiver.recv(2.0)
                if message is None:
                    return
                latencies_ns.append(time.perf_counter_ns() - int.from_bytes(message.data, "little"))

        thread = threading.Thread(target=receive)
        thread.start()
        started = time.perf_counter()
        due = started
        for _ in range(total // FRAMES_PER_MS):
            for index in range(FRAMES_PER_MS):
                sender.send(can.Message(arbitration_id=0x100 + index, is_extended_id=False, is_fd=True,
                                        data=time.perf_counter_ns().to_bytes(8, "little")))
            due += 0.001
            if (wait := due - time.perf_counter()) > 0:
                time.sleep(wait)
        thread.join()
        elapsed_s = time.perf_counter() - started
        sender.shutdown()
        receiver.shutdown()
        server_cpu_s = group_cpu_s(server.pid)
    finally:
        server.kill()
        server.wait()
    latencies_ns.sort()
    return {
        "frames_sent": total,
        "frames_received": len(latencies_ns),
        "frames_per_s": len(latencies_ns) / elapsed_s,
        "latency_median_ms": latencies_ns[len(latencies_ns) // 2] / 1e6 if latencies_ns else None,
        "latency_p99_ms": latencies_ns[int(len(latencies_ns) * 0.99)] / 1e6 if latencies_ns else None,
        "server_cpu_share_of_one_core": server_cpu_s / elapsed_s,
    }


def bridge(duration_s: float, out: Path) -> dict[str, Any]:
    """The simulated truck on its bus and the bridge in real time, a subscriber counting their topics."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    from dcsteer_bringup.launcher import Graph
    from dcsteer_bringup.profile import load_profile
    from dcsteer_bringup.run_profile import write_run_profile
    from dcsteer_bringup.sim import profile_entry
    from dcsteer_common.qos import SENSOR_QOS
    from dcsteer_common.streams import STREAMS
    from dcsteer_msgs.msg import GroundTruth
    from dcsteer_plant.can_bus import free_port

    port = free_port()
    nodes = [profile_entry(executable, "realtime", "single_rack") for executable in ("truck_can_sim", "can_bridge")]
    profile = write_run_profile(out, nodes, {
        "plant": {"sim": {"duration_s": duration_s + 10.0, "wait_for_subscribers_s": 0.0, "lockstep_inputs": ""},
                  "can_server": {"port": port}},
        "can_bridge": {"can": {"interface": "remote", "channel": f"ws://127.0.0.1:{port}/"}}},
        "truck on CAN and bridge, real time")
    counts = dict.fromkeys((*BRIDGE_RATES_HZ, TRUTH_TOPIC), 0)
    latencies_ns: list[int] = []
    with open(out / "graph.log", "w") as log:
        graph = Graph(load_profile(str(profile)), output=log)
        graph.start()
        context = Context()
        try:
            graph.wait_ready()  # also puts this process on the graph's domain, localhost only
            rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
            probe = rclpy.create_node("bench_can_probe", context=context)
            counting = threading.Event()

            def receiver(topic: str) -> Any:
                def receive(msg: Any) -> None:
                    if counting.is_set():
                        counts[topic] += 1
                        if topic == "/actuator/state":
                            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                            latencies_ns.append(time.time_ns() - stamp)
                return receive

            for topic in BRIDGE_RATES_HZ:
                probe.create_subscription(STREAMS[topic.lstrip("/")].msg_type, topic, receiver(topic), SENSOR_QOS)
            # The truck's own rate: its ground truth comes straight from its loop on ROS, not through the bus.
            probe.create_subscription(GroundTruth, TRUTH_TOPIC, receiver(TRUTH_TOPIC), SENSOR_QOS)
            executor = rclpy.executors.SingleThreadedExecutor(context=context)
            executor.add_node(probe)
            settle = time.monotonic() + 3.0  # subscriptions match, the truck's first frames flow
            while time.monotonic() < settle:
                executor.spin_once(timeout_sec=0.05)
            cpu_before = {n.spec.name: group_cpu_s(n.process.pid) for n in graph.nodes}
            counting.set()
            started = time.monotonic()
            while time.monotonic() - started < duration_s:
                executor.spin_once(timeout_sec=0.05)
            counting.clear()
            elapsed_s = time.monotonic() - started
            cpu = {n.spec.name: (group_cpu_s(n.process.pid) - cpu_before[n.spec.name]) / elapsed_s
                   for n in graph.nodes}
            probe.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)
            graph.stop()
    latencies_ns.sort()
    return {
        "measured_s": elapsed_s,
        "messages_per_s": {t: c / elapsed_s for t, c in counts.items()},
        "share_of_truck_rate": {t: c / elapsed_s / BRIDGE_RATES_HZ[t] for t, c in counts.items() if t != TRUTH_TOPIC},
        "truck_loop_share_of_real_time": counts[TRUTH_TOPIC] / elapsed_s / TRUTH_RATE_HZ,
        "stamp_to_subscriber_median_ms": latencies_ns[len(latencies_ns) // 2] / 1e6 if latencies_ns else None,
        "stamp_to_subscriber_p90_ms": latencies_ns[int(len(latencies_ns) * 0.9)] / 1e6 if latencies_ns else None,
        "cpu_share_of_one_core": cpu,
    }


def graph_runs(duration_s: float, out: Path) -> dict[str, Any]:
    """``sim`` on both plants, lockstep and real time, with the same seed."""
    import numpy as np

    from dcsteer_bag.report import load_series

    lockstep = {plant: run_lockstep_sim(duration_s, out / f"lockstep-{plant}", "--plant", plant, "--seed", "1")
                for plant in ("sim", "can")}
    series = {plant: load_series(out / f"lockstep-{plant}" / "bag")[0]["true_position_m"] for plant in lockstep}
    common, i_sim, i_can = np.intersect1d(np.round(series["sim"][0], 6), np.round(series["can"][0], 6),
                                          return_indices=True)
    realtime = {plant: realtime_sim(duration_s, out / f"realtime-{plant}", plant) for plant in ("sim", "can")}
    return {
        "lockstep_real_time_factor": {p: r["lockstep_real_time_factor"] for p, r in lockstep.items()},
        "lockstep_steps_missing": {p: r["recorder_lost_messages"] for p, r in lockstep.items()},
        "lockstep_true_position_difference_max_m": float(np.max(np.abs(
            series["sim"][1][i_sim] - series["can"][1][i_can]))) if common.size else None,
        "lockstep_true_position_range_m": float(np.ptp(series["sim"][1])),
        "realtime": realtime,
    }


def realtime_sim(duration_s: float, out: Path, plant: str) -> dict[str, Any]:
    """One real-time ``sim`` run: sensor stamp to the recorder's receipt of the valve command, peak true error."""
    import numpy as np
    from mcap.reader import make_reader

    from dcsteer_bag.bag import header_stamp_ns, mcap_file

    result = subprocess.run(
        [sys.executable, "-m", "dcsteer_bringup.cli", "sim", "--duration", str(duration_s), "--out", str(out),
         "--plant", plant, "--mode", "realtime", "--seed", "1"],
        capture_output=True, text=True, check=False,
    )
    if result.returncode != 0:
        raise RuntimeError(f"sim failed with code {result.returncode}:\n{(result.stdout + result.stderr)[-3000:]}")
    with open(mcap_file(out / "bag"), "rb") as stream:
        # The valve command carries the stamp of the sensor message it answers.
        latency_ms = np.array([(message.log_time - header_stamp_ns(message.data)) / 1e6 for _, _, message
                               in make_reader(stream).iter_messages(topics=["/pump/valve_command"])])
    figures = json.loads((out / "report/metrics.json").read_text())
    return {
        "sensor_to_valve_median_ms": float(np.median(latency_ms)),
        "sensor_to_valve_p90_ms": float(np.percentile(latency_ms, 90)),
        "true_tracking_error_max_m": figures["true_tracking_error_max_m"],
    }


def _random_frames(rate_hz: float, stop: threading.Event, url: str, sent: list[int]) -> None:
    """Send random frames on the bus at ``url`` at ``rate_hz`` until ``stop``: a third with random identifiers
    and lengths, a third on the bridge's command identifiers, a third on the truck's sensor identifiers, each of
    the database's length, with random payloads (seeded, so a rerun sends the same)."""
    import random

    import can

    from dcsteer_plant.can_bus import close_bus
    from dcsteer_plant.can_codec import FD_LENGTHS, STEERING_TO_TRUCK, TRUCK_TO_STEERING, CanCodec, default_dbc_path

    codec = CanCodec(default_dbc_path())
    known = [[codec.message(name) for g in groups for name in g.frames] for groups in (STEERING_TO_TRUCK,
                                                                                      TRUCK_TO_STEERING)]
    rng = random.Random(1)
    deadline = time.monotonic() + 30.0
    while True:
        try:
            bus = can.Bus(interface="remote", channel=url)
            break
        except Exception:
            if time.monotonic() > deadline or stop.is_set():
                raise
            time.sleep(0.2)
    due = time.perf_counter()
    try:
        while not stop.is_set():
            kind = rng.randrange(3)
            if kind == 0:
                extended = rng.random() < 0.5
                message = can.Message(arbitration_id=rng.randrange(2**29 if extended else 2**11),
                                      is_extended_id=extended, is_fd=True, bitrate_switch=True,
                                      data=rng.randbytes(rng.choice(FD_LENGTHS)))
            else:
                frame = rng.choice(known[kind - 1])
                message = can.Message(arbitration_id=frame.frame_id, is_extended_id=frame.is_extended_frame,
                                      is_fd=frame.is_fd, bitrate_switch=frame.is_fd,
                                      data=rng.randbytes(frame.length))
            try:
                bus.send(message)
            except OSError:  # the run ended and its truck closed the bus
                return
            sent[0] += 1
            due += 1.0 / rate_hz
            if (wait := due - time.perf_counter()) > 0:
                time.sleep(wait)
    finally:
        close_bus(bus)


def _refusals(bag: Path) -> dict[str, dict[str, int]]:
    """The last /diagnostics counts of the truck (``plant``) and the bridge that name a refused frame."""
    from rosbags.highlevel import AnyReader

    from dcsteer_plant.can_receive import REFUSALS

    last: dict[str, dict[str, int]] = {"plant": {}, "can_bridge": {}}
    with AnyReader([bag]) as reader:
        for connection, _, raw in reader.messages(
                connections=[c for c in reader.connections if c.topic == "/diagnostics"]):
            for status in reader.deserialize(raw, connection.msgtype).status:
                if status.hardware_id in last:
                    last[status.hardware_id].update(
                        {v.key: int(v.value) for v in status.values if v.key.startswith(REFUSALS)})
    return last


def noisy_bus(duration_s: float, out: Path, rate_hz: float) -> dict[str, Any]:
    """A lockstep ``sim --plant can`` clean, then with random frames at ``rate_hz`` from a second client."""
    import yaml

    clean = run_lockstep_sim(duration_s, out / "clean", "--plant", "can", "--seed", "1")
    noisy_dir = out / "noisy"
    sim = subprocess.Popen([sys.executable, "-m", "dcsteer_bringup.cli", "sim", "--duration", str(duration_s),
                            "--out", str(noisy_dir), "--plant", "can", "--seed", "1"],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    stop, sent = threading.Event(), [0]
    try:
        parameters = noisy_dir / "run_parameters.yaml"
        while not parameters.is_file() and sim.poll() is None:
            time.sleep(0.05)
        port = yaml.safe_load(parameters.read_text())["plant"]["ros__parameters"]["can_server"]["port"]
        sender = threading.Thread(target=_random_frames, args=(rate_hz, stop, f"ws://127.0.0.1:{port}/", sent))
        sender.start()
        output = sim.communicate()[0]
    finally:
        stop.set()
        if sim.poll() is None:
            sim.kill()
            sim.wait()
    sender.join()
    metrics = {name: json.loads((out / name / "report/metrics.json").read_text()) for name in ("clean", "noisy")}
    refused = _refusals(noisy_dir / "bag")
    return {
        "rate_hz": rate_hz,
        "frames_sent": sent[0],
        "exit_code": sim.returncode,
        "ended_cleanly": sim.returncode == 0 and "missing from the bag: 0 " in output,
        "refused": refused,
        "truck_refused_total": sum(refused["plant"].values()),
        "bridge_refused_total": sum(refused["can_bridge"].values()),
        "clean_real_time_factor": clean["lockstep_real_time_factor"],
        "true_tracking_error_rms_m": {n: m["true_tracking_error_rms_m"] for n, m in metrics.items()},
        "true_tracking_error_rms_noisy_over_clean": (metrics["noisy"]["true_tracking_error_rms_m"]
                                                     / metrics["clean"]["true_tracking_error_rms_m"]),
    }


def main(argv: list[str] | None = None) -> int:
    """``bench can [--duration S] [--graph-duration S] [--noise-duration S] [--noise-rate HZ] [--json FILE]``."""
    parser = argparse.ArgumentParser(prog="scripts/dcsteer bench can")
    parser.add_argument("--duration", type=float, default=10.0, help="seconds of the transport and bridge runs "
                        "(default 10)")
    parser.add_argument("--graph-duration", type=float, default=5.0, help="simulated seconds of each graph run "
                        "(default 5)")
    parser.add_argument("--noise-duration", type=float, default=20.0, help="simulated seconds of the clean and the "
                        "noisy lockstep run behind the bridge (default 20)")
    parser.add_argument("--noise-rate", type=float, default=1000.0, help="random frames per second the second "
                        "client sends (default 1000)")
    parser.add_argument("--json", type=Path, help="write the results here")
    args = parser.parse_args(argv)
    from dcsteer_plant.can_codec import CanCodec, default_dbc_path

    results: dict[str, Any] = {"benchmark": "can", **machine(), "codec": codec_times_us(),
                               "bus_load_1_5_mbit_s": CanCodec(default_dbc_path()).bus_load(1e6, 5e6)}
    results["transport"] = transport(args.duration)
    with tempfile.TemporaryDirectory(prefix="dcsteer-bench-can-") as tmp:
        results["bridge"] = bridge(args.duration, Path(tmp) / "bridge")
        results["graph"] = graph_runs(args.graph_duration, Path(tmp))
        results["noisy_bus"] = noisy_bus(args.noise_duration, Path(tmp) / "noise", args.noise_rate)
    codec, link, b, g = results["codec"], results["transport"], results["bridge"], results["graph"]
    noise = results["noisy_bus"]
    rows = [
        ("codec: encode one frame, median (us)", f"{codec['encode_us_median']:.1f}"),
        ("codec: decode one frame, median (us)", f"{codec['decode_us_median']:.1f}"),
        ("bus load at 1 / 5 Mbit/s (worst-case stuffing)", f"{results['bus_load_1_5_mbit_s']:.3f}"),
        (f"transport: frames/s ({FRAMES_PER_MS} per ms sent)", f"{link['frames_per_s']:.0f}"),
        ("transport: frames lost", f"{link['frames_sent'] - link['frames_received']}"),
        ("transport: latency median / p99 (ms)", f"{link['latency_median_ms']:.2f} / {link['latency_p99_ms']:.2f}"),
        ("transport: server share of one core", f"{link['server_cpu_share_of_one_core']:.2f}"),
        ("truck: its loop's share of real time (ground truth rate)", f"{b['truck_loop_share_of_real_time']:.3f}"),
        *((f"bridge: {t} share of the truck's rate", f"{share:.3f}") for t, share in b["share_of_truck_rate"].items()),
        ("bridge: stamp to subscriber median / p90 (ms)",
         f"{b['stamp_to_subscriber_median_ms']:.2f} / {b['stamp_to_subscriber_p90_ms']:.2f}"),
        *((f"cpu share of one core: {n}", f"{share:.2f}") for n, share in b["cpu_share_of_one_core"].items()),
        *((f"graph, lockstep, plant {p}: real-time factor / steps missing",
           f"{g['lockstep_real_time_factor'][p]:.3f} / {g['lockstep_steps_missing'][p]}") for p in ("sim", "can")),
        ("graph, lockstep: true piston, can - sim, max (mm)",
         f"{g['lockstep_true_position_difference_max_m'] * 1e3:.4f}"),
        ("graph, lockstep: true piston range (mm)", f"{g['lockstep_true_position_range_m'] * 1e3:.2f}"),
        *((f"graph, real time, plant {p}: sensor to valve median / p90 (ms)",
           f"{r['sensor_to_valve_median_ms']:.1f} / {r['sensor_to_valve_p90_ms']:.1f}")
          for p, r in g["realtime"].items()),
        *((f"graph, real time, plant {p}: true error max (mm)", f"{r['true_tracking_error_max_m'] * 1e3:.2f}")
          for p, r in g["realtime"].items()),
        (f"noisy bus: random frames sent ({noise['rate_hz']:g}/s)", f"{noise['frames_sent']}"),
        ("noisy bus: run ended cleanly, no step missing", "yes" if noise["ended_cleanly"] else "no"),
        ("noisy bus: frames refused by the truck / the bridge",
         f"{noise['truck_refused_total']} / {noise['bridge_refused_total']}"),
        ("noisy bus: true error rms, noisy / clean", f"{noise['true_tracking_error_rms_noisy_over_clean']:.4f}"),
    ]
    print(f"{'figure':52s} {'value':>14s}")
    for name, value in rows:
        print(f"{name:52s} {value:>14s}")
    print(f"machine: {results['cpus']} cpus, {results['system']}, python {results['python']}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0
