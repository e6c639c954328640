"""The report's HTML page, as a user reads it: the run first, then its figures in display units, then the plots.

One offline file (the plots inlined as PNG), no script. The run is read
from its directory, as ``sim`` and ``truck`` write it (``profile.yaml``,
``run_parameters.yaml``, ``version.txt``); a bag alone has none of that,
and the page says so. Each tracking figure stands beside what the
dissertation measured for the same driving on the same actuator, as
``bench tracking`` judges it (``bench_tracking.yaml``).
"""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path
from typing import Any

import yaml

from dcsteer_common.config import share_path

#: The run's code version, as the run directory keeps it.
VERSION_FILE = "version.txt"

#: How each figure of metrics.json is shown: its label, and its value in display units.
_UNITS: dict[str, tuple[str, float, str]] = {  # suffix: (unit, scale, format)
    "_m": ("mm", 1e3, ".4g"),
    "_pa": ("bar", 1e-5, ".4g"),
    "_v": ("V", 1.0, ".3g"),
    "_s": ("s", 1.0, ".3f"),
}
LABELS = {
    "true_tracking_error_max_m": "true tracking error, largest",
    "true_tracking_error_rms_m": "true tracking error, RMS",
    "measured_tracking_error_max_m": "measured tracking error, largest",
    "measured_tracking_error_rms_m": "measured tracking error, RMS",
    "measured_error_dropout_s": "position sensor dropped out at",
    "feedforward_share": "feedforward share of the swash-plate command",
    "valve_voltage_peak_v": "valve voltage, peak",
    "beta_command_peak": "swash-plate command, peak",
    "pressure_peak_pa": "chamber pressure, peak",
    "failsafe_modes_seen": "fail-safe modes seen",
    "faults_injected": "faults injected",
    "silent_from_s": "nodes silent from",
}
#: The figures that the dissertation's tracking figures compare with.
TRACKING_FIGURES = ("true_tracking_error_max_m", "measured_tracking_error_max_m")

_STYLE = ("body{font-family:sans-serif;max-width:62em;margin:1em auto;padding:0 1em;color:#222}"
          "table{border-collapse:collapse;margin:.5em 0 1.5em}td,th{border:1px solid #ccc;padding:.25em .6em;"
          "text-align:left;vertical-align:top}th{background:#f2f2f2}td.value{text-align:right;"
          "font-variant-numeric:tabular-nums;white-space:nowrap}figure{margin:0 0 1em}"
          "img{max-width:100%}")


def display_value(name: str, value: Any, mode_names: dict[int, str]) -> str:
    """``value`` of figure ``name`` in its display unit at 3-4 significant digits (mm, bar, V, s, %)."""
    if name == "failsafe_modes_seen":
        return ", ".join(mode_names.get(int(m), str(m)) for m in value) or "none"
    if name == "faults_injected":
        return ", ".join(value) or "none"
    if name == "silent_from_s":
        return ", ".join(f"{node} at {t:.3f} s" for node, t in value.items())
    if isinstance(value, float):
        if not math.isfinite(value):
            return "n/a"
        if name in ("feedforward_share", "beta_command_peak"):
            return f"{value * 100:.3g} %"
        for suffix, (unit, scale, fmt) in _UNITS.items():
            if name.endswith(suffix):
                return f"{value * scale:{fmt}} {unit}"
        return f"{value:.4g}"
    return str(value)


def run_description(run_dir: Path) -> dict[str, str]:
    """What was run, from its directory: scenario, speed, actuator, controller, plant, timing, seed, duration,
    faults, version; empty where the directory does not say."""
    described: dict[str, str] = {}
    profile_file, parameters_file = run_dir / "profile.yaml", run_dir / "run_parameters.yaml"
    profile = yaml.safe_load(profile_file.read_text()) if profile_file.is_file() else {}
    parameters = yaml.safe_load(parameters_file.read_text()) if parameters_file.is_file() else {}
    if profile.get("description"):
        described["run"] = str(profile["description"])
    sim = parameters.get("plant", {}).get("ros__parameters", {}).get("sim", {})
    if sim:
        described["scenario"] = str(sim.get("scenario", ""))
        described["speed"] = f"{float(sim.get('speed_m_s', 0.0)):g} m/s"
        described["duration"] = f"{float(sim.get('duration_s', 0.0)):g} s"
        described["seed"] = str(sim.get("seed", ""))
        described["faults"] = str(sim.get("faults") or "none")
    nodes = {n["name"]: n for n in profile.get("nodes", [])}
    files = [str(f) for n in nodes.values() for f in n.get("parameters", [])]
    actuator = next((f.rsplit("limits_", 1)[1].removesuffix(".yaml") for f in files if "/limits_" in f), "")
    if actuator:
        described["actuator"] = actuator
    controller = parameters.get("steering_controller", {}).get("ros__parameters", {}).get("controller")
    if controller:
        described["controller"] = str(controller)
    if nodes:
        described["plant"] = ("simulated truck behind the CAN bridge" if "can_bridge" in nodes and "plant" in nodes
                              else "the truck, over the CAN bridge" if "can_bridge" in nodes
                              else "simulated truck on topics")
        timing = next((f for f in files if "graph_realtime" in f or "graph_lockstep" in f), "")
        described["timing"] = "real time, 1 kHz" if "graph_realtime" in timing else "lockstep"
    version_file = run_dir / VERSION_FILE
    if version_file.is_file():
        described["version"] = version_file.read_text().strip()
    return described


def dissertation_reference(kind: str, actuator: str) -> str:
    """What the dissertation measured for driving of ``kind`` on ``actuator``, and what ``bench tracking``
    asks of it there; empty where it has no such test."""
    tests = yaml.safe_load(share_path("dcsteer_bench", "config/bench_tracking.yaml").read_text())["tests"]
    lines = []
    for test in tests.values():
        if test["kind"] != kind or test["actuator"] != actuator or test["figure"] == "-":
            continue
        limits = [f"{label} {test[key]:g} {test['unit']}" for label, key in
                  (("transient", "transient_limit"), ("steady state", "steady_limit")) if test[key]]
        lines.append(f"fig. {test['figure']}, {test['title']} at {test['speed_m_s']:g} m/s: {test['dissertation']}"
                     + (f" (bench tracking: {', '.join(limits)}, after its first second)" if limits else ""))
    return "; ".join(lines)


def render(run: dict[str, str], figures: dict[str, Any], plots: list[Path], bag: Path,
           mode_names: dict[int, str]) -> str:
    """The page: the run's description, the figures, the message counts and the plots."""
    esc = html.escape
    title = f"dcsteer run: {run['scenario']}" if run.get("scenario") else f"dcsteer report: {bag.name}"
    rows = "".join(f"<tr><th>{esc(k)}</th><td>{esc(v)}</td></tr>" for k, v in run.items())
    rows += f"<tr><th>bag</th><td>{esc(str(bag))}</td></tr>"
    if len(run) == 0:
        rows += "<tr><th>run</th><td>not a run directory: nothing is known of the run but its bag</td></tr>"
    reference = dissertation_reference(run.get("scenario", ""), run.get("actuator", ""))
    figure_rows = "".join(
        f"<tr><td>{esc(LABELS.get(name, name))}</td><td class='value'>{esc(display_value(name, value, mode_names))}"
        f"</td><td>{esc(reference if name in TRACKING_FIGURES else '')}</td></tr>"
        for name, value in figures.items() if name != "message_counts")
    counts = "".join(f"<tr><td>{esc(topic)}</td><td class='value'>{count}</td></tr>"
                     for topic, count in sorted(figures.get("message_counts", {}).items()))
    images = "".join(
        f"<figure><img alt='{esc(p.stem.replace('_', ' '))}' "
        f"src='data:image/png;base64,{base64.b64encode(p.read_bytes()).decode()}'></figure>" for p in plots)
    return (f"<!doctype html><html lang='en'><head><meta charset='utf-8'><title>{esc(title)}</title>"
            f"<style>{_STYLE}</style></head><body><h1>{esc(title)}</h1>"
            f"<h2>The run</h2><table>{rows}</table>"
            f"<h2>Figures</h2><table><tr><th>figure</th><th>value</th><th>the dissertation, same driving</th></tr>"
            f"{figure_rows}</table>"
            f"<details><summary>messages recorded, by topic</summary><table>{counts}</table></details>"
            f"<h2>Plots</h2>{images}</body></html>")
