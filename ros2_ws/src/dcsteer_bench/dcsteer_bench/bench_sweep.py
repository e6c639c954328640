"""``scripts/dcsteer bench sweep``: what Dask costs a robustness sweep, and how long the full one takes here.

The same runs of ``sweep_robustness.yaml`` (its first ``--plants`` plants,
every test and law) three times, in turn: one after the other in this
process (:func:`dcsteer_bench.sweep.run_row`, the loop's own rate), in a
pool of plain processes, one a core (what the machine's cores give in
parallel, without Dask), then as a sweep on a LocalCluster of one worker a
core (:func:`dcsteer_bench.sweep.run_sweep`, rows written and the report
drawn as a user's sweep does; Dask's part timed without the table and the
report). Figures: runs per second per core of each, Dask's overhead against
the single process (the target) and against the plain pool, and a sweep
of 1,000 plants (the spec's tests and laws) extrapolated at the cluster's
rate, against the targets.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

#: Targets: Dask's overhead per core, and a sweep of FULL_SWEEP_PLANTS plants (the spec's tests and laws) here, s.
TARGETS = {"dask_overhead": 0.10, "full_sweep_s": 1800.0}
FULL_SWEEP_PLANTS = 1000


def main(argv: list[str] | None = None) -> int:
    """``bench sweep [--plants N] [--json FILE]``."""
    from dcsteer_bench.figure_table import emit_figures, machine
    from dcsteer_bench.sweep import SweepSpec, load_spec, run_sweep
    from dcsteer_common.config import share_path

    parser = argparse.ArgumentParser(prog="scripts/dcsteer bench sweep")
    parser.add_argument("--plants", type=int, default=4, help="plants of the spec to time (default 4)")
    parser.add_argument("--json", type=Path, help="write the results here")
    args = parser.parse_args(argv)
    if args.plants < 1:
        parser.error(f"--plants {args.plants}: at least 1")
    spec_path = share_path("dcsteer_bench", "config/sweep_robustness.yaml")
    spec = load_spec(spec_path, args.plants)
    if not isinstance(spec, SweepSpec):
        raise SystemExit(f"{spec_path}: bench sweep times a tracking sweep, not a fail-safe one")
    runs = spec.run_ids()
    cores = os.cpu_count() or 1
    host = machine()
    start = time.perf_counter()
    serial = [spec.row(name, host["commit"] or "unknown") for name in runs]
    serial_s = time.perf_counter() - start
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=cores) as pool:
        list(pool.map(spec.row, runs, [host["commit"] or "unknown"] * len(runs)))
    pool_s = time.perf_counter() - start
    with tempfile.TemporaryDirectory(prefix="dcsteer-bench-sweep-") as tmp:
        start = time.perf_counter()
        done = run_sweep(spec, Path(tmp) / "sweep", resume=False, workers=cores)
        dask_s = time.perf_counter() - start
        in_workers_s = sum(pq.read_table(Path(tmp) / "sweep/sweep.parquet").column("wall_s").to_pylist())
    # What a run costs in a worker against in this process, and the rest of Dask's part: its start and close,
    # paid once a sweep (each worker a fresh interpreter importing the loop), so a long sweep amortizes it.
    run_in_worker_ratio = in_workers_s / sum(r["wall_s"] for r in serial)
    fixed_s = done["computed_s"] - in_workers_s / cores
    failed = sum(r["error"] is not None for r in serial)
    serial_rate = len(runs) / serial_s
    # Dask's rate over its own part (cluster start, runs, close); the table and the report come after it.
    dask_rate_per_core = len(runs) / done["computed_s"] / cores
    pool_rate_per_core = len(runs) / pool_s / cores
    full_runs = FULL_SWEEP_PLANTS * len(spec.tests) * len(spec.laws)
    results: dict[str, Any] = {
        "benchmark": "sweep", **host, "spec": spec_path.name, "plants_timed": args.plants,
        "runs": len(runs), "failed_serial": failed, "failed_dask": sum(g["failed"] for g in done["groups"].values()),
        "serial_s": serial_s, "dask_s": done["computed_s"], "table_and_report_s": dask_s - done["computed_s"],
        "serial_runs_per_s": serial_rate, "pool_s": pool_s, "pool_runs_per_s_per_core": pool_rate_per_core,
        "dask_overhead_over_pool": 1.0 - dask_rate_per_core / pool_rate_per_core,
        "run_in_worker_ratio": run_in_worker_ratio, "dask_fixed_s": fixed_s,
        "dask_runs_per_s_per_core": dask_rate_per_core, "dask_overhead": 1.0 - dask_rate_per_core / serial_rate,
        "full_sweep_runs": full_runs, "full_sweep_s": full_runs / (dask_rate_per_core * cores), "targets": TARGETS,
    }
    rows = [
        (f"runs ({args.plants} plants x tests x laws), failed", f"{len(runs)}, {failed}", ""),
        ("one process: runs per second", f"{serial_rate:.3f}", ""),
        (f"{cores} plain processes: runs per second per core", f"{pool_rate_per_core:.3f}", ""),
        (f"LocalCluster, {cores} workers: runs per second per core", f"{dask_rate_per_core:.3f}", ""),
        ("Dask's overhead per core, against one process", f"{results['dask_overhead']:.3f}",
         f"<= {TARGETS['dask_overhead']:g}"),
        ("Dask's overhead per core, against the plain processes", f"{results['dask_overhead_over_pool']:.3f}", ""),
        ("a run in a worker, against in one process (time)", f"{run_in_worker_ratio:.3f}", ""),
        ("the cluster's start and close, once a sweep (s)", f"{fixed_s:.1f}", ""),
        (f"{FULL_SWEEP_PLANTS} plants ({full_runs} runs) at that rate, min", f"{results['full_sweep_s'] / 60:.1f}",
         f"<= {TARGETS['full_sweep_s'] / 60:g}"),
    ]
    return emit_figures(rows, results, args.json)
