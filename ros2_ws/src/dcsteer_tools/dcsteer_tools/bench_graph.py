"""``scripts/dcsteer bench graph`` and ``bench record``: the whole graph against the machine's floor.

graph: runs the lockstep simulation (every node its own process, 1 kHz)
and, in the same run, the floor of this machine, a minimal rclpy ping-pong
between two processes (a lockstep step is four hops, two round trips).
record: the recorder's share of a core, its messages and MB per second and
its losses at the graph's own load, from the same kind of run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import yaml

from dcsteer_tools.contract import missing_steps
from dcsteer_tools.pingpong import measure_round_trips

_RTF = re.compile(r"simulated ([0-9.]+) s in ([0-9.]+) s of wall time")
_CPU = re.compile(r"(\w+): (\d+) %")


def run_lockstep_sim(duration_s: float, out: Path, *options: str) -> dict[str, Any]:
    """One lockstep `sim` run (with ``options``); its real-time factor, per-node CPU share, recorder counts."""
    result = subprocess.run(
        [sys.executable, "-m", "dcsteer_tools.cli", "sim", "--duration", str(duration_s), "--out", str(out), *options],
        capture_output=True, text=True, check=False, env=dict(os.environ),
    )
    output = result.stdout + result.stderr
    if result.returncode != 0:
        raise RuntimeError(f"sim failed with code {result.returncode}:\n{output[-3000:]}")
    simulated, wall = (float(v) for v in _RTF.search(output).groups())  # type: ignore[union-attr]
    cpu_line = next(line for line in output.splitlines() if "cpu (share of one core)" in line)
    lost = missing_steps(out / "bag", round(simulated * 1000))
    meta = yaml.safe_load((out / "bag/metadata.yaml").read_text())["rosbag2_bagfile_information"]
    bag_bytes = sum(p.stat().st_size for p in (out / "bag").glob("*.mcap"))
    return {
        "simulated_s": simulated,
        "stepping_wall_s": wall,
        "lockstep_real_time_factor": simulated / wall,
        "cpu_share_of_one_core": {name: int(share) / 100 for name, share in _CPU.findall(cpu_line)},
        "recorded_messages": meta["message_count"],
        "recorded_mcap_bytes": bag_bytes,
        "recorder_lost_messages": lost,
    }


def run_plant_realtime(duration_s: float, out: Path) -> dict[str, Any]:
    """The plant node alone in real time at 1 kHz: its share of one core."""
    from dcsteer_tools.launcher import Graph
    from dcsteer_tools.profile import load_profile
    from dcsteer_tools.run_profile import write_run_profile

    profile = write_run_profile(out, [{
        "name": "plant", "package": "dcsteer_plant", "executable": "truck_sim", "parameters": [
            "package://dcsteer_common/config/graph_realtime.yaml",
            "package://dcsteer_common/config/limits_single_rack.yaml",
            "package://dcsteer_plant/config/fl60_truck.yaml",
            "package://dcsteer_plant/config/actuator_single_rack.yaml",
            "package://dcsteer_plant/config/simulation.yaml"]}],
        {"plant": {"sim": {"duration_s": duration_s, "wait_for_subscribers_s": 0.0, "lockstep_inputs": ""}}},
        "plant alone, real time")
    with open(out / "plant.log", "w") as log:
        graph = Graph(load_profile(str(profile)), output=log)
        graph.start()
        try:
            graph.wait_ready()
            graph.supervise(duration_s + 30.0)
        finally:
            graph.stop()
    node = graph.nodes[0]
    return {"simulated_s": duration_s, "cpu_share_of_one_core": node.cpu_s / node.wall_s if node.wall_s else None}


def machine() -> dict[str, Any]:
    """What the figures were measured on."""
    return {"machine": platform.machine(), "cpus": os.cpu_count(), "python": platform.python_version(),
            "system": platform.platform()}


def main(argv: list[str] | None = None) -> int:
    """``bench graph|record [--duration S] [--json FILE]``."""
    parser = argparse.ArgumentParser(prog="scripts/dcsteer bench graph")
    parser.add_argument("what", choices=("graph", "record"))
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds (default 10)")
    parser.add_argument("--json", type=Path, help="write the results here")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="dcsteer-bench-") as tmp:
        floor = measure_round_trips()
        sim = run_lockstep_sim(args.duration, Path(tmp) / "run")
        plant = run_plant_realtime(args.duration, Path(tmp) / "plant") if args.what == "graph" else {}
    results: dict[str, Any] = {"benchmark": args.what, **machine(), "floor": floor, "graph": sim,
                               "plant_realtime": plant}
    if args.what == "graph":
        print(f"{'figure':48s} {'value':>10s} {'target':>8s}")
        print(f"{'lockstep real-time factor (1 kHz, 5 processes)':48s} {sim['lockstep_real_time_factor']:10.3f} "
              f"{'>= 1.2':>8s}")
        print(f"{'floor: 1 kHz lockstep from ping-pong (2 round trips)':48s} "
              f"{floor['lockstep_floor_real_time_factor']:10.3f}")
        print(f"{'ping-pong round trip median (us)':48s} {floor['round_trip_median_us']:10.0f}")
        print(f"{'plant node alone, real time 1 kHz: cpu share':48s} {plant['cpu_share_of_one_core']:10.2f} "
              f"{'<= 0.40':>8s}")
        for name, share in sim["cpu_share_of_one_core"].items():
            print(f"{'cpu share of one core: ' + name:48s} {share:10.2f}")
    else:
        rate = sim["recorded_messages"] / sim["stepping_wall_s"]
        results["recorder"] = {
            "messages_per_s": rate,
            "mb_per_s": sim["recorded_mcap_bytes"] / sim["stepping_wall_s"] / 1e6,
            "cpu_share_of_one_core": sim["cpu_share_of_one_core"].get("recorder"),
            "lost_messages": sim["recorder_lost_messages"],
        }
        r = results["recorder"]
        print(f"{'figure':40s} {'value':>10s} {'target':>10s}")
        print(f"{'messages per second recorded':40s} {r['messages_per_s']:10.0f}")
        print(f"{'MB per second written (compressed)':40s} {r['mb_per_s']:10.3f}")
        print(f"{'recorder cpu share of one core':40s} {r['cpu_share_of_one_core']:10.2f} {'<= 0.30':>10s}")
        print(f"{'lockstep steps missing from the bag':40s} {r['lost_messages']:10d} {'0':>10s}")
    print(f"machine: {results['cpus']} cpus, {results['system']}, python {results['python']}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0
