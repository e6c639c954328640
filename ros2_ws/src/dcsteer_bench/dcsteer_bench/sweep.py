"""Robustness sweeps: randomly perturbed trucks through the ROS-free loop, one dask.distributed task a run.

``scripts/dcsteer sweep SPEC.yaml [--plants N] [--scheduler ADDRESS] [--out DIR] [--resume]``. A spec::

    seed: 7                      # the plants' draws and the sensor noise
    plants: 100                  # --plants overrides it
    tests: [dlc_low_speed, sine_linear]   # tests of bench_tracking.yaml
    laws: [arc2, pid]
    duration_s: 0                # optional: cut every test to this simulated time (0: the test's own)
    parameters:                  # fields of ros_free_loop.PlantPerturbation; the rest stay nominal
      bulk_modulus_factor: {uniform: [0.6, 1.4]}
      pump_leakage_factor: {loguniform: [0.5, 3.0]}

Plant ``i`` draws its parameters from its own generator, seeded by (seed,
i), so it is the same plant whatever ``--plants`` says; its runs use sensor
noise seed ``seed + i``. Each run (a plant, a test, a law) is a task of
``dask.distributed``: a LocalCluster on 127.0.0.1 with one worker a core by
default, or the cluster of ``--scheduler``. The workers run the same loop
and parameter files as ``bench tracking``. A finished run is written at once
as ``DIR/runs/RUN.parquet``, so ``--resume`` redoes only what is missing; a
run that raises or gives a NaN is a row with its error; a worker that dies
is retried once. At the end ``DIR/sweep.parquet`` holds every row (its
drawn parameters, its seed, the version, its figures) and
``DIR/summary.json`` the distributions per law and test, and ``DIR/report``
the plots and ``report.html`` (:mod:`dcsteer_bench.sweep_report`).
``--rerun RUN`` computes one row again in this process.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dcsteer_common.spec import field_specs, parse_yaml

if TYPE_CHECKING:  # the loop's modules load in the workers and when a sweep runs, not with the command line
    import numpy as np

    from dcsteer_bench.failsafe_sweep import FailsafeSweepSpec
    from dcsteer_bench.ros_free_loop import PlantPerturbation

#: How a parameter may be drawn: uniform, or uniform in its logarithm (a factor from 0.5 to 2 alike both ways).
DISTRIBUTIONS = ("uniform", "loguniform")
_SPEC_KEYS = ("seed", "plants", "tests", "laws", "duration_s", "parameters", "kind")
#: The kinds of sweep: the tracking tests over perturbed plants, or fail-safe drives (dcsteer_bench.failsafe_sweep).
KINDS = ("tracking", "failsafe")
#: How long an unreachable scheduler may take to say so, s.
CONNECT_TIMEOUT_S = 10.0


class SweepError(ValueError):
    """A spec or a command that cannot run; the text names the entry, the value and what is allowed."""


@dataclass(frozen=True)
class Draw:
    """One perturbed parameter: its distribution over [low, high]."""

    parameter: str
    distribution: str
    low: float
    high: float

    def sample(self, rng: np.random.Generator) -> float:
        """One value."""
        if self.distribution == "loguniform":
            return float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))
        return float(rng.uniform(self.low, self.high))


@dataclass(frozen=True)
class SweepSpec:
    """A checked sweep spec (see the module's text)."""

    seed: int
    plants: int
    tests: tuple[str, ...]
    laws: tuple[str, ...]
    duration_s: float
    draws: tuple[Draw, ...]

    def perturbation(self, plant: int, nominal_engine_speed_rpm: float) -> PlantPerturbation:
        """Plant ``plant``'s parameters: the drawn ones, the rest nominal (factors 1, the nominal pump speed)."""
        from dcsteer_bench.ros_free_loop import PlantPerturbation

        rng = draw_generator(self.seed, plant)
        return replace(PlantPerturbation.none(nominal_engine_speed_rpm), **{d.parameter: d.sample(rng)
                                                                            for d in self.draws})

    def run_ids(self) -> list[str]:
        """Every run of the sweep, plant by plant."""
        return [run_id(p, t, law) for p in range(self.plants) for t in self.tests for law in self.laws]

    def row(self, name: str, version: str) -> dict[str, Any]:
        """Run ``name`` (:func:`run_row`)."""
        return run_row(self, name, version)

    def as_json(self) -> dict[str, Any]:
        """The spec as ``spec.json`` holds it."""
        return {"seed": self.seed, "plants": self.plants, "tests": list(self.tests), "laws": list(self.laws),
                "duration_s": self.duration_s,
                "parameters": {d.parameter: {d.distribution: [d.low, d.high]} for d in self.draws}}


def draw_generator(seed: int, index: int) -> np.random.Generator:
    """The generator of draw ``index`` (a plant, a drive): its own stream of ``seed``, whatever the count."""
    import numpy as np

    return np.random.default_rng([seed, index])


def run_id(plant: int, test: str, law: str) -> str:
    """The name of one run (its row, and its file under runs/)."""
    return f"p{plant:05d}-{test}-{law}"


def parse_run_id(name: str) -> tuple[int, str, str]:
    """(plant, test, law) of a run's name; SweepError if it is none."""
    head, _, law = name.rpartition("-")
    plant, _, test = head.partition("-")
    if not (plant.startswith("p") and plant[1:].isdigit() and test and law):
        raise SweepError(f"run {name!r}: a run is named pPLANT-TEST-LAW (p00003-dlc_low_speed-arc2)")
    return int(plant[1:]), test, law


def parse_spec(document: Any, where: str, known_tests: Iterable[str], plants: int | None = None) -> SweepSpec:
    """Check a loaded spec; SweepError names the first fault."""
    if not isinstance(document, Mapping):
        raise SweepError(f"{where}: a sweep spec is a mapping with {', '.join(_SPEC_KEYS)}")
    if document.get("kind", "tracking") != "tracking":
        if document["kind"] in KINDS:
            raise SweepError(f"{where}: a kind: {document['kind']} spec is no tracking sweep (load_spec reads both)")
        raise SweepError(f"{where}: kind = {document['kind']!r}; allowed: {', '.join(KINDS)}")
    unknown = sorted(set(document) - set(_SPEC_KEYS))
    if unknown:
        raise SweepError(f"{where}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(_SPEC_KEYS)}")
    seed, count, duration = document.get("seed", 1), document.get("plants", 10), document.get("duration_s", 0.0)
    count = plants if plants is not None else count
    for name, value, low, high in (("seed", seed, 0, 2**31 - 1), ("plants", count, 1, 1_000_000)):
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise SweepError(f"{where}: {name} = {value!r} must be a whole number in [{low}, {high}]")
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not 0.0 <= duration <= 600.0:
        raise SweepError(f"{where}: duration_s = {duration!r} must be a number of seconds in [0, 600] (0: the "
                         "test's own)")
    from dcsteer_control.steering import CONTROLLERS

    known = list(known_tests)
    tests = named_list(document.get("tests"), "tests", known, where)
    laws = named_list(document.get("laws"), "laws", list(CONTROLLERS), where)
    return SweepSpec(seed, count, tests, laws, float(duration), _draws(document.get("parameters"), where))


def named_list(value: Any, key: str, allowed: list[str], where: str) -> tuple[str, ...]:
    """The names of a spec's list ``key``, checked against ``allowed``, without repeats."""
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise SweepError(f"{where}: {key} must be a non-empty list of names; allowed: {', '.join(allowed)}")
    wrong = [v for v in value if v not in allowed]
    if wrong:
        raise SweepError(f"{where}: {key} {', '.join(wrong)} unknown; allowed: {', '.join(allowed)}")
    return tuple(dict.fromkeys(value))


def _draws(section: Any, where: str) -> tuple[Draw, ...]:
    from dcsteer_bench.ros_free_loop import PlantPerturbation

    ranges = dict(field_specs(PlantPerturbation))
    if not isinstance(section, Mapping) or not section:
        raise SweepError(f"{where}: parameters must map each perturbed parameter to its distribution; allowed: "
                         f"{', '.join(ranges)}")
    draws = []
    for name, entry in section.items():
        if name not in ranges:
            raise SweepError(f"{where}: parameters.{name} is no parameter of the plant; allowed: {', '.join(ranges)}")
        if not isinstance(entry, Mapping) or len(entry) != 1 or next(iter(entry)) not in DISTRIBUTIONS:
            raise SweepError(f"{where}: parameters.{name} = {entry!r}: write {{DISTRIBUTION: [LOW, HIGH]}} with "
                             f"DISTRIBUTION one of {', '.join(DISTRIBUTIONS)}")
        ((distribution, bounds),) = entry.items()
        spec = ranges[name]
        if (not isinstance(bounds, list) or len(bounds) != 2
                or not all(isinstance(b, (int, float)) and not isinstance(b, bool) for b in bounds)):
            raise SweepError(f"{where}: parameters.{name}.{distribution} = {bounds!r} must be [LOW, HIGH]")
        low, high = float(bounds[0]), float(bounds[1])
        if not low < high:
            raise SweepError(f"{where}: parameters.{name}.{distribution} = [{low:g}, {high:g}] is empty or "
                             "inverted; LOW must be below HIGH")
        if (spec.low is not None and low < spec.low) or (spec.high is not None and high > spec.high):
            raise SweepError(f"{where}: parameters.{name}.{distribution} = [{low:g}, {high:g}] leaves the "
                             f"parameter's range {spec.describe_range()}")
        if distribution == "loguniform" and low <= 0.0:
            raise SweepError(f"{where}: parameters.{name}.loguniform = [{low:g}, {high:g}] needs LOW > 0")
        draws.append(Draw(name, distribution, low, high))
    return tuple(draws)


def load_spec(path: Path, plants: int | None = None) -> SweepSpec | FailsafeSweepSpec:
    """The spec in ``path``: a tracking sweep, checked against the installed tracking tests, or (``kind:
    failsafe``) a fail-safe sweep; ``plants`` overrides its count of plants or drives."""
    from dcsteer_bench.bench_tracking import load_bench
    from dcsteer_bench.failsafe_sweep import parse_failsafe_spec

    try:
        document = parse_yaml(path.read_text())
    except OSError as exc:
        raise SweepError(f"sweep spec {path}: {exc.strerror}") from None
    except ValueError as exc:
        raise SweepError(f"sweep spec {path}: not valid YAML: {exc}") from None
    if isinstance(document, Mapping) and document.get("kind") == "failsafe":
        return parse_failsafe_spec(document, str(path), plants)
    _, tests = load_bench()
    return parse_spec(document, str(path), tests, plants)


def run_row(spec: SweepSpec, name: str, version: str) -> dict[str, Any]:
    """Run ``name`` of ``spec`` in the batch loop: its row (an error is a row with ``error`` set)."""
    from dcsteer_bench.bench_tracking import figures, load_bench, simulate_plant

    plant, test_name, law = parse_run_id(name)
    settings, tests = load_bench()
    test = tests[test_name]
    perturbation = spec.perturbation(plant, settings.nominal_engine_speed_rpm)
    row: dict[str, Any] = {"run": name, "plant": plant, "test": test_name, "law": law, "seed": spec.seed + plant,
                           "version": version, **{f"drawn_{d.parameter}": getattr(perturbation, d.parameter)
                                                  for d in spec.draws}}
    start = time.perf_counter()
    try:
        run = simulate_plant(settings, test, law, perturbation, seed=spec.seed + plant,
                             duration_s=spec.duration_s or test.duration_s)
        found = figures(settings, test, run)
        flat = {k: v for k, v in found.items() if k != "true"}
        flat.update({f"true_{k}": v for k, v in found["true"].items()})
        nan = sorted(k for k, v in flat.items() if isinstance(v, float) and math.isnan(v))
        row.update(flat)
        row["error"] = f"NaN in {', '.join(nan)}" if nan else None
    except Exception as exc:  # a run that fails is a row with its error, never a lost task
        row["error"] = f"{type(exc).__name__}: {exc}"
    row["wall_s"] = time.perf_counter() - start
    return row


def write_row(runs_dir: Path, row: Mapping[str, Any]) -> None:
    """``row`` as ``runs_dir/RUN.parquet``, whole or not at all (written aside, then renamed)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    final = runs_dir / f"{row['run']}.parquet"
    partial = final.with_suffix(".partial")
    pq.write_table(pa.Table.from_pylist([dict(row)]), partial)
    os.replace(partial, final)


def finished_runs(runs_dir: Path) -> set[str]:
    """The runs with a row on disk."""
    return {p.stem for p in runs_dir.glob("*.parquet")}


def _client(scheduler: str | None, workers: int) -> Any:
    from dask.distributed import Client, LocalCluster

    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None)
        return Client(cluster)
    try:
        return Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S:g}s")
    except (OSError, TimeoutError) as exc:
        raise SweepError(f"--scheduler {scheduler}: cannot reach the Dask scheduler within "
                         f"{CONNECT_TIMEOUT_S:g} s ({type(exc).__name__}: {exc})") from None


class _Progress:
    """Runs done, failed and left, and the time left, on one line (a line every 5 % when not a terminal)."""

    def __init__(self, total: int, skipped: int) -> None:
        self.total, self.done, self.failed, self.started = total, skipped, 0, time.monotonic()
        self._computed = 0
        self._tty = sys.stderr.isatty()
        self._every = max(1, total // 20)

    def update(self, failed: bool) -> None:
        self.done += 1
        self._computed += 1
        self.failed += failed
        left = self.total - self.done
        eta_s = (time.monotonic() - self.started) / self._computed * left
        line = f"sweep: {self.done}/{self.total} done, {self.failed} failed, {left} left, ~{eta_s / 60:.1f} min left"
        if self._tty:
            print(f"\r{line}", end="" if left else "\n", file=sys.stderr, flush=True)
        elif left == 0 or self._computed % self._every == 0:
            print(line, file=sys.stderr, flush=True)


def run_sweep(spec: SweepSpec | FailsafeSweepSpec, out: Path, *, resume: bool, scheduler: str | None = None,
              workers: int | None = None, spec_path: Path | None = None) -> dict[str, Any]:
    """Every run of ``spec`` not yet in ``out`` (``resume``), then the table, the summary and the report
    (``out/report``, its reproducing commands naming ``spec_path``); what was done."""
    from dcsteer_bench import failsafe_sweep
    from dcsteer_bench.bench_tracking import load_bench, machine
    from dcsteer_bench.sweep_report import write_sweep_report

    runs_dir = out / "runs"
    done = finished_runs(runs_dir)
    if done and not resume:
        raise SweepError(f"{out} holds a sweep already; give --resume to finish it, or another --out")
    runs_dir.mkdir(parents=True, exist_ok=True)
    (out / "spec.json").write_text(json.dumps(spec.as_json(), indent=2))
    version = machine()["commit"] or "unknown"
    wanted = spec.run_ids()
    todo = [r for r in wanted if r not in done]
    progress = _Progress(len(wanted), len(wanted) - len(todo))
    computing = time.monotonic()
    if todo:
        from dask.distributed import as_completed

        client = _client(scheduler, workers or os.cpu_count() or 1)
        try:
            futures = [client.submit(spec.row, name, version, key=f"dcsteer-{name}", retries=1, pure=False)
                       for name in todo]
            for future in as_completed(futures):
                try:
                    row = future.result()
                except Exception as exc:  # the worker died twice: said, and a row of its own
                    name = str(future.key).removeprefix("dcsteer-")
                    row = {"run": name, "error": f"worker lost twice: {type(exc).__name__}: {exc}"}
                write_row(runs_dir, row)
                progress.update(row.get("error") is not None)
        finally:
            client.close()
            if scheduler is None and client.cluster is not None:
                client.cluster.close()
    computed_s = time.monotonic() - computing  # Dask's part: the cluster's start, the runs, its close
    rows = _write_table(out, runs_dir, spec)
    if isinstance(spec, failsafe_sweep.FailsafeSweepSpec):
        summary = failsafe_sweep.summarize(rows, spec)
        failsafe_sweep.write_report(rows, spec, summary, out / "report", spec_path=spec_path)
    else:
        summary = _summarize(rows, spec)
        _, tests = load_bench()
        write_sweep_report(rows, spec.as_json(), summary, {name: test.unit for name, test in tests.items()},
                           out / "report", spec_path=spec_path)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return {"computed": len(todo), "skipped": len(wanted) - len(todo), "computed_s": computed_s, **summary}


def _write_table(out: Path, runs_dir: Path, spec: SweepSpec | FailsafeSweepSpec) -> list[dict[str, Any]]:
    """``sweep.parquet``: every row of the spec's runs on disk; the rows."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    wanted = set(spec.run_ids())
    tables = [pq.read_table(p) for p in sorted(runs_dir.glob("*.parquet")) if p.stem in wanted]
    table = pa.concat_tables(tables, promote_options="default")
    pq.write_table(table, out / "sweep.parquet")
    return list(table.to_pylist())


def _summarize(rows: list[dict[str, Any]], spec: SweepSpec) -> dict[str, Any]:
    """The true RMS error's distribution per law and test."""
    import numpy as np

    from dcsteer_bench.sweep_report import finished_rows, worst_runs

    groups: dict[str, Any] = {}
    for law in spec.laws:
        for test in spec.tests:
            mine = [r for r in rows if r.get("law") == law and r.get("test") == test]
            errors = np.array([r["true_rms"] for r in finished_rows(rows, law, test)])
            groups[f"{law}/{test}"] = {
                "runs": len(mine), "failed": sum(r.get("error") is not None for r in mine),
                "true_rms_p50": float(np.percentile(errors, 50)) if errors.size else None,
                "true_rms_p95": float(np.percentile(errors, 95)) if errors.size else None,
                "true_rms_max": float(errors.max()) if errors.size else None,
                "worst_runs": [r["run"] for r in worst_runs(rows, law, test)],
            }
    return {"rows": len(rows), "groups": groups}


def table_text(summary: Mapping[str, Any], unit_of: Mapping[str, str]) -> str:
    """The summary as a table: runs, failures and the true RMS error's p50, p95 and max per law and test."""
    lines = [f"{'law/test':36} {'runs':>5} {'failed':>6} {'p50':>9} {'p95':>9} {'max':>9}  unit"]
    for key, group in summary["groups"].items():
        values = [group[k] for k in ("true_rms_p50", "true_rms_p95", "true_rms_max")]
        cells = " ".join(f"{v:9.3f}" if v is not None else f"{'-':>9}" for v in values)
        lines.append(f"{key:36} {group['runs']:5d} {group['failed']:6d} {cells}  {unit_of[key.split('/')[1]]}")
    return "\n".join(lines)


def add_parser(sub: Any) -> None:
    """The ``sweep`` subcommand of ``scripts/dcsteer``."""
    parser = sub.add_parser("sweep", help="robustness sweep: random perturbed trucks, or fail-safe drives (kind: "
                                          "failsafe), through the ROS-free loop on Dask, results as Parquet")
    parser.add_argument("spec", type=Path, help="the sweep spec (YAML)")
    parser.add_argument("--plants", type=int, help="how many plants, or drives of a fail-safe sweep (default: "
                                                   "the spec's)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler (tcp://HOST:8786); "
                                                                  "default: a LocalCluster on 127.0.0.1")
    parser.add_argument("--workers", type=int, help="workers of the LocalCluster (default: one a core)")
    parser.add_argument("--out", type=Path, help="the sweep's directory (default: runs/sweep-<spec name>)")
    parser.add_argument("--resume", action="store_true", help="finish a sweep that was stopped: redo nothing done")
    parser.add_argument("--rerun", metavar="RUN", help="compute one run again here and print its row")
    parser.set_defaults(func=run_command)


def run_command(args: argparse.Namespace) -> int:
    """``scripts/dcsteer sweep``: exit code 0, or 2 and the reason for a refused spec or command."""
    from dcsteer_bench import failsafe_sweep
    from dcsteer_bench.bench_tracking import load_bench, machine

    try:
        spec = load_spec(args.spec, args.plants)
        if args.rerun:
            if args.rerun not in spec.run_ids():
                raise SweepError(f"--rerun {args.rerun}: not a run of {args.spec}")
            print(json.dumps(spec.row(args.rerun, machine()["commit"] or "unknown"), indent=2, default=str))
            return 0
        if args.workers is not None and args.workers < 1:
            raise SweepError(f"--workers {args.workers}: at least 1")
        out = (args.out or Path.cwd() / "runs" / f"sweep-{args.spec.stem}").resolve()
        done = run_sweep(spec, out, resume=args.resume, scheduler=args.scheduler, workers=args.workers,
                         spec_path=args.spec)
    except SweepError as exc:
        print(f"dcsteer sweep: refused: {exc}", file=sys.stderr)
        return 2
    if isinstance(spec, failsafe_sweep.FailsafeSweepSpec):
        print(failsafe_sweep.table_text(done))
    else:
        _, tests = load_bench()
        print(table_text(done, {name: test.unit for name, test in tests.items()}))
    print(f"dcsteer sweep: {done['computed']} run(s) computed, {done['skipped']} already done; "
          f"table {out / 'sweep.parquet'}, summary {out / 'summary.json'}, report {out / 'report/report.html'}")
    return 0
