"""``scripts/dcsteer report BAG``: plots, metrics.json, an offline HTML page and a table.

Reads the bag with the definitions it carries (mcap-ros2), so a report of
an old bag needs no installed message package of that version.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from dcsteer_bag import report_page
from dcsteer_bag.bag import BagError, mcap_file, summarize
from dcsteer_plant.driver import Gate, double_lane_change_gates
from dcsteer_plant.scenario_presets import road

#: Time series by name: header stamps (s) and values.
Series = dict[str, tuple[np.ndarray, np.ndarray]]

#: What each series is read from: topic and field.
SERIES = {
    "setpoint_m": ("/steering/setpoint", "position_m"),
    "position_measured_m": ("/actuator/state", "position_m"),
    "pressure_a_pa": ("/actuator/state", "pressure_a_pa"),
    "pressure_b_pa": ("/actuator/state", "pressure_b_pa"),
    "tracking_error_m": ("/steering/controller_state", "tracking_error_m"),
    "beta_feedforward": ("/steering/controller_state", "beta_feedforward"),
    "beta_feedback": ("/steering/controller_state", "beta_feedback"),
    "beta_command": ("/pump/swash_plate_command", "beta"),
    "beta_measured": ("/pump/state", "beta"),
    "valve_voltage_v": ("/pump/valve_command", "voltage_v"),
    "true_position_m": ("/sim/ground_truth", "piston_position_m"),
    "yaw_rate_rad_s": ("/vehicle/state", "yaw_rate_rad_s"),
    "rear_command_rad": ("/rear_axle/command", "angle_rad"),
    "x_m": ("/sim/ground_truth", "x_m"),
    "y_m": ("/sim/ground_truth", "y_m"),
    "failsafe_mode": ("/failsafe/status", "mode"),
}


def _stamp_s(msg: Any, fallback_ns: int) -> float:
    header = getattr(msg, "header", None)
    if header is None:
        return fallback_ns * 1e-9
    return float(header.stamp.sec) + float(header.stamp.nanosec) * 1e-9


def load_series(bag: Path) -> tuple[Series, dict[str, int], list[tuple[float, str]]]:
    """Time series by name (header stamps, s), message counts per topic, and injected faults."""
    wanted: dict[str, list[tuple[str, str]]] = defaultdict(list)
    for name, (topic, field) in SERIES.items():
        wanted[topic].append((name, field))
    samples: dict[str, list[tuple[float, float]]] = defaultdict(list)
    faults: list[tuple[float, str]] = []
    closed, topics, _, _ = summarize(bag)
    if not closed:
        raise BagError(f"{mcap_file(bag)} is not closed: its recorder did not finish it (dcsteer bag repair)")
    counts = {t.topic: t.messages for t in topics if t.messages}
    with open(mcap_file(bag), "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        # Only the topics plotted are decoded: a long bag is millions of messages.
        for _, channel, message, decoded in reader.iter_decoded_messages(topics=[*wanted, "/sim/fault"],
                                                                         log_time_order=False):
            if channel.topic == "/sim/fault":
                faults.append((_stamp_s(decoded, message.log_time), fault_label(decoded.kind, decoded.target)))
            for name, field in wanted.get(channel.topic, []):
                samples[name].append((_stamp_s(decoded, message.log_time), float(getattr(decoded, field))))
    series = {}
    for name, values in samples.items():
        stamps, data = np.array([t for t, _ in values]), np.array([x for _, x in values])
        order = np.argsort(stamps, kind="stable")  # read in file order; the plots and metrics want time order
        series[name] = (stamps[order], data[order])
    return series, dict(counts), sorted(faults)


def _aligned(series: Series, a: str, b: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Samples of ``a`` and ``b`` at the stamps both have, else ``b`` interpolated at ``a``'s stamps.

    A lockstep run stamps every stream with its step, so the stamps match; behind the CAN bridge the
    truck's ground truth and the bridge's sensor topics are stamped by different processes.
    """
    ta, xa = series[a]
    tb, xb = series[b]
    common, ia, ib = np.intersect1d(np.round(ta, 6), np.round(tb, 6), return_indices=True)
    if 2 * common.size >= min(ta.size, tb.size):
        return common, xa[ia], xb[ib]
    order = np.argsort(tb)
    inside = (ta >= tb.min()) & (ta <= tb.max())  # tb is not empty: an empty one matched above
    return ta[inside], xa[inside], np.interp(ta[inside], tb[order], xb[order])


def in_the_drive(stamps_s: np.ndarray, reading_stamps_s: np.ndarray) -> np.ndarray:
    """Which of ``stamps_s`` came while the truck still read its sensors (at or before its last reading, of
    ``reading_stamps_s``); all of them where there is no reading (a bag without the truck). A graph that
    stops after a simulated drive at speed sees its front fall silent, and the supervisor rightly says so:
    that is no mode of the drive."""
    if not reading_stamps_s.size:
        return np.ones(stamps_s.shape, dtype=bool)
    return np.asarray(stamps_s <= reading_stamps_s.max())


def metrics(series: Series, counts: dict[str, int]) -> dict[str, Any]:
    """The figures of merit of a run."""
    out: dict[str, Any] = {"message_counts": counts}
    if "true_position_m" in series and "setpoint_m" in series:
        _, truth, desired = _aligned(series, "true_position_m", "setpoint_m")
        error = truth - desired
        out["true_tracking_error_max_m"] = float(np.max(np.abs(error))) if error.size else math.nan
        out["true_tracking_error_rms_m"] = float(np.sqrt(np.mean(error**2))) if error.size else math.nan
    if "position_measured_m" in series and "setpoint_m" in series:
        # From the sensor and the setpoint themselves: a controller that holds its output also holds its report.
        t, measured, desired = _aligned(series, "position_measured_m", "setpoint_m")
        e = measured - desired
        dropped = ~np.isfinite(e)
        if dropped.any():  # a sensor that dropped out measures nothing from then on: the error up to it
            out["measured_error_dropout_s"] = float(t[np.argmax(dropped)])
            e = e[:np.argmax(dropped)]
        out["measured_tracking_error_max_m"] = float(np.max(np.abs(e))) if e.size else math.nan
        out["measured_tracking_error_rms_m"] = float(np.sqrt(np.mean(e**2))) if e.size else math.nan
    if "beta_feedforward" in series and "beta_feedback" in series:
        _, ff = series["beta_feedforward"]
        _, fb = series["beta_feedback"]
        total = np.sum(np.abs(ff)) + np.sum(np.abs(fb))
        out["feedforward_share"] = float(np.sum(np.abs(ff)) / total) if total > 0 else math.nan
    if "valve_voltage_v" in series:
        out["valve_voltage_peak_v"] = float(np.max(np.abs(series["valve_voltage_v"][1])))
    if "beta_command" in series:
        out["beta_command_peak"] = float(np.max(np.abs(series["beta_command"][1])))
    if "pressure_a_pa" in series:
        out["pressure_peak_pa"] = float(max(np.max(series["pressure_a_pa"][1]), np.max(series["pressure_b_pa"][1])))
    if "failsafe_mode" in series:
        t, modes = series["failsafe_mode"]
        readings = series.get("position_measured_m", (np.array([]), None))[0]
        out["failsafe_modes_seen"] = sorted({int(m) for m in modes[in_the_drive(t, readings)]})
    silent = silent_nodes(series)
    if silent:
        out["silent_from_s"] = silent
    return out


#: A node's output the report reads, to tell when the node went silent.
NODE_OUTPUT_SERIES = {"handwheel_feedback": "setpoint_m", "steering_controller": "beta_command",
                      "swash_plate_controller": "valve_voltage_v", "failsafe_supervisor": "rear_command_rad"}
#: How much earlier than the plant's last step a node's last output may be stamped (a vehicle period and a
#: margin for the last messages of a stop).
SILENT_MARGIN_S = 0.05


def silent_nodes(series: Series) -> dict[str, float]:
    """The nodes whose outputs ended before the plant's last step (a node that died), and their last stamp."""
    if "position_measured_m" not in series or not series["position_measured_m"][0].size:
        return {}
    end_s = float(series["position_measured_m"][0].max())
    last = {node: float(series[name][0].max()) for node, name in NODE_OUTPUT_SERIES.items()
            if name in series and series[name][0].size}
    return {node: round(t, 6) for node, t in last.items() if t < end_s - SILENT_MARGIN_S}


def _mode_names() -> dict[int, str]:
    """FailSafeStatus's mode constants by value (NORMAL, DEGRADED, ...)."""
    from dcsteer_msgs.msg import FailSafeStatus

    return {int(getattr(FailSafeStatus, n)): n for n in dir(FailSafeStatus)
            if n.isupper() and isinstance(getattr(FailSafeStatus, n), int)}


#: Series that are modes (drawn as steps, named on the axis).
MODES = {"failsafe_mode": _mode_names()}


def draw_panel(ax: Any, series: Series, lines: list[tuple[str, str, float]],
               faults: list[tuple[float, str]]) -> None:
    """Draw ``lines`` (series name, label, scale) of ``series`` on ``ax``, the faults as red marks."""
    for name, label, scale in lines:
        t, x = series[name]
        # A mode holds until the next report: steps, not lines between them.
        ax.plot(t, x * scale, label=label, linewidth=1, drawstyle="steps-post" if name in MODES else "default")
    for name in (n for n, _, _ in lines if n in MODES):
        ax.set_yticks(sorted(MODES[name]), [MODES[name][m] for m in sorted(MODES[name])])
    for when, what in faults:
        ax.axvline(when, color="red", linestyle="--", linewidth=0.8)
        ax.annotate(what, (when, ax.get_ylim()[1]), color="red", fontsize=7, rotation=90, va="top")
    ax.set_xlabel("time (s)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def _plots(series: Series, faults: list[tuple[float, str]], out: Path, gates: tuple[Gate, ...]) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [
        ("position.png", "Piston position", [("setpoint_m", "desired", 1e3), ("position_measured_m", "measured", 1e3),
                                             ("true_position_m", "true", 1e3)], "mm"),
        ("error.png", "Tracking error (measured - desired)", [("tracking_error_m", "error", 1e3)], "mm"),
        ("swash_plate.png", "Swash plate", [("beta_command", "command", 1.0), ("beta_measured", "measured", 1.0),
                                            ("beta_feedforward", "ARC feedforward", 1.0),
                                            ("beta_feedback", "ARC feedback", 1.0)], "beta (-)"),
        ("pressures.png", "Chamber pressures", [("pressure_a_pa", "p_A", 1e-5), ("pressure_b_pa", "p_B", 1e-5)], "bar"),
        ("yaw.png", "Yaw rate and rear axle", [("yaw_rate_rad_s", "yaw rate (rad/s)", 1.0),
                                               ("rear_command_rad", "rear axle command (rad)", 1.0)], ""),
        ("failsafe.png", "Fail-safe mode", [("failsafe_mode", "mode", 1.0)], "mode"),
    ]
    written = []
    for filename, title, lines, unit in panels:
        present = [(n, label, scale) for n, label, scale in lines if n in series]
        if not present:
            continue
        fig, ax = plt.subplots(figsize=(9, 3.2))
        draw_panel(ax, series, present, faults)
        ax.set_title(title)
        ax.set_ylabel(unit)
        fig.tight_layout()
        path = out / filename
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    if "x_m" in series:
        fig, ax = plt.subplots(figsize=(9, 3.2))
        ax.plot(series["x_m"][1], series["y_m"][1], linewidth=1, label="path driven")
        for gate in gates:
            for edge in (-0.5, 0.5):
                y = gate.y_m + edge * gate.width_m
                ax.plot([gate.x_start_m, gate.x_end_m], [y, y], color="orange", linewidth=2)
        if gates:
            ax.plot([], [], color="orange", linewidth=2, label="ISO 3888-1 lanes")
            ax.legend(loc="best", fontsize=8)
        ax.set_title("Path (world frame)")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        path = out / "path.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    return written


def summary_table(figures: dict[str, Any]) -> str:
    """The headline figures as a printable table."""
    lines = ["figure                                   value"]
    dropout = figures.get("measured_error_dropout_s")
    for key, value in figures.items():
        if key in ("message_counts", "measured_error_dropout_s"):
            continue
        shown = f"{value * 1e3:.4f} mm" if key.endswith("_m") and isinstance(value, float) else str(value)
        if isinstance(value, float) and not key.endswith("_m"):
            shown = f"{value:.4g}"
        if dropout is not None and key.startswith("measured_tracking_error"):
            shown += f" until the sensor dropout at {dropout:.3f} s, n/a after it"
        lines.append(f"{key:40s} {shown}")
    return "\n".join(lines)


def _run_sim_parameters(bag: Path) -> dict[str, Any]:
    """The plant's sim.* parameters of the run that recorded ``bag`` (empty if not a run directory)."""
    run_file = bag.parent / "run_parameters.yaml"
    if not run_file.is_file():
        return {}
    return dict(yaml.safe_load(run_file.read_text()).get("plant", {}).get("ros__parameters", {}).get("sim", {}))


def fault_label(kind: str, target: str) -> str:
    """A fault as the report names it: KIND, or KIND:TARGET."""
    return f"{kind}:{target}" if target else kind


def scheduled_faults(bag: Path) -> list[tuple[float, str]]:
    """The faults the run scheduled in the plant (``sim --fault``), as (time, what)."""
    from dcsteer_plant.fault_schedule import parse_schedule

    return [(f.time_s, f"{'' if f.active else '-'}{fault_label(f.kind, f.target)}")
            for f in parse_schedule(_run_sim_parameters(bag).get("faults", ""))]


def lane_change_gates(bag: Path) -> tuple[Gate, ...]:
    """The lanes of the double lane change the bag's run drove, if it was one (from its run directory)."""
    sim = _run_sim_parameters(bag)
    if sim.get("scenario") != "double_lane_change":
        return ()
    width = road().vehicle_width_m
    return double_lane_change_gates(float(sim["path_size_m"]), float(width))


def write_report(bag: Path, out: Path) -> str:
    """Write the PNGs, metrics.json and report.html into ``out``; return the summary table."""
    out.mkdir(parents=True, exist_ok=True)
    series, counts, faults = load_series(bag)
    figures = metrics(series, counts)
    faults = sorted(faults + scheduled_faults(bag))
    figures["faults_injected"] = [f"{what}@{when:.3f}" for when, what in faults]
    plots = _plots(series, faults, out, lane_change_gates(bag))
    (out / "metrics.json").write_text(json.dumps(figures, indent=2, sort_keys=True))
    page = report_page.render(report_page.run_description(bag.parent), figures, plots, bag, _mode_names())
    (out / "report.html").write_text(page)
    return summary_table(figures)
