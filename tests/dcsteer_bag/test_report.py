"""The shipped Foxglove layout plots fields that the contract has."""

from __future__ import annotations

import importlib
import json
import os
from pathlib import Path

import pytest

LAYOUT = Path(__file__).resolve().parents[2] / "ros2_ws/src/dcsteer_bag/config/dcsteer.foxglove-layout.json"
TOPIC_TYPES = {
    "/steering/setpoint": "SteeringSetpoint", "/actuator/state": "ActuatorState", "/sim/ground_truth": "GroundTruth",
    "/steering/controller_state": "ControllerState", "/pump/swash_plate_command": "SwashPlateCommand",
    "/pump/state": "PumpState", "/vehicle/state": "VehicleState", "/rear_axle/command": "RearAxleCommand",
    "/rear_axle/state": "RearAxleState", "/pump/valve_command": "ValveCommand", "/failsafe/status": "FailSafeStatus",
}


def _paths(node: object) -> list[str]:
    if isinstance(node, dict):
        return [v for k, v in node.items() if k == "value" and isinstance(v, str)] + [
            p for v in node.values() for p in _paths(v)]
    if isinstance(node, list):
        return [p for v in node for p in _paths(v)]
    return []


def test_every_layout_path_names_a_field_of_the_contract() -> None:
    layout = json.loads(LAYOUT.read_text())
    paths = _paths(layout["configById"])
    assert len(paths) >= 15
    contract = importlib.import_module("dcsteer_msgs.msg")
    for path in paths:
        topic, _, field = path.partition(".")
        fields = getattr(contract, TOPIC_TYPES[topic]).get_fields_and_field_types()
        assert field in fields, path


def test_layout_places_every_panel() -> None:
    layout = json.loads(LAYOUT.read_text())
    placed = set()

    def walk(node: object) -> None:
        if isinstance(node, str):
            placed.add(node)
        elif isinstance(node, dict):
            walk(node["first"])
            walk(node["second"])

    walk(layout["layout"])
    assert placed == set(layout["configById"])


def test_scheduled_faults_and_lanes_come_from_the_run_directory(tmp_path: Path) -> None:
    import yaml

    from dcsteer_bag.report import lane_change_gates, scheduled_faults

    bag = tmp_path / "bag"
    bag.mkdir()
    (tmp_path / "run_parameters.yaml").write_text(yaml.safe_dump({"plant": {"ros__parameters": {"sim": {
        "scenario": "double_lane_change", "path_size_m": 3.5,
        "faults": "pump_loss@2;sensor_stuck:beta@1.5;-sensor_stuck:beta@3"}}}}))
    assert scheduled_faults(bag) == [(2.0, "pump_loss"), (1.5, "sensor_stuck:beta"), (3.0, "-sensor_stuck:beta")]
    entry, side, exit_lane = lane_change_gates(bag)
    assert side.y_m == 3.5 and entry.y_m == exit_lane.y_m == 0.0
    assert entry.width_m < side.width_m < exit_lane.width_m  # ISO 3888-1 widens the lanes in turn
    assert entry.x_end_m < side.x_start_m < side.x_end_m < exit_lane.x_start_m


def test_metrics_of_known_series() -> None:
    import numpy as np

    from dcsteer_bag.report import metrics

    t = np.arange(0.0, 1.0, 0.001)
    desired = 0.01 * np.sin(t)
    series = {"setpoint_m": (t, desired), "position_measured_m": (t, desired + 2e-4),
              "true_position_m": (t[::10], desired[::10] - 1e-4),
              "beta_feedforward": (t, np.full_like(t, 0.3)), "beta_feedback": (t, np.full_like(t, -0.1))}
    figures = metrics(series, {})
    assert figures["measured_tracking_error_max_m"] == pytest.approx(2e-4)
    assert figures["true_tracking_error_rms_m"] == pytest.approx(1e-4)
    assert figures["feedforward_share"] == pytest.approx(0.75)
    assert "measured_error_dropout_s" not in figures


def test_a_sensor_dropout_ends_the_measured_error_and_says_n_a_after_it() -> None:
    import numpy as np

    from dcsteer_bag.report import metrics, summary_table

    t = np.arange(0.0, 1.0, 0.001)
    measured = np.full_like(t, 3e-4)
    measured[600:] = np.nan  # the piston position sensor drops out at 0.6 s
    figures = metrics({"setpoint_m": (t, np.zeros_like(t)), "position_measured_m": (t, measured)}, {})
    assert figures["measured_tracking_error_max_m"] == pytest.approx(3e-4)
    assert figures["measured_tracking_error_rms_m"] == pytest.approx(3e-4)
    assert figures["measured_error_dropout_s"] == pytest.approx(0.6)
    table = summary_table(figures)
    assert f"{'measured_tracking_error_max_m':40s} 0.3000 mm until the sensor dropout at 0.600 s, n/a after it" \
        in table
    assert "nan" not in table


def test_the_report_draws_the_fail_safe_timeline_with_the_faults_marked(tmp_path: Path) -> None:
    """A bag with /failsafe/status and /sim/fault (as the supervisor and a fault injection write them)."""
    from rclpy.serialization import serialize_message

    from dcsteer_bag.bag import BagWriter, TopicInfo
    from dcsteer_bag.msgdef import full_definition
    from dcsteer_bag.report import write_report
    from dcsteer_common.step_inputs import to_time_msg
    from dcsteer_msgs.msg import FailSafeStatus, FaultInjection

    writer = BagWriter(tmp_path / "bag")
    for topic, type_name in (("/failsafe/status", "dcsteer_msgs/msg/FailSafeStatus"),
                             ("/sim/fault", "dcsteer_msgs/msg/FaultInjection")):
        writer.add_topic(TopicInfo(topic, type_name, full_definition(type_name), []))
    modes = [(0.0, FailSafeStatus.NORMAL), (1.0, FailSafeStatus.NORMAL), (2.0, FailSafeStatus.REAR_AXLE)]
    for t, mode in modes:
        status = FailSafeStatus(mode=mode, mode_name="x")
        status.header.stamp = to_time_msg(round(t * 1e9))
        writer.write("/failsafe/status", serialize_message(status), int(t * 1e9), int(t * 1e9))
    fault = FaultInjection(kind=FaultInjection.PUMP_LOSS, active=True)
    fault.header.stamp = to_time_msg(1_500_000_000)
    writer.write("/sim/fault", serialize_message(fault), int(1.5e9), int(1.5e9))
    writer.close()
    write_report(tmp_path / "bag", tmp_path / "report")
    figures = json.loads((tmp_path / "report/metrics.json").read_text())
    assert figures["failsafe_modes_seen"] == [FailSafeStatus.NORMAL, FailSafeStatus.REAR_AXLE]
    assert figures["faults_injected"] == ["pump_loss@1.500"]
    assert (tmp_path / "report/failsafe.png").stat().st_size > 1000


def test_the_modes_seen_are_those_of_the_drive_not_of_a_graph_stopping_after_it() -> None:
    """In real time the supervisor outlives the simulated drive by a moment, sees the front fall silent at
    speed and says so: a mode stamped after the truck's last reading is no mode of the drive."""
    import numpy as np

    from dcsteer_bag.report import metrics
    from dcsteer_msgs.msg import FailSafeStatus

    t = np.arange(0.0, 2.0, 0.001)
    modes = (np.array([0.0, 1.0, 2.05]), np.array([FailSafeStatus.NORMAL, FailSafeStatus.DEGRADED,
                                                   FailSafeStatus.CLUTCH], dtype=float))
    figures = metrics({"failsafe_mode": modes, "position_measured_m": (t, np.zeros_like(t))}, {})
    assert figures["failsafe_modes_seen"] == [FailSafeStatus.NORMAL, FailSafeStatus.DEGRADED]
    # Without the truck's readings (a bag of the supervisor alone) every mode counts.
    assert metrics({"failsafe_mode": modes}, {})["failsafe_modes_seen"] == [0, 1, 3]


def test_a_mode_is_drawn_as_steps_with_its_names() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from dcsteer_bag.report import draw_panel

    fig, ax = plt.subplots()
    series = {"failsafe_mode": (np.array([0.0, 1.0, 2.0]), np.array([0.0, 0.0, 2.0]))}
    draw_panel(ax, series, [("failsafe_mode", "mode", 1.0)], [(1.5, "pump_loss:")])
    assert ax.lines[0].get_drawstyle() == "steps-post"
    assert [t.get_text() for t in ax.get_yticklabels()] == [
        "NORMAL", "DEGRADED", "REAR_AXLE", "CLUTCH", "DIFFERENTIAL_BRAKING", "SAFE_STOP"]
    assert ax.lines[1].get_xdata()[0] == 1.5  # the fault's mark
    plt.close(fig)


def test_streams_stamped_by_different_processes_are_compared_at_the_same_time() -> None:
    """Behind the CAN bridge truth and setpoint have stamps of their own: the truth is interpolated."""
    import numpy as np

    from dcsteer_bag.report import metrics

    t = np.arange(0.0, 1.0, 0.001)
    t_truth = np.arange(0.0004, 1.0, 0.01)  # the truck's clock, 0.4 ms off and ten times slower
    series = {"setpoint_m": (t, 0.01 * t), "true_position_m": (t_truth, 0.01 * t_truth + 3e-4)}
    figures = metrics(series, {})
    assert figures["true_tracking_error_max_m"] == pytest.approx(3e-4, rel=1e-6)
    assert figures["true_tracking_error_rms_m"] == pytest.approx(3e-4, rel=1e-6)


def test_a_node_whose_outputs_end_before_the_plant_is_named_with_its_last_stamp() -> None:
    import numpy as np

    from dcsteer_bag.report import metrics

    t = np.arange(0.0, 4.0, 0.001)
    alive = {"position_measured_m": (t, np.zeros_like(t)), "setpoint_m": (t, np.zeros_like(t)),
             "rear_command_rad": (t[::10], np.zeros(t[::10].size))}
    assert "silent_from_s" not in metrics(alive, {})
    dead = {**alive, "rear_command_rad": (t[:1360:10], np.zeros(136))}  # the supervisor's last command at 1.35 s
    assert metrics(dead, {})["silent_from_s"] == {"failsafe_supervisor": pytest.approx(1.35)}


def _actuator_bag(path: Path, steps: list[int], close: bool) -> Path:
    """/actuator/state at ``steps`` (in that file order, position = step in mm) and /diagnostics once."""
    from rclpy.serialization import serialize_message

    from dcsteer_bag.bag import BagWriter, TopicInfo
    from dcsteer_bag.msgdef import full_definition
    from dcsteer_common.step_inputs import to_time_msg
    from dcsteer_msgs.msg import ActuatorState

    writer = BagWriter(path)
    writer.add_topic(TopicInfo("/actuator/state", "dcsteer_msgs/msg/ActuatorState",
                               full_definition("dcsteer_msgs/msg/ActuatorState"), []))
    writer.add_topic(TopicInfo("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray",
                               full_definition("diagnostic_msgs/msg/DiagnosticArray"), []))
    for step in steps:
        msg = ActuatorState(position_m=step * 1e-3)
        msg.header.stamp = to_time_msg(step * 1_000_000)
        writer.write("/actuator/state", serialize_message(msg), step * 1_000_000, step * 1_000_000)
    from diagnostic_msgs.msg import DiagnosticArray

    writer.write("/diagnostics", serialize_message(DiagnosticArray()), 0, 0)
    if close:
        writer.close()
    return path


def test_series_come_in_time_order_whatever_the_file_order_and_every_topic_is_counted(tmp_path: Path) -> None:
    from dcsteer_bag.report import load_series

    series, counts, faults = load_series(_actuator_bag(tmp_path / "bag", [5, 1, 4, 2, 3, 0], close=True))
    stamps, positions = series["position_measured_m"]
    assert list(stamps) == pytest.approx([0.0, 0.001, 0.002, 0.003, 0.004, 0.005])
    assert list(positions) == pytest.approx(list(stamps))
    assert counts == {"/actuator/state": 6, "/diagnostics": 1}
    assert faults == []


def test_a_bag_its_recorder_did_not_close_is_refused_by_name(tmp_path: Path) -> None:
    from dcsteer_bag.bag import BagError, mcap_file
    from dcsteer_bag.report import load_series

    bag = _actuator_bag(tmp_path / "bag", [0, 1], close=False)
    with pytest.raises(BagError, match="is not closed") as refused:
        load_series(bag)
    assert str(mcap_file(bag)) in str(refused.value)


def _chromium() -> str:
    """Debian's headless Chromium, installed by this set-up when it is missing (apt-get, as root or by sudo)."""
    import shutil
    import subprocess

    found = shutil.which("chromium")
    if found:
        return found
    sudo = [] if os.geteuid() == 0 else ["sudo", "-n"]
    for command in (["apt-get", "update", "-q"], ["apt-get", "install", "-y", "-q", "chromium"]):
        result = subprocess.run([*sudo, *command], capture_output=True, text=True, timeout=900, check=False)
        if result.returncode and command[1] == "install":
            pytest.fail(f"could not install Chromium ({' '.join(command)}): {result.stderr[-2000:]}")
    found = shutil.which("chromium")
    assert found, "apt-get installed chromium, but there is no chromium on PATH"
    return found


def _rendered_text(chromium: str, page: Path) -> str:
    """The page's text as headless Chromium lays it out (its DOM after loading, tags stripped)."""
    import html
    import re
    import subprocess

    result = subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu", "--dump-dom", page.as_uri()],
                            capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode == 0 and "<body" in result.stdout, result.stderr[-2000:]
    assert result.stdout.count("<img") >= 5 and "data:image/png;base64," in result.stdout
    return html.unescape(re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", result.stdout)))


@pytest.mark.graph
def test_the_report_opens_with_the_run_then_its_figures_in_display_units_beside_the_dissertation(
        tmp_path: Path) -> None:
    import re
    import subprocess
    import sys

    chromium = _chromium()
    run = tmp_path / "run"
    result = subprocess.run([sys.executable, "-m", "dcsteer_bringup.cli", "sim", "--scenario", "dry_park", "--actuator",
                             "linear", "--duration", "1.5", "--seed", "4", "--out", str(run)],
                            capture_output=True, text=True, timeout=300, check=False)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    text = _rendered_text(chromium, run / "report/report.html")
    figures = json.loads((run / "report/metrics.json").read_text())
    version = (run / "version.txt").read_text().strip()
    assert version and version != "unknown"
    assert text.index("The run") < text.index("Figures") < text.index("Plots")
    for shown in ("dcsteer run: dry_park", "scenario dry_park", "speed 0 m/s", "duration 1.5 s", "seed 4",
                  "faults none", "actuator linear", "controller arc2", "plant simulated truck on topics",
                  "timing lockstep", f"version {version}",
                  f"true tracking error, largest {figures['true_tracking_error_max_m'] * 1e3:.4g} mm",
                  f"chamber pressure, peak {figures['pressure_peak_pa'] * 1e-5:.4g} bar",
                  "fig. 5.18", "below 1 mm transient, below 0.2 mm steady state",
                  "fail-safe modes seen"):
        assert shown in text, (shown, text[:3000])
    assert not re.search(r"\d\.\d{7,}", text), re.findall(r"\S*\d\.\d{7,}\S*", text)[:5]  # no raw 16-digit SI


def test_a_bag_outside_a_run_directory_says_that_nothing_else_is_known_of_the_run(tmp_path: Path) -> None:
    from dcsteer_bag.report_page import render

    page = render({}, {"true_tracking_error_max_m": 0.00123456789, "message_counts": {"/a": 3}}, [],
                  tmp_path / "bag", {})
    assert "not a run directory: nothing is known of the run but its bag" in page
    assert "1.235 mm" in page and "0.00123456789" not in page
