"""Benchmark of the ROS-free core alone: a 20 s double lane change, measured and stepped every 1 ms.

The commands are held (valve at 0 V, the charge pump at its appendix A.2.1
speed): the fixed-step integration costs the same whatever they are, and the
closed loop with the real controllers is dcsteer_bench.ros_free_loop's (its
benchmark, dcsteer_bench.bench_tracking, reports its wall time).

``main(["--json", FILE])`` prints the real-time factor (simulated seconds per
wall second, median of several runs) and the integration step, and writes
them as JSON.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from dcsteer_plant.driver import Scenario
from dcsteer_plant.truck import IDLE_COMMANDS, Truck
from dcsteer_plant.truck_parameters import fl60_parameters

CONTROL_PERIOD_S = 1e-3
# Appendix A.2.1: the charge pump speed for a full swash-plate swing in 0.15 s.
HELD_COMMANDS = replace(IDLE_COMMANDS, charge_pump_speed_rpm=4562.0)


def measure(actuator: str, duration_s: float, runs: int) -> dict[str, object]:
    """Real-time factors of ``runs`` double lane changes of ``duration_s``."""
    params = fl60_parameters(actuator)
    scenario = Scenario("double_lane_change", 15.0, 2500.0, 3.5, 0.0, 0.0)
    factors = []
    for run_index in range(runs):
        truck = Truck(params, scenario, seed=run_index)
        start = time.perf_counter()
        for _ in range(round(duration_s / CONTROL_PERIOD_S)):
            truck.measure()
            truck.step(HELD_COMMANDS, CONTROL_PERIOD_S)
        factors.append(duration_s / (time.perf_counter() - start))
    return {
        "actuator": actuator,
        "scenario": "double_lane_change",
        "simulated_s": duration_s,
        "runs": runs,
        "control_period_s": CONTROL_PERIOD_S,
        "integration_step_s": CONTROL_PERIOD_S / params.integrator.substeps,
        "integrator": "BDF2 (hydraulics, piston), exact ZOH (valve), Heun (vehicle)",
        "real_time_factor_median": statistics.median(factors),
        "real_time_factors": factors,
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``bench_plant [--json FILE] [--runs N] [--duration S]``."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--json", type=Path, help="write the results here")
    parser.add_argument("--runs", type=int, default=5, help="runs per configuration (median taken)")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run")
    args = parser.parse_args(argv)
    results = [measure(actuator, args.duration, args.runs) for actuator in ("single_rack", "linear")]
    print(f"{'actuator':<12} {'median RTF':>10} {'step (s)':>10} {'runs':>5}")
    for r in results:
        rtf, step = r["real_time_factor_median"], r["integration_step_s"]
        print(f"{r['actuator']!s:<12} {rtf:>10.1f} {step:>10.4g} {r['runs']:>5}")
    if args.json is not None:
        document = {"machine": platform.platform(), "python": platform.python_version(), "plant_core": results}
        args.json.write_text(json.dumps(document, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
