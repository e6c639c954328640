"""The benchmark tables of docs/, generated from the benchmarks' JSON, so that a figure there cannot be stale.

A page marks each generated table with

    <!-- generated: NAME -->
    ...
    <!-- end generated -->

and :func:`render_page` fills it from ``docs/benchmarks/*.json`` with the
renderer NAME of :data:`TABLES`. ``scripts/dcsteer docs-tables`` rewrites the
pages after a benchmark run; ``--check`` (and the test suite) fails when a
page differs from what its JSON gives.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

from dcsteer_failsafe.supervisor import Mode

#: The pages with generated tables, relative to docs/.
PAGES = ("benchmarks.md", "failsafe.md", "sweeps.md")
_BLOCK = re.compile(r"(<!-- generated: (?P<name>[a-z_]+) -->\n)(?P<body>.*?)(<!-- end generated -->)", re.S)

#: bench tracking's tests in the order of the table, with the figure of chapter 5 each stands for.
_TRACKING_TESTS = {
    "sine_sim": "sinusoid (5.8)", "square_sim": "square (5.9)", "sine_single_rack": "single-rack sinusoid, deg (5.11)",
    "square_single_rack": "single-rack square, deg (5.12)", "sine_linear": "linear sinusoid (5.14)",
    "step_linear": "linear step (5.15)", "dlc_low_speed": "low-speed double lane change (5.17)",
    "dry_park": "dry park (5.18)", "lane_change_25": "25 m/s lane change",
}
_LAYOUTS = {"composed": "`composed` (default)", "composed_gc_freeze": "`composed` with `gc_freeze=true`",
            "composed_without_tap": "`composed` without the process tap", "controllers": "`controllers`",
            "isolated": "`isolated`"}
_FLOOR = {"four_processes": "ring, four processes", "one_process_dds": "ring, one process, messages through Fast DDS",
          "one_process_intra": "ring, one process, in-process delivery",
          "one_process_intra_listener": "the same, with a listener of all four topics in a second process "
                                        "(as the recorder)"}


def _figure(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def tracking_perturbed(doc: dict[str, Any]) -> str:
    """ARC II and PID on the perturbed plant: transient / steady / RMS error of each test."""
    rows = {(r["test"], r["controller"]): r for r in doc["rows"] if r["plant"] == "perturbed"}
    lines = ["| test (dissertation figure) | ARC II max transient / steady / RMS | PID max transient / steady / RMS "
             "| dissertation |", "| --- | --- | --- | --- |"]
    for test, title in _TRACKING_TESTS.items():
        cells = [" / ".join(_figure(rows[(test, law)][k]) for k in ("transient_max", "steady_max", "rms"))
                 for law in ("arc2", "pid")]
        lines.append(f"| {title} | {cells[0]} | {cells[1]} | {doc['tests'][test]['dissertation']} |")
    return "\n".join(lines)


def graph_layouts(doc: dict[str, Any]) -> str:
    """The floor and each layout's real-time factor and CPU per step."""
    lines = ["| figure | value |", "| --- | --- |"]
    lines += [f"| {title} | {doc['floor_steps_per_s'][key]:,.0f} steps/s |" for key, title in _FLOOR.items()]
    for key, title in _LAYOUTS.items():
        layout = doc["layouts"][key]
        cpu = layout["cpu_per_step_us"]
        lines.append(f"| {title}: real-time factor, CPU per step of all processes | "
                     f"{layout['lockstep_real_time_factor']:.2f}x, {sum(cpu.values()):,.0f} us |")
    return "\n".join(lines)


def realtime_runs(doc: dict[str, Any]) -> str:
    """Each real-time run's figures against their targets, the simulated plant beside the CAN bridge."""
    runs, targets = doc["realtime"], doc["targets"]
    plants = [p for p in ("sim", "can") if p in runs]
    titles = {"sim": "simulated plant", "can": "behind the CAN bridge"}

    def row(title: str, cell: Callable[[str, dict[str, Any]], str]) -> str:
        return f"| {title} | " + " | ".join(cell(p, runs[p]) for p in plants) + " |"

    def latency(_: str, run: dict[str, Any]) -> str:
        us = run["sensor_to_valve_us"]
        return " / ".join(f"{us[k] / 1e3:,.1f}" for k in ("p50_us", "p99_us", "max_us")) + " ms"

    def cpu(_: str, run: dict[str, Any]) -> str:
        return ", ".join(f"{name} {share:.2f}" for name, share in run["cpu_share_of_one_core"].items())

    p99 = " / ".join(f"{targets['sensor_to_valve_p99_us'][p] / 1e3:g}" for p in plants)
    lines = ["| figure (target) | " + " | ".join(titles[p] for p in plants) + " |",
             "| --- |" + " --- |" * len(plants),
             row(f"overruns, share of steps (<= {targets['overrun_share']})", lambda _, r: f"{r['overrun_share']:.3f}"),
             row("step lateness p99", lambda _, r: f"{r['step_lateness_p99_us'] / 1e3:.1f} ms"),
             row(f"steps held on stale inputs, three controllers ({targets['held_on_stale_inputs']})",
                 lambda _, r: f"{r['held_on_stale_inputs']:,}"),
             row(f"sensor to valve p50 / p99 / max (p99 <= {p99} ms)", latency),
             row(f"true tracking error rms, real time / lockstep (<= {targets['tracking_error_rms_ratio']})",
                 lambda _, r: f"{r['tracking_error_rms_ratio']:.2f}"),
             row("front declared lost by the supervisor (never)",
                 lambda _, r: "never" if r["front_lost_at_s"] is None else f"at {r['front_lost_at_s']:.1f} s"),
             row("CPU, share of one core", cpu)]
    return "\n".join(lines)


def failsafe_lane_change(doc: dict[str, Any]) -> str:
    """The ISO lane change after the pump loss: worst cone clearance / largest path offset of each case."""
    cases = {"front": "front (no fault)", "none": "no supervisor", "rear_axle": "rear axle (6.16 + 6.26)",
             "rear_axle_ff": "rear axle, 6.16 only", "clutch": "clutch", "braking": "differential braking",
             "castered": "castered, 6.16 + 6.26", "castered_6_24": "castered, 6.24 + 6.26"}
    rows = {(r["speed_m_s"], r["case"]): r for r in doc["rows"]}
    speeds = sorted({speed for speed, _ in rows})
    lines = ["| speed | " + " | ".join(cases.values()) + " |", "| --- |" + " --- |" * len(cases)]
    for speed in speeds:
        cells = [f"{rows[(speed, c)]['cone_clearance_m']:.2f} / {rows[(speed, c)]['path_offset_max_m']:.2f}"
                 for c in cases]
        lines.append(f"| {speed:g} m/s | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def failsafe_yaw_tracking(doc: dict[str, Any]) -> str:
    """Gentle steering after a lost front: the yaw-rate error over the desired, by speed, front and filter."""
    rows = doc["yaw_tracking_rows"]
    columns = [("locked", "6.16"), ("castered", "6.16"), ("castered", "6.24")]
    lines = ["| speed | lateral acceleration | locked front, 6.16 | castered front, 6.16 | castered front, 6.24 |",
             "| --- | --- | --- | --- | --- |"]
    for speed, g in sorted({(r["speed_m_s"], r["acceleration_g"]) for r in rows}):
        cells = []
        for front, filter_name in columns:
            (row,) = [r for r in rows if (r["speed_m_s"], r["acceleration_g"], r["front"], r["filter"])
                      == (speed, g, front, filter_name)]
            cells.append(f"{100 * row['yaw_rate_error_share']:.1f} %")
        lines.append(f"| {speed:g} m/s | {g:g} g | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def failsafe_yaw_large(doc: dict[str, Any]) -> str:
    """Large steering after a lost front: the feedforward alone against the feedforward and feedback."""
    lines = ["| speed | lateral acceleration | 6.16 alone | 6.16 + 6.26 | left by the feedback | rear peak |",
             "| --- | --- | --- | --- | --- | --- |"]
    lines += [f"| {r['speed_m_s']:g} m/s | {r['acceleration_g']:g} g | {100 * r['feedforward_error_share']:.1f} % | "
              f"{100 * r['with_feedback_error_share']:.1f} % | {100 * r['feedback_over_feedforward']:.0f} % | "
              f"{math.degrees(r['rear_wheel_angle_peak_rad']):.1f} deg |" for r in doc["yaw_large_rows"]]
    return "\n".join(lines)


def failsafe_lane_keep(doc: dict[str, Any]) -> str:
    """Lane keeping after a lost front: the front axle's largest distance from the lane centre, by road, speed
    and fallback, against the acceptance."""
    rows = doc["lane_keep_rows"]
    cases = list(dict.fromkeys(r["case"] for r in rows))
    lines = ["| road | speed | " + " | ".join(cases) + " |", "| --- | --- |" + " --- |" * len(cases)]
    for road, speed in dict.fromkeys((r["road"], r["speed_m_s"]) for r in rows):
        cells = []
        for case in cases:
            (row,) = [r for r in rows if (r["road"], r["speed_m_s"], r["case"]) == (road, speed, case)]
            target = "" if row["target_m"] is None else f" ({row['target_m']:g})"
            cells.append(f"{row['front_axle_offset_max_m']:.2f} m{target}")
        lines.append(f"| {road} | {speed:g} m/s | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def failsafe_pull_over(doc: dict[str, Any]) -> str:
    """Pulling over after a lost front: where the truck stood, by speed and fallback, against the acceptance (on
    the shoulder, the lane's left line never crossed)."""
    lines = ["| speed | fallback | stood at | final lateral position | on the shoulder | left line margin |",
             "| --- | --- | --- | --- | --- | --- |"]
    lines += [f"| {r['speed_m_s']:g} m/s | {r['case']} | {_figure(r['stood_at_s'], 1)} s | "
              f"{r['final_lateral_m']:.2f} m | {'yes' if r['on_shoulder'] else 'no'} | "
              f"{r['left_line_margin_m']:.2f} m |" for r in doc["pull_over_rows"]]
    return "\n".join(lines)


#: Each generated table: the JSON it comes from (in docs/benchmarks/) and its renderer.
def failsafe_false_alarms(doc: dict[str, Any]) -> str:
    """Healthy runs with the sensors' noise raised: per scenario, the runs and those with an alarm once armed."""
    rows = doc["false_alarm_rows"]
    lines = [f"| healthy run, sensor noise x{doc['false_alarm_noise_factor']:g} | runs | alarms once armed (0) "
             "| worst mode |", "| --- | --- | --- | --- |"]
    for scenario in dict.fromkeys(r["scenario"] for r in rows):
        runs = [r for r in rows if r["scenario"] == scenario]
        alarms = [r for r in runs if r["alarm_at_s"] is not None]
        worst = max((r["worst_mode"] for r in runs), key=lambda name: Mode[name])
        lines.append(f"| {scenario} | {len(runs)} | {len(alarms)} | {worst} |")
    return "\n".join(lines)


def failsafe_fault_matrix(doc: dict[str, Any]) -> str:
    """Per fault over the matrix's scenarios and seeds: detection, naming, the mode against the expected."""
    rows = doc["fault_matrix_rows"]
    target_ms = 1e3 * doc["fault_matrix_detection_target_s"]
    lines = [f"| fault | detected | within {target_ms:g} ms | named right | mode as expected | beyond it "
             "| true error at detection, max | offset after, max |", "| --- " * 8 + "|"]
    for fault in dict.fromkeys(r["fault"] for r in rows):
        runs = [r for r in rows if r["fault"] == fault]
        found = [r for r in runs if r["detected_after_s"] is not None]
        quick = [r for r in found if r["detected_after_s"] <= doc["fault_matrix_detection_target_s"] + 1e-9]
        named = [r for r in found if r["named_right"]]
        named_cell = "no detector" if found and all(r["named_right"] is None for r in found) else f"{len(named)}"
        expected = [r for r in runs if r["worst_mode"] == r["expected_mode"]]
        beyond = [r for r in runs if Mode[r["worst_mode"]] > Mode[r["expected_mode"]]]
        errors = [r["true_error_at_detection_m"] for r in found]
        offsets = [r["lateral_offset_max_m"] for r in runs if r["lateral_offset_max_m"] is not None]
        lines.append(f"| {fault} | {len(found)} of {len(runs)} | {len(quick)} | {named_cell if found else '-'} "
                     f"| {len(expected)} | {len(beyond)} | {_figure(1e3 * max(errors)) + ' mm' if errors else '-'} "
                     f"| {_figure(max(offsets)) + ' m' if offsets else '-'} |")
    return "\n".join(lines)


def sweep_failsafe(doc: dict[str, Any]) -> str:
    """A fail-safe sweep: per fallback the runs, the share that kept the lane (also by manoeuvre) and the front
    axle's offset."""
    manoeuvres = doc["spec"]["manoeuvres"]
    lines = ["| fallback | runs | kept the lane | " + " | ".join(f"kept, {m}" for m in manoeuvres)
             + " | offset p50 / p95 / max, m |", "| --- " * (4 + len(manoeuvres)) + "|"]
    for fallback, g in doc["summary"]["groups"].items():
        by = [_percent(g["kept_lane_share_by_manoeuvre"][m]) for m in manoeuvres]
        offsets = " / ".join(_figure(g[k], 2) for k in ("offset_p50_m", "offset_p95_m", "offset_max_m"))
        lines.append(f"| {fallback} | {g['runs']} | {_percent(g['kept_lane_share'])} | {' | '.join(by)} | {offsets} |")
    return "\n".join(lines)


def _percent(share: float | None) -> str:
    return "-" if share is None else f"{share:.0%}"


TABLES: dict[str, tuple[str, Callable[[dict[str, Any]], str]]] = {
    "tracking_perturbed": ("tracking.json", tracking_perturbed),
    "graph_layouts": ("graph.json", graph_layouts),
    "realtime_runs": ("realtime.json", realtime_runs),
    "failsafe_lane_change": ("failsafe.json", failsafe_lane_change),
    "failsafe_yaw_tracking": ("failsafe.json", failsafe_yaw_tracking),
    "failsafe_yaw_large": ("failsafe.json", failsafe_yaw_large),
    "failsafe_lane_keep": ("failsafe.json", failsafe_lane_keep),
    "failsafe_pull_over": ("failsafe.json", failsafe_pull_over),
    "failsafe_false_alarms": ("failsafe.json", failsafe_false_alarms),
    "failsafe_fault_matrix": ("failsafe.json", failsafe_fault_matrix),
    "sweep_failsafe": ("sweep_failsafe.json", sweep_failsafe),
}


def render_page(text: str, benchmarks: Path) -> str:
    """``text`` with every generated block filled from the JSON in ``benchmarks``; ValueError for an unknown
    table name."""
    def fill(match: re.Match[str]) -> str:
        name = match.group("name")
        if name not in TABLES:
            raise ValueError(f"generated table {name!r} is not one of {', '.join(TABLES)}")
        source, renderer = TABLES[name]
        document = json.loads((benchmarks / source).read_text())
        return f"{match.group(1)}{renderer(document)}\n{match.group(4)}"

    return _BLOCK.sub(fill, text)


def stale_pages(docs: Path, write: bool) -> list[str]:
    """The pages of ``docs`` whose generated tables differ from their JSON (rewritten when ``write``)."""
    stale = []
    for page in PAGES:
        path = docs / page
        text = path.read_text()
        rendered = render_page(text, docs / "benchmarks")
        if rendered != text:
            stale.append(page)
            if write:
                path.write_text(rendered)
    return stale
