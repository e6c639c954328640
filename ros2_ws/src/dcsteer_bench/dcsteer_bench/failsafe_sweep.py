"""Fail-safe sweeps: random drives, faults and fault times through the ROS-free loop, each under every fallback.

A spec (``kind: failsafe``; the rest as :mod:`dcsteer_bench.sweep`'s)::

    kind: failsafe
    seed: 3
    drives: 100                  # --plants overrides it
    manoeuvres: [lane_keep, lane_keep_curve, double_lane_change]   # sim's scenarios with a path
    faults: [pump_loss, "hose_burst:ab", "sensor_stuck:piston_position"]   # KIND[:TARGET[:MAGNITUDE]]
    fallbacks: [rear_axle, clutch, braking]
    speed_m_s: [10, 25]          # drawn uniform
    fault_at_s: [1, 4]           # drawn uniform
    duration_s: 12

Drive ``i`` draws its manoeuvre, fault, speed and fault time from its own
generator, seeded by (seed, i); each of its runs, one a fallback, uses
sensor-noise seed ``seed + i``. A fallback is forced as ``bench failsafe``
forces it (:func:`dcsteer_bench.bench_failsafe.fallback_setup`): the rear
axle is the supervisor's own choice; the clutch, with the rear actuator
lost at the same time; differential braking, with no clutch fitted either.
A run keeps its lane when the front axle's largest distance from the
manoeuvre's path after the fault is at most half the lane's width less half
the truck's (scenarios.yaml: (3.66 - 2.44) / 2 = 0.61 m): the body stays
within the lane's lines.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dcsteer_bench.sweep import SweepError, draw_generator, named_list

#: The fallbacks a sweep can force, as bench failsafe forces them.
FALLBACKS = ("rear_axle", "clutch", "braking")
#: The scenarios of `sim` whose driver follows a path, so that a lane exists to keep.
MANOEUVRES = ("lane_keep", "lane_keep_curve", "double_lane_change")
SPEC_KEYS = ("kind", "seed", "drives", "manoeuvres", "faults", "fallbacks", "speed_m_s", "fault_at_s", "duration_s")
#: The speeds and fault times a spec may draw from, and the longest run, s.
SPEED_RANGE_M_S = (1.0, 35.0)
FAULT_AT_RANGE_S = (0.5, 60.0)
DURATION_RANGE_S = (1.0, 120.0)
#: Worst runs listed per fallback.
WORST_SHOWN = 10


@dataclass(frozen=True)
class Drive:
    """One drawn drive: the manoeuvre, the fault that loses the front, the speed and the fault's time."""

    manoeuvre: str
    fault: str
    speed_m_s: float
    fault_at_s: float


@dataclass(frozen=True)
class FailsafeSweepSpec:
    """A checked fail-safe sweep spec (see the module's text)."""

    seed: int
    drives: int
    manoeuvres: tuple[str, ...]
    faults: tuple[str, ...]
    fallbacks: tuple[str, ...]
    speed_m_s: tuple[float, float]
    fault_at_s: tuple[float, float]
    duration_s: float

    def drive(self, index: int) -> Drive:
        """Drive ``index``: the same whatever ``drives`` says."""
        rng = draw_generator(self.seed, index)
        return Drive(str(rng.choice(self.manoeuvres)), str(rng.choice(self.faults)),
                     float(rng.uniform(*self.speed_m_s)), float(rng.uniform(*self.fault_at_s)))

    def run_ids(self) -> list[str]:
        """Every run of the sweep, drive by drive."""
        return [run_id(d, fallback) for d in range(self.drives) for fallback in self.fallbacks]

    def row(self, name: str, version: str) -> dict[str, Any]:
        """Run ``name`` (:func:`run_row`)."""
        return run_row(self, name, version)

    def as_json(self) -> dict[str, Any]:
        """The spec as ``spec.json`` holds it."""
        return {"kind": "failsafe", "seed": self.seed, "drives": self.drives, "manoeuvres": list(self.manoeuvres),
                "faults": list(self.faults), "fallbacks": list(self.fallbacks), "speed_m_s": list(self.speed_m_s),
                "fault_at_s": list(self.fault_at_s), "duration_s": self.duration_s}


def run_id(drive: int, fallback: str) -> str:
    """The name of one run (its row, and its file under runs/)."""
    return f"d{drive:05d}-{fallback}"


def parse_run_id(name: str) -> tuple[int, str]:
    """(drive, fallback) of a run's name; SweepError if it is none."""
    head, _, fallback = name.partition("-")
    if not (head.startswith("d") and head[1:].isdigit() and fallback):
        raise SweepError(f"run {name!r}: a fail-safe run is named dDRIVE-FALLBACK (d00003-clutch)")
    return int(head[1:]), fallback


def _interval(value: Any, key: str, allowed: tuple[float, float], where: str) -> tuple[float, float]:
    low, high = allowed
    if (not isinstance(value, list) or len(value) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        raise SweepError(f"{where}: {key} = {value!r} must be [LOW, HIGH] within [{low:g}, {high:g}]")
    if not value[0] < value[1]:
        raise SweepError(f"{where}: {key} = [{value[0]:g}, {value[1]:g}] is empty or inverted; LOW must be below HIGH")
    if value[0] < low or value[1] > high:
        raise SweepError(f"{where}: {key} = [{value[0]:g}, {value[1]:g}] leaves the allowed [{low:g}, {high:g}]")
    return float(value[0]), float(value[1])


def _faults(value: Any, where: str) -> tuple[str, ...]:
    """The spec's faults, each one that loses the front (a front fault of bench failsafe's matrix, any magnitude)."""
    from dcsteer_bench.bench_failsafe import MATRIX_FAULTS
    from dcsteer_plant.fault_schedule import parse_fault

    front = {(m.kind, m.target) for m in MATRIX_FAULTS if m.front}
    allowed = ", ".join(sorted(f"{kind}:{target}" if target else kind for kind, target in front))
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise SweepError(f"{where}: faults must be a non-empty list of KIND[:TARGET[:MAGNITUDE]]; allowed: {allowed}")
    for text in value:
        if "@" in text:
            raise SweepError(f"{where}: faults entry {text!r}: the time is drawn (fault_at_s), write no @SECONDS")
        try:
            fault = parse_fault(f"{text}@0")
        except ValueError as exc:
            raise SweepError(f"{where}: faults entry {text!r}: {exc}") from None
        if not fault.active or (fault.kind, fault.target) not in front:
            raise SweepError(f"{where}: faults entry {text!r} does not lose the front; allowed: {allowed}")
    return tuple(dict.fromkeys(value))


def parse_failsafe_spec(document: Mapping[str, Any], where: str, drives: int | None = None) -> FailsafeSweepSpec:
    """Check a loaded ``kind: failsafe`` spec; SweepError names the first fault."""
    unknown = sorted(set(document) - set(SPEC_KEYS))
    if unknown:
        raise SweepError(f"{where}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(SPEC_KEYS)}")
    seed, count = document.get("seed", 1), document.get("drives", 10)
    count = drives if drives is not None else count
    for name, value, low, high in (("seed", seed, 0, 2**31 - 1), ("drives", count, 1, 1_000_000)):
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise SweepError(f"{where}: {name} = {value!r} must be a whole number in [{low}, {high}]")
    duration = document.get("duration_s", 12.0)
    low_s, high_s = DURATION_RANGE_S
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not low_s <= duration <= high_s:
        raise SweepError(f"{where}: duration_s = {duration!r} must be a number of seconds in [{low_s:g}, {high_s:g}]")
    fault_at = _interval(document.get("fault_at_s"), "fault_at_s", FAULT_AT_RANGE_S, where)
    if fault_at[1] >= duration:
        raise SweepError(f"{where}: fault_at_s up to {fault_at[1]:g} s leaves nothing of a {duration:g} s run after "
                         "the fault; make duration_s longer or the faults earlier")
    return FailsafeSweepSpec(
        seed, count, named_list(document.get("manoeuvres"), "manoeuvres", list(MANOEUVRES), where),
        _faults(document.get("faults"), where), named_list(document.get("fallbacks"), "fallbacks", list(FALLBACKS),
                                                           where),
        _interval(document.get("speed_m_s"), "speed_m_s", SPEED_RANGE_M_S, where), fault_at, float(duration))


def run_row(spec: FailsafeSweepSpec, name: str, version: str) -> dict[str, Any]:
    """Run ``name`` of ``spec`` in the ROS-free loop: its row (an error is a row with ``error`` set)."""
    import numpy as np

    from dcsteer_bench.bench_failsafe import fallback_setup, front_axle_path_offset_m
    from dcsteer_bench.ros_free_loop import run_closed_loop
    from dcsteer_failsafe.supervisor import Mode
    from dcsteer_plant.fault_schedule import parse_fault
    from dcsteer_plant.scenario_presets import preset_scenario, road
    from dcsteer_plant.truck_parameters import fl60_parameters

    index, fallback = parse_run_id(name)
    drive = spec.drive(index)
    row: dict[str, Any] = {"run": name, "drive": index, "fallback": fallback, "seed": spec.seed + index,
                           "version": version, "manoeuvre": drive.manoeuvre, "fault": drive.fault,
                           "speed_m_s": drive.speed_m_s, "fault_at_s": drive.fault_at_s}
    start = time.perf_counter()
    try:
        scenario = preset_scenario(drive.manoeuvre, drive.speed_m_s)
        controllers, faults = fallback_setup(fallback, parse_fault(f"{drive.fault}@{drive.fault_at_s}"))
        truck = fl60_parameters("single_rack")
        run = run_closed_loop(truck, scenario, controllers, spec.duration_s, spec.seed + index, faults=faults)
        after = run.time_s >= drive.fault_at_s
        offset = front_axle_path_offset_m(truck, scenario, run, after)
        margin = road().lane_margin_m
        left_normal = next((t for t, mode, _ in run.failsafe_changes
                            if t >= drive.fault_at_s and mode != Mode.NORMAL.name), None)
        row.update(front_axle_offset_max_m=offset, kept_lane=bool(offset <= margin), lane_margin_m=margin,
                   detected_after_s=None if left_normal is None else left_normal - drive.fault_at_s,
                   final_mode=Mode(int(run.failsafe_mode[-1])).name,
                   worst_mode=Mode(int(np.max(run.failsafe_mode[after]))).name)
        row["error"] = "NaN in front_axle_offset_max_m" if math.isnan(offset) else None
    except Exception as exc:  # a run that fails is a row with its error, never a lost task
        row["error"] = f"{type(exc).__name__}: {exc}"
    row["wall_s"] = time.perf_counter() - start
    return row


def finished(rows: Iterable[Mapping[str, Any]], fallback: str) -> list[Mapping[str, Any]]:
    """The runs of ``fallback`` that finished with a finite offset."""
    return [r for r in rows if r.get("fallback") == fallback and r.get("error") is None
            and r.get("front_axle_offset_max_m") is not None and math.isfinite(r["front_axle_offset_max_m"])]


def worst(rows: Iterable[Mapping[str, Any]], fallback: str) -> list[Mapping[str, Any]]:
    """The WORST_SHOWN runs of ``fallback`` that strayed furthest, worst first."""
    return sorted(finished(rows, fallback), key=lambda r: -float(r["front_axle_offset_max_m"]))[:WORST_SHOWN]


def summarize(rows: Sequence[Mapping[str, Any]], spec: FailsafeSweepSpec) -> dict[str, Any]:
    """Per fallback: runs, failures, the share that kept the lane, the offset's p50, p95 and maximum, the worst
    runs; and the share kept per fallback and manoeuvre."""
    import numpy as np

    groups: dict[str, Any] = {}
    for fallback in spec.fallbacks:
        mine = [r for r in rows if r.get("fallback") == fallback]
        good = finished(rows, fallback)
        offsets = np.array([r["front_axle_offset_max_m"] for r in good])
        groups[fallback] = {
            "runs": len(mine), "failed": sum(r.get("error") is not None for r in mine),
            "kept_lane_share": float(np.mean([r["kept_lane"] for r in good])) if good else None,
            "offset_p50_m": float(np.percentile(offsets, 50)) if offsets.size else None,
            "offset_p95_m": float(np.percentile(offsets, 95)) if offsets.size else None,
            "offset_max_m": float(offsets.max()) if offsets.size else None,
            "worst_runs": [r["run"] for r in worst(rows, fallback)],
            "kept_lane_share_by_manoeuvre": {
                m: float(np.mean(kept)) if (kept := [r["kept_lane"] for r in good if r["manoeuvre"] == m]) else None
                for m in spec.manoeuvres},
        }
    return {"rows": len(rows), "groups": groups}


def table_text(summary: Mapping[str, Any]) -> str:
    """The summary as a table: per fallback, runs, failures, the share kept in lane and the offset's figures."""
    lines = [f"{'fallback':12} {'runs':>5} {'failed':>6} {'kept lane':>9} {'p50 m':>7} {'p95 m':>7} {'max m':>7}"]
    for fallback, g in summary["groups"].items():
        kept = "-" if g["kept_lane_share"] is None else f"{g['kept_lane_share']:.1%}"
        cells = " ".join(f"{v:7.2f}" if v is not None else f"{'-':>7}"
                         for v in (g["offset_p50_m"], g["offset_p95_m"], g["offset_max_m"]))
        lines.append(f"{fallback:12} {g['runs']:5d} {g['failed']:6d} {kept:>9} {cells}")
    return "\n".join(lines)


def _plots(rows: Sequence[Mapping[str, Any]], spec: FailsafeSweepSpec, margin_m: float, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from dcsteer_bench.sweep_report import ecdf

    fig, (hist, cdf) = plt.subplots(1, 2, figsize=(10, 3.4))
    # Kept lanes are centimetres off, lost ones tens of metres: log-spaced bins, from 1 mm.
    everything = [max(1e-3, float(r["front_axle_offset_max_m"])) for f in spec.fallbacks for r in finished(rows, f)]
    bins = np.logspace(-3, math.log10(max([1.0, *everything])), 30)
    for fallback in spec.fallbacks:
        offsets = [max(1e-3, float(r["front_axle_offset_max_m"])) for r in finished(rows, fallback)]
        if not offsets:
            continue
        hist.hist(offsets, bins=bins, histtype="step", linewidth=1.5, label=fallback)
        x, p = ecdf(offsets)
        kept = sum(o <= margin_m for o in offsets) / len(offsets)
        cdf.step(x, p, where="post", label=f"{fallback}: {kept:.0%} kept the lane")
    for ax in (hist, cdf):
        ax.set_xscale("log")
        ax.axvline(margin_m, color="k", linestyle="--", linewidth=1)
        ax.set_xlabel("front axle's largest offset from the path after the fault, m")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    hist.set_title("offset over the drives (dashed: the lane's margin)")
    hist.set_ylabel("runs")
    cdf.set_title("empirical CDF")
    cdf.set_ylabel("share of runs at most")
    fig.tight_layout()
    distribution = out / "distribution_offset.png"
    fig.savefig(distribution, dpi=90)
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
    for ax, drawn, label in ((axes[0], "speed_m_s", "speed, m/s"), (axes[1], "fault_at_s", "fault at, s")):
        for fallback in spec.fallbacks:
            good = finished(rows, fallback)
            ax.scatter([r[drawn] for r in good], [r["front_axle_offset_max_m"] for r in good], s=10, label=fallback)
        ax.axhline(margin_m, color="k", linestyle="--", linewidth=1)
        ax.set_xlabel(label)
        ax.set_ylabel("front axle offset, m")
        ax.set_yscale("log")  # a fallback that keeps the lane and one that leaves the road differ by 100x
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle("offset against each drawn figure", fontsize=10)
    fig.tight_layout()
    sensitivity = out / "sensitivity_offset.png"
    fig.savefig(sensitivity, dpi=90)
    plt.close(fig)
    return [distribution, sensitivity]


def write_report(rows: Sequence[Mapping[str, Any]], spec: FailsafeSweepSpec, summary: Mapping[str, Any], out: Path,
                 *, spec_path: Path | None = None) -> Path:
    """The PNGs and ``report.html`` of a fail-safe sweep's ``rows`` into ``out``; the HTML's path."""
    import base64
    import html

    from dcsteer_bench.sweep_report import cell_text, html_table

    out.mkdir(parents=True, exist_ok=True)
    margins = {float(r["lane_margin_m"]) for r in rows if r.get("lane_margin_m") is not None}
    margin_m = margins.pop() if len(margins) == 1 else math.nan
    plots = _plots(rows, spec, margin_m, out)
    command = f"scripts/dcsteer sweep {spec_path or 'SPEC.yaml'} --rerun"
    groups = summary["groups"]
    kept = [[f, g["runs"], g["failed"], "-" if g["kept_lane_share"] is None else f"{g['kept_lane_share']:.1%}",
             *(cell_text(g[k]) if g[k] is not None else "-" for k in ("offset_p50_m", "offset_p95_m", "offset_max_m"))]
            for f, g in groups.items()]
    sections = ["<h2>Per fallback: the share that kept the lane, the front axle's offset (m)</h2>"
                + html_table(["fallback", "runs", "failed", "kept the lane", "p50", "p95", "max"], kept),
                "<h2>Share that kept the lane, per fallback and manoeuvre</h2>"
                + html_table(["fallback", *spec.manoeuvres],
                             [[f, *("-" if g["kept_lane_share_by_manoeuvre"][m] is None
                                    else f"{g['kept_lane_share_by_manoeuvre'][m]:.0%}" for m in spec.manoeuvres)]
                              for f, g in groups.items()])]
    columns = ["run", "offset m", "manoeuvre", "fault", "speed m/s", "fault at s", "final mode", "reproduce"]
    for fallback in spec.fallbacks:
        body = [[r["run"], cell_text(r["front_axle_offset_max_m"]), r["manoeuvre"], r["fault"],
                 cell_text(r["speed_m_s"]), cell_text(r["fault_at_s"]), r["final_mode"], f"{command} {r['run']}"]
                for r in worst(rows, fallback)]
        if body:
            sections.append(f"<h3>Furthest runs: {html.escape(fallback)}</h3>" + html_table(columns, body))
    failed = [r for r in rows if r.get("error") is not None]
    if failed:
        sections.append("<h2>Failed runs</h2>" + html_table(["run", "error"], [[r["run"], r["error"]] for r in failed]))
    images = "".join(f'<h3>{p.stem.replace("_", " ")}</h3><img alt="{p.stem}" '
                     f'src="data:image/png;base64,{base64.b64encode(p.read_bytes()).decode()}">' for p in plots)
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>dcsteer fail-safe sweep</title></head><body>"
            f"<h1>dcsteer fail-safe sweep</h1><p>{spec.drives} drives, seed {spec.seed}: "
            f"{html.escape(', '.join(spec.manoeuvres))} at {spec.speed_m_s[0]:g}-{spec.speed_m_s[1]:g} m/s, "
            f"{html.escape(', '.join(spec.faults))} at {spec.fault_at_s[0]:g}-{spec.fault_at_s[1]:g} s, each "
            f"under {html.escape(', '.join(spec.fallbacks))}; {len(rows)} runs, {len(failed)} failed. A run keeps "
            f"its lane with the front axle at most {margin_m:.2f} m off the path after the fault.</p>"
            f"{''.join(sections)}{images}</body></html>")
    path = out / "report.html"
    path.write_text(page)
    return path
