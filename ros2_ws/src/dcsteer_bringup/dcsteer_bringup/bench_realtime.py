"""``scripts/dcsteer bench realtime``: the graph in real time at 1 kHz, recorded, against the same run in lockstep.

A figure eight at 10 m/s (60 s by default) in the default layout, on the
simulated plant and behind the CAN bridge (``--plant can``), each with the
recorder on:

* overruns: steps the plant's 1 kHz timer began more than one period late,
  and steps of a stall too long to make up, as a share of the steps due
  (the plant's own figures; behind the bridge, the simulated truck's);
* step lateness p99: how late the timer began a step (the loop's jitter);
* held on stale inputs: steps on which a controller held its output because
  an input was older than ``limits.input_timeout_s`` (from /diagnostics);
* behind the bridge, the commands it dropped as stale (stamped more than
  ``limits.input_timeout_s`` before they came);
* sensor to valve: a valve command's arrival at the plant (or at the
  bridge) after the stamp of the sensors it answers, p50, p99, max;
* CPU of each process, share of one core from the graph's readiness;
* the garbage collector's pauses in each process of nodes (the container's
  own count): how many of the full (generation 2) ones, and the longest;
* true tracking error, rms and max, against the same scenario in lockstep;
* the fail-safe verdict: when the supervisor first took the front for lost
  (a tracking error after it compares a fallback, not the front).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from dcsteer_bench.figure_table import emit_figures, machine
from dcsteer_bringup.sim import CHAIN_CONTROLLERS

_FIGURES = re.compile(r"\[(\w+)\]: real-time figures (\{.*\})")
_PAUSES = re.compile(r"^\[(\w+)\] \[container\] collector pauses (\{.*\})", re.MULTILINE)
#: Targets of a run in real time.
TARGETS: dict[str, Any] = {"overrun_share": 0.001, "held_on_stale_inputs": 0,
                           "sensor_to_valve_p99_us": {"sim": 1000, "can": 2000}, "tracking_error_rms_ratio": 1.2}


def _sim(out: Path, *options: str) -> str:
    result = subprocess.run([sys.executable, "-m", "dcsteer_bringup.cli", "sim", "--scenario", "figure8",
                             "--speed", "10", "--seed", "1", "--out", str(out), *options],
                            capture_output=True, text=True, check=False)
    output = result.stdout + result.stderr
    if result.returncode != 0:
        raise RuntimeError(f"sim {' '.join(options)} failed with code {result.returncode}:\n{output[-3000:]}")
    return output


def held_and_stale(bag: Path) -> tuple[dict[str, int], int]:
    """The last ``held steps`` each controller reported on /diagnostics (0 if it never held), and the
    commands the CAN bridge dropped as stale (its last counts, summed over the command topics)."""
    from rosbags.highlevel import AnyReader

    held = dict.fromkeys(CHAIN_CONTROLLERS, 0)  # the nodes whose held outputs count
    stale: dict[str, int] = {}
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic == "/diagnostics"]
        for connection, _, raw in reader.messages(connections=connections):
            for status in reader.deserialize(raw, connection.msgtype).status:
                for value in status.values:
                    if status.hardware_id in held and value.key == "held steps":
                        held[status.hardware_id] = int(value.value)
                    elif status.hardware_id == "can_bridge" and value.key.startswith("stale /"):
                        stale[value.key] = int(value.value)
    return held, sum(stale.values())


def front_lost(bag: Path) -> tuple[float | None, str]:
    """Seconds from the first /failsafe/status to the first that hands the front over (mode REAR_AXLE or
    beyond) in the drive (:func:`dcsteer_bag.report.in_the_drive`, by /actuator/state), and that status's
    reason; (None, "") if the front steered to the end."""
    import numpy as np
    from rosbags.highlevel import AnyReader

    from dcsteer_bag.report import in_the_drive
    from dcsteer_msgs.msg import FailSafeStatus

    statuses: list[tuple[int, int, str]] = []
    readings: list[int] = []
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic in ("/failsafe/status", "/actuator/state")]
        for connection, _, raw in reader.messages(connections=connections):
            msg = reader.deserialize(raw, connection.msgtype)
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            if connection.topic == "/actuator/state":
                readings.append(stamp)
            else:
                statuses.append((stamp, msg.mode, msg.reason))
    if not statuses:
        return None, ""
    inside = in_the_drive(np.array([s[0] for s in statuses]), np.array(readings))
    lost = [s for s, keep in zip(statuses, inside, strict=True) if keep and s[1] >= FailSafeStatus.REAR_AXLE]
    return ((lost[0][0] - statuses[0][0]) * 1e-9, lost[0][2]) if lost else (None, "")


def realtime_run(duration_s: float, out: Path, plant: str) -> dict[str, Any]:
    """One real-time run and its figures."""
    output = _sim(out, "--mode", "realtime", "--duration", str(duration_s), "--plant", plant)
    figures = {node: json.loads(text) for node, text in _FIGURES.findall(output)}
    loop = figures["plant"]
    latency = figures["can_bridge" if plant == "can" else "plant"]["sensor_to_valve"]
    processes = json.loads((out / "processes.json").read_text())
    metrics = json.loads((out / "report/metrics.json").read_text())
    held, stale_commands = held_and_stale(out / "bag")
    lost_at_s, lost_reason = front_lost(out / "bag")
    return {
        "steps": loop["steps"],
        "overruns": loop["overruns"],
        "dropped_steps": loop["dropped_steps"],
        "overrun_share": loop["overruns"] / max(1, loop["steps"] + loop["dropped_steps"]),
        "step_lateness_p99_us": loop["step_lateness"]["p99_us"],
        "held_on_stale_inputs": sum(held.values()),
        "held_by_controller": held,
        "stale_commands_dropped": stale_commands,
        "sensor_to_valve_us": latency,
        "cpu_share_of_one_core": {name: p["cpu_s_since_ready"] / p["wall_s_since_ready"]
                                  for name, p in processes.items() if p["wall_s_since_ready"]},
        "true_tracking_error_rms_m": metrics["true_tracking_error_rms_m"],
        "true_tracking_error_max_m": metrics["true_tracking_error_max_m"],
        "front_lost_at_s": lost_at_s,
        "front_lost_reason": lost_reason,
        "collector_pauses": {name: json.loads(text) for name, text in _PAUSES.findall(output)},
    }


def _lost(at_s: float | None) -> str:
    return "never" if at_s is None else f"{at_s:.2f}"


def main(argv: list[str] | None = None) -> int:
    """``bench realtime [--duration S] [--plant sim|can|both] [--json FILE]``."""
    parser = argparse.ArgumentParser(prog="scripts/dcsteer bench realtime")
    parser.add_argument("--duration", type=float, default=60.0, help="seconds of each run (default 60)")
    parser.add_argument("--plant", choices=("sim", "can", "both"), default="both")
    parser.add_argument("--json", type=Path, help="write the results here")
    args = parser.parse_args(argv)
    plants = ("sim", "can") if args.plant == "both" else (args.plant,)
    results: dict[str, Any] = {"benchmark": "realtime", **machine(), "duration_s": args.duration,
                               "scenario": "figure8 at 10 m/s", "targets": TARGETS}
    with tempfile.TemporaryDirectory(prefix="dcsteer-bench-rt-") as tmp:
        _sim(Path(tmp) / "lockstep", "--duration", str(args.duration))
        lockstep = json.loads((Path(tmp) / "lockstep/report/metrics.json").read_text())
        results["lockstep"] = {k: lockstep[k] for k in ("true_tracking_error_rms_m", "true_tracking_error_max_m")}
        results["lockstep"]["front_lost_at_s"], results["lockstep"]["front_lost_reason"] = \
            front_lost(Path(tmp) / "lockstep/bag")
        results["realtime"] = {plant: realtime_run(args.duration, Path(tmp) / plant, plant) for plant in plants}
    rms_lockstep = results["lockstep"]["true_tracking_error_rms_m"]
    rows = [("lockstep: true tracking error rms / max (mm)",
             f"{rms_lockstep * 1e3:5.2f}/{results['lockstep']['true_tracking_error_max_m'] * 1e3:4.2f}", ""),
            ("lockstep: front declared lost at (s)", _lost(results["lockstep"]["front_lost_at_s"]), "never")]
    for plant, run in results["realtime"].items():
        run["tracking_error_rms_ratio"] = run["true_tracking_error_rms_m"] / rms_lockstep
        latency = run["sensor_to_valve_us"]
        rows += [(f"plant {plant}: {name}", value, target) for name, value, target in (
            ("overruns (share of steps)", f"{run['overrun_share']:.4f}", f"<= {TARGETS['overrun_share']}"),
            ("step lateness p99 (us)", f"{run['step_lateness_p99_us']:.0f}", ""),
            ("steps held on stale inputs", f"{run['held_on_stale_inputs']}", "0"),
            *([("commands the bridge dropped as stale", f"{run['stale_commands_dropped']}", "")]
              if plant == "can" else []),
            ("sensor to valve p50 / p99 / max (us)",
             f"{latency['p50_us']:.0f}/{latency['p99_us']:.0f}/{latency['max_us']:.0f}",
             f"p99 <= {TARGETS['sensor_to_valve_p99_us'][plant]}"),
            ("true tracking error rms / max (mm)",
             f"{run['true_tracking_error_rms_m'] * 1e3:5.2f}/{run['true_tracking_error_max_m'] * 1e3:4.2f}", ""),
            ("true tracking error rms, real time / lockstep", f"{run['tracking_error_rms_ratio']:.2f}",
             f"<= {TARGETS['tracking_error_rms_ratio']}"),
            ("front declared lost at (s)", _lost(run["front_lost_at_s"]), "never"),
            *([("  why", run["front_lost_reason"], "")] if run["front_lost_reason"] else []),
            *((f"CPU share of one core, {name}", f"{share:.2f}", "") for name, share in
              run["cpu_share_of_one_core"].items()),
            *((f"collector, {name}: full pauses / longest pause (ms)",
               f"{pauses['2']['count']}/{max(g['max_ms'] for g in pauses.values()):.1f}", "")
              for name, pauses in run["collector_pauses"].items()),
        )]
    return emit_figures(rows, results, args.json)
