"""``scripts/dcsteer bench graph`` and ``bench record``: the whole graph against the machine's floor.

graph: the floor of this machine (:mod:`dcsteer_bringup.bench_floor`, a ring
of four minimal nodes as four processes, as one process through DDS, as
one with in-process delivery, and that with a recorder-like listener), then
the same lockstep scenario in each layout of ``sim`` (composed first, the
default), and in the composed layout with one process option changed
(without the process tap; with gc.freeze): real-time factor, CPU per
step of each process (from the graph's readiness to its end), steps
missing from the bag.
record: the recorder's share of a core, its messages and MB per second and
its losses at the graph's own load, from the same kind of run.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import yaml

from dcsteer_bag.contract import missing_steps
from dcsteer_bench.figure_table import machine
from dcsteer_bringup.bench_floor import ring_steps_per_s
from dcsteer_bringup.sim import LAYOUTS

_RTF = re.compile(r"simulated ([0-9.]+) s in ([0-9.]+) s of wall time")
_CPU = re.compile(r"(\w+): (\d+) %")
#: The floor's layouts: (name in the results, ring layout, recorder-like listener in a second process).
FLOORS = (("four_processes", "processes", False), ("one_process_dds", "one", False),
          ("one_process_intra", "one_intra", False), ("one_process_intra_listener", "one_intra", True))


#: The graph's runs: each layout of sim, then the composed one with a process option changed.
RUNS: dict[str, tuple[str, ...]] = {
    **{layout: ("--layout", layout) for layout in LAYOUTS},
    "composed_without_tap": ("--layout", "composed", "--process-option", "process_tap=false"),
    "composed_gc_freeze": ("--layout", "composed", "--process-option", "gc_freeze=true"),
}


def run_lockstep_sim(duration_s: float, out: Path, *options: str) -> dict[str, Any]:
    """One lockstep `sim` run (with ``options``); its real-time factor, per-node CPU share, recorder counts."""
    result = subprocess.run(
        [sys.executable, "-m", "dcsteer_bringup.cli", "sim", "--duration", str(duration_s), "--out", str(out),
         *options],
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
    steps = round(simulated * 1000)
    processes = json.loads((out / "processes.json").read_text())
    cpu_per_step_us = {name: 1e6 * p["cpu_s_since_ready"] / steps for name, p in processes.items()
                       if p["cpu_s_since_ready"] is not None}
    return {
        "simulated_s": simulated,
        "stepping_wall_s": wall,
        "cpu_per_step_us": cpu_per_step_us,
        "processes": {name: p["nodes"] for name, p in processes.items()},
        "lockstep_real_time_factor": simulated / wall,
        "cpu_share_of_one_core": {name: int(share) / 100 for name, share in _CPU.findall(cpu_line)},
        "recorded_messages": meta["message_count"],
        "recorded_mcap_bytes": bag_bytes,
        "recorder_lost_messages": lost,
    }


def main(argv: list[str] | None = None) -> int:
    """``bench graph|record [--duration S] [--json FILE]``."""
    parser = argparse.ArgumentParser(prog="scripts/dcsteer bench graph")
    parser.add_argument("what", choices=("graph", "record"))
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds (default 20)")
    parser.add_argument("--runs", default=",".join(RUNS), help=f"graph: runs, comma separated, of {', '.join(RUNS)}")
    parser.add_argument("--json", type=Path, help="write the results here")
    args = parser.parse_args(argv)
    runs = [name.strip() for name in args.runs.split(",") if name.strip()]
    unknown = [name for name in runs if name not in RUNS]
    if unknown:
        print(f"bench graph: refused --runs {', '.join(unknown)}: allowed {', '.join(RUNS)}")
        return 2
    results: dict[str, Any] = {"benchmark": args.what, **machine(), "duration_s": args.duration}
    with tempfile.TemporaryDirectory(prefix="dcsteer-bench-") as tmp:
        if args.what == "record":
            sim = run_lockstep_sim(args.duration, Path(tmp) / "run")
            rate = sim["recorded_messages"] / sim["stepping_wall_s"]
            results["graph"] = sim
            results["recorder"] = r = {
                "messages_per_s": rate,
                "mb_per_s": sim["recorded_mcap_bytes"] / sim["stepping_wall_s"] / 1e6,
                "cpu_share_of_one_core": sim["cpu_share_of_one_core"].get("recorder"),
                "lost_messages": sim["recorder_lost_messages"],
            }
            print(f"{'figure':40s} {'value':>10s} {'target':>10s}")
            print(f"{'messages per second recorded':40s} {r['messages_per_s']:10.0f}")
            print(f"{'MB per second written (compressed)':40s} {r['mb_per_s']:10.3f}")
            print(f"{'recorder cpu share of one core':40s} {r['cpu_share_of_one_core']:10.2f} {'<= 0.30':>10s}")
            print(f"{'lockstep steps missing from the bag':40s} {r['lost_messages']:10d} {'0':>10s}")
        else:
            results["floor_steps_per_s"] = {name: ring_steps_per_s(layout, listener)
                                            for name, layout, listener in FLOORS}
            results["layouts"] = {name: run_lockstep_sim(args.duration, Path(tmp) / name, *RUNS[name])
                                  for name in runs}
            print_graph(results)
    print(f"machine: {results['cpus']} cpus, {results['system']}, python {results['python']}, "
          f"commit {results['commit']}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


def print_graph(results: dict[str, Any]) -> None:
    """The table of ``bench graph``."""
    print(f"{'figure':56s} {'value':>10s} {'target':>8s}")
    for name, rate in results["floor_steps_per_s"].items():
        print(f"{'floor: ring of four nodes, ' + name.replace('_', ' ') + ' (steps/s)':56s} {rate:10.0f}")
    for layout, run in results["layouts"].items():
        target = ">= 1.5" if layout == "composed" else ""
        print(f"{layout + ': lockstep real-time factor':56s} {run['lockstep_real_time_factor']:10.3f} {target:>8s}")
        print(f"{layout + ': lockstep steps missing from the bag':56s} {run['recorder_lost_messages']:10d} "
              f"{'0':>8s}")
        for name, us in run["cpu_per_step_us"].items():
            print(f"{layout + ': CPU per step, ' + name + ' (us)':56s} {us:10.0f}")
        print(f"{layout + ': CPU per step, all processes (us)':56s} {sum(run['cpu_per_step_us'].values()):10.0f}")
