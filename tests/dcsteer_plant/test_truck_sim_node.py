"""The truck_sim node: bad commands are refused and reported, bad parameters stop it at start."""

from __future__ import annotations

import math
import signal
import subprocess
from pathlib import Path
from typing import Any

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray

from dcsteer_bringup.profile import package_prefix
from dcsteer_common.config import share_path
from dcsteer_common.qos import COMMAND_QOS, DIAGNOSTICS_QOS, SENSOR_QOS
from dcsteer_msgs.msg import ActuatorState, ValveCommand

pytestmark = pytest.mark.graph


def _plant(tmp_path: Path, mode: str, **sim: Any) -> subprocess.Popen[str]:
    run_file = tmp_path / "run.yaml"
    run_file.write_text(yaml.safe_dump({"plant": {"ros__parameters": {"sim": {
        "duration_s": 30.0, "wait_for_subscribers_s": 0.0, "lockstep_inputs": "", **sim}}}}))
    plant_config = share_path("dcsteer_plant", "config")
    files = [share_path("dcsteer_common", f"config/graph_{mode}.yaml"), plant_config / "fl60_truck.yaml",
             plant_config / "actuator_single_rack.yaml", plant_config / "simulation.yaml",
             plant_config / "front_silence.yaml", run_file]
    command = [str(package_prefix("dcsteer_plant") / "lib/dcsteer_plant/truck_sim"), "--ros-args"]
    for path in files:
        command += ["--params-file", str(path)]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_nan_command_is_refused_held_and_reported(tmp_path: Path, ros_node: Any, spin: Any) -> None:
    plant = _plant(tmp_path, "realtime")
    reports: list[str] = []
    positions: list[float] = []

    def on_diagnostics(msg: DiagnosticArray) -> None:
        reports.extend(f"{s.name}: {s.message} {[(v.key, v.value) for v in s.values]}" for s in msg.status)

    ros_node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, DIAGNOSTICS_QOS)
    ros_node.create_subscription(ActuatorState, "/actuator/state", lambda m: positions.append(m.position_m), SENSOR_QOS)
    valve = ros_node.create_publisher(ValveCommand, "/pump/valve_command", COMMAND_QOS)
    try:
        started = spin(ros_node, lambda: valve.get_subscription_count() > 0 and len(positions) > 10, 20.0)
        if not started:
            plant.terminate()
            raise AssertionError(f"the plant never published: {plant.communicate(timeout=20)[0][-3000:]}")
        valve.publish(ValveCommand(voltage_v=55.0))
        assert spin(ros_node, lambda: any("valve_voltage_v = 55.0 refused, allowed -10..10" in r for r in reports),
                    10.0), reports
        valve.publish(ValveCommand(voltage_v=math.nan))
        assert spin(ros_node, lambda: any("valve_voltage_v = nan refused" in r for r in reports), 10.0), reports
        count = len(positions)
        assert spin(ros_node, lambda: len(positions) > count + 100, 10.0)
        assert all(math.isfinite(p) for p in positions)
    finally:
        plant.terminate()
        plant.communicate(timeout=20)


def test_out_of_range_parameter_stops_the_plant_at_start(tmp_path: Path) -> None:
    plant = _plant(tmp_path, "lockstep", speed_m_s=80.0)
    output = plant.communicate(timeout=60)[0]
    assert plant.returncode == 2
    assert "sim.speed_m_s" in output and "80" in output and "35" in output


def test_lockstep_without_controllers_ends_naming_the_silent_streams(tmp_path: Path) -> None:
    plant = _plant(tmp_path, "lockstep", lockstep_inputs="valve,charge_pump", startup_timeout_s=2.0)
    output = plant.communicate(timeout=60)[0]
    assert plant.returncode == 4
    assert "no answer to step 0 on pump/valve_command, pump/charge_pump_command after 2 s" in output


def test_unknown_lockstep_input_is_refused_by_name(tmp_path: Path) -> None:
    plant = _plant(tmp_path, "lockstep", lockstep_inputs="valve,steering_wheel")
    output = plant.communicate(timeout=60)[0]
    assert plant.returncode == 2
    assert "sim.lockstep_inputs" in output and "steering_wheel" in output


def test_sigint_while_waiting_for_step_0_ends_the_plant_before_its_startup_timeout(
        tmp_path: Path, ros_node: Any, spin: Any) -> None:
    """The step-0 wait would last startup_timeout_s (60 s); a stop signal ends it, cleanly, long before."""
    plant = _plant(tmp_path, "lockstep", lockstep_inputs="valve,charge_pump", startup_timeout_s=60.0)
    steps: list[int] = []
    ros_node.create_subscription(ActuatorState, "/actuator/state", lambda m: steps.append(m.header.stamp.nanosec),
                                 SENSOR_QOS)
    try:
        # Waiting: it has said step 0 (and says it again), and nothing answers it.
        assert spin(ros_node, lambda: len(steps) >= 2, 30.0), plant.poll()
        assert plant.poll() is None and set(steps) == {0}
        plant.send_signal(signal.SIGINT)
        output = plant.communicate(timeout=20)[0]  # far inside the 60 s it would otherwise wait
        assert plant.returncode == 0, output
        assert "startup timeout" not in output and "no answer to step 0" not in output, output
    finally:
        if plant.poll() is None:
            plant.kill()
