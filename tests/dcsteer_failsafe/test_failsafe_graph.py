"""The supervisor in the whole graph: a pump lost in the lane change hands the steering to the rear axle and
parks the front's valve."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from dcsteer_bag.contract import missing_steps
from dcsteer_bench.ros_free_loop import controller_parameters, run_closed_loop
from dcsteer_failsafe.supervisor import Mode
from dcsteer_plant.driver import Scenario
from dcsteer_plant.faults import PUMP_LOSS, REAR_ACTUATOR_UNAVAILABLE, Fault
from dcsteer_plant.truck_parameters import fl60_parameters

pytestmark = pytest.mark.graph

FAULT_AT_S = 1.0
REAR_OUT_AT_S = 2.0  # then the rear actuator drops out too: the clutch
DURATION_S = 2.5


def _messages(bag: Path, topic: str) -> list[tuple[int, object]]:
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        return [
            (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec, msg)
            for msg in (reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=connections))
        ]


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "dcsteer_bringup.cli", *args],
                          capture_output=True, text=True, timeout=300, check=False)


@pytest.fixture(scope="module")
def pump_loss_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`sim` of the lane change, seed 3, the pump lost at FAULT_AT_S, the rear axle at REAR_OUT_AT_S: its run."""
    run = tmp_path_factory.mktemp("failsafe") / "run"
    result = _cli("sim", "--out", str(run), "--duration", str(DURATION_S), "--seed", "3",
                  "--fault", f"pump_loss@{FAULT_AT_S}", "--fault", f"rear_actuator_unavailable@{REAR_OUT_AT_S}")
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return run


def test_pump_loss_in_the_lane_change_hands_over_to_the_rear_axle_as_the_batch_loop_does(pump_loss_run: Path) -> None:
    bag = pump_loss_run / "bag"
    assert missing_steps(bag, round(DURATION_S * 1000)) == 0

    status = _messages(bag, "/failsafe/status")
    modes = [(stamp * 1e-9, Mode(msg.mode)) for stamp, msg in status]  # type: ignore[attr-defined]
    # Step 0 may be DEGRADED (the pump speed reading starts below the controller's floor), never worse.
    before = [mode for t, mode in modes if t < FAULT_AT_S]
    assert max(before) <= Mode.DEGRADED and before[-1] is Mode.NORMAL
    handover_s = min(t for t, mode in modes if mode is Mode.REAR_AXLE)
    # fault_confirm_s = 0.05 s after the pump speed reading falls below 300 rev/min; sent at the 10 ms vehicle rate.
    assert FAULT_AT_S + 0.05 < handover_s <= FAULT_AT_S + 0.08
    assert all(mode is Mode.REAR_AXLE for t, mode in modes if handover_s <= t < REAR_OUT_AT_S)
    # fallback_confirm_s = 0.1 s after the rear axle's state says it is out (sent every 10 ms).
    clutch_s = min(t for t, mode in modes if mode is Mode.CLUTCH)
    assert REAR_OUT_AT_S + 0.1 <= clutch_s <= REAR_OUT_AT_S + 0.13
    assert all(mode is Mode.CLUTCH for t, mode in modes if t >= clutch_s)
    last = status[-1][1]
    assert "pump_speed_low" in last.reason and "rear axle failed" in last.reason  # type: ignore[attr-defined]

    commands = _messages(bag, "/rear_axle/command")
    angles = np.array([msg.angle_rad for _, msg in commands])  # type: ignore[attr-defined]
    active = np.array([msg.active for _, msg in commands])  # type: ignore[attr-defined]
    stamps_s = np.array([stamp for stamp, _ in commands]) * 1e-9
    steering = (stamps_s > handover_s) & (stamps_s < REAR_OUT_AT_S)
    assert not active[stamps_s < FAULT_AT_S].any() and active[steering].all() and not active[-1]
    assert np.max(np.abs(angles[steering])) > 0.005  # the rear axle steers the lane change

    # The node and the ROS-free loop run the same core on the same inputs: the same commands, step for step.
    batch = run_closed_loop(
        fl60_parameters("single_rack"), Scenario("double_lane_change", 20.0, 1400.0, 3.5, 0.0, 0.0),
        controller_parameters("single_rack"), DURATION_S, seed=3,
        faults=[Fault(PUMP_LOSS, "", 0.0, True, FAULT_AT_S),
                Fault(REAR_ACTUATOR_UNAVAILABLE, "", 0.0, True, REAR_OUT_AT_S)],
    )
    steps = np.round(stamps_s * 1000).astype(int)
    inside = steps < batch.time_s.size
    np.testing.assert_array_equal(angles[inside], batch.rear_angle_command_rad[steps[inside]])
    moments = np.array([msg.yaw_moment_nm for _, msg in _messages(bag, "/brake/yaw_request")])  # type: ignore[attr-defined]
    np.testing.assert_array_equal(moments[inside], batch.yaw_moment_request_nm[steps[inside]])
    clutch = np.array([msg.engaged for _, msg in _messages(bag, "/clutch/command")])  # type: ignore[attr-defined]
    assert clutch[-1] and not clutch[0]
    np.testing.assert_array_equal(clutch[inside], batch.failsafe_mode[steps[inside]] == Mode.CLUTCH)
    status_steps = np.array([round(t * 1000) for t, _ in modes])
    status_modes = np.array([int(mode) for _, mode in modes])
    kept = status_steps < batch.time_s.size
    np.testing.assert_array_equal(status_modes[kept], batch.failsafe_mode[status_steps[kept]])

    # Once the supervisor has the front its valve is parked, at the same step in both: the plate is taken to
    # neutral (the controllers' 0 V on a pump speed below their floor leaves it at 5e-4, unsupervised).
    truth = _messages(bag, "/sim/ground_truth")
    truth_steps = np.array([round(stamp * 1e-6) for stamp, _ in truth])
    betas = np.array([msg.beta for _, msg in truth])  # type: ignore[attr-defined]
    kept = truth_steps < batch.time_s.size
    np.testing.assert_array_equal(betas[kept], batch.beta_true[truth_steps[kept]])
    parked_s = batch.time_s[np.argmax(batch.front_silenced)]
    assert handover_s < parked_s <= handover_s + 0.021 and batch.front_silenced[batch.time_s >= parked_s].all()
    assert np.all(np.abs(betas[truth_steps * 1e-3 > parked_s + 0.5]) < 1e-4), betas[-5:]


def _comparison(output: str) -> dict[str, tuple[int, int, int, str]]:
    rows = {}
    for line in output.splitlines():
        if line.startswith("/"):
            topic, steps, identical, missing, *difference = line.split()
            rows[topic] = (int(steps), int(identical), int(missing), " ".join(difference))
    return rows


def test_replay_through_the_supervisor_is_bit_for_bit_and_shows_a_changed_gain(
        pump_loss_run: Path, tmp_path: Path) -> None:
    """The recorded inputs through a fresh supervisor: the same commands; k_yr = 0 changes the rear axle's."""
    same = _cli("replay", str(pump_loss_run / "bag"), "--through", "failsafe_supervisor", "--out",
                str(tmp_path / "same"))
    assert same.returncode == 0, same.stdout[-3000:] + same.stderr[-3000:]
    rows = _comparison(same.stdout)
    for topic in ("/rear_axle/command", "/clutch/command", "/brake/yaw_request", "/failsafe/status"):
        steps, identical, missing, _ = rows[topic]
        assert steps >= 25 and identical == steps and missing == 0, (topic, rows[topic])
    assert rows["/rear_axle/command"][0] == round(DURATION_S * 100) + 1  # every vehicle step, 0 to the end
    changed = _cli("replay", str(pump_loss_run / "bag"), "--through", "failsafe_supervisor", "--out",
                   str(tmp_path / "changed"), "--set", "failsafe_supervisor.yaw_rate_gain_s=0.0")
    assert changed.returncode == 0, changed.stdout[-3000:] + changed.stderr[-3000:]
    steps, identical, missing, difference = _comparison(changed.stdout)["/rear_axle/command"]
    assert missing == 0 and identical < steps and "feedback_rad" in difference
