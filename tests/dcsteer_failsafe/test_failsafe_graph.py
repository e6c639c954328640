"""The supervisor in the whole graph: a pump lost in the lane change hands the steering to the rear axle."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from dcsteer_failsafe.supervisor import Mode
from dcsteer_plant.driver import Scenario
from dcsteer_plant.faults import PUMP_LOSS, Fault
from dcsteer_plant.parameters import fl60_parameters
from dcsteer_tools.batch_sim import controller_parameters, run_closed_loop
from dcsteer_tools.contract import missing_steps

pytestmark = pytest.mark.graph

FAULT_AT_S = 1.0
DURATION_S = 2.5


def _messages(bag: Path, topic: str) -> list[tuple[int, object]]:
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        return [
            (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec, msg)
            for msg in (reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=connections))
        ]


def test_pump_loss_in_the_lane_change_hands_over_to_the_rear_axle_as_the_batch_loop_does(tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "dcsteer_tools.cli", "sim", "--out", str(tmp_path / "run"), "--duration",
         str(DURATION_S), "--seed", "3", "--fault", f"pump_loss@{FAULT_AT_S}"],
        capture_output=True, text=True, timeout=300, check=False,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    bag = tmp_path / "run/bag"
    assert missing_steps(bag, round(DURATION_S * 1000)) == 0

    status = _messages(bag, "/failsafe/status")
    modes = [(stamp * 1e-9, Mode(msg.mode)) for stamp, msg in status]  # type: ignore[attr-defined]
    # Step 0 may be DEGRADED (the pump speed reading starts below the controller's floor), never worse.
    before = [mode for t, mode in modes if t < FAULT_AT_S]
    assert max(before) <= Mode.DEGRADED and before[-1] is Mode.NORMAL
    handover_s = min(t for t, mode in modes if mode is Mode.REAR_AXLE)
    # fault_confirm_s = 0.05 s, decided at the 10 ms vehicle rate.
    assert FAULT_AT_S < handover_s <= FAULT_AT_S + 0.07
    assert all(mode is Mode.REAR_AXLE for t, mode in modes if t >= handover_s)
    last = status[-1][1]
    assert "pump_speed_low" in last.reason and last.mode_name == "REAR_AXLE"  # type: ignore[attr-defined]

    commands = _messages(bag, "/rear_axle/command")
    angles = np.array([msg.angle_rad for _, msg in commands])  # type: ignore[attr-defined]
    active = np.array([msg.active for _, msg in commands])  # type: ignore[attr-defined]
    stamps_s = np.array([stamp for stamp, _ in commands]) * 1e-9
    assert not active[stamps_s < FAULT_AT_S].any() and active[stamps_s > handover_s].all()
    assert np.max(np.abs(angles[stamps_s > handover_s])) > 0.005  # the rear axle steers the lane change

    # The node and the ROS-free loop run the same core on the same inputs: the same commands, step for step.
    batch = run_closed_loop(
        fl60_parameters("single_rack"), Scenario("double_lane_change", 20.0, 1400.0, 3.5, 0.0, 0.0),
        controller_parameters("single_rack"), DURATION_S, seed=3, faults=[Fault(PUMP_LOSS, "", 0.0, True, FAULT_AT_S)],
    )
    steps = np.round(stamps_s * 1000).astype(int)
    inside = steps < batch.time_s.size
    np.testing.assert_array_equal(angles[inside], batch.rear_angle_command_rad[steps[inside]])
