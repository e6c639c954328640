"""The recorder: bags that rosbags and mcap-ros2 read, no loss, crash safety."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from std_msgs.msg import Float64MultiArray

from dcsteer_bag.bag import is_closed, iter_complete_records, repair, repair_if_unclosed
from dcsteer_bringup.cli import main as cli_main
from dcsteer_bringup.profile import package_prefix
from dcsteer_common.qos import DIAGNOSTICS_QOS, SENSOR_QOS, STATUS_QOS
from dcsteer_msgs.msg import ActuatorState, FailSafeStatus

pytestmark = pytest.mark.graph
CONFIG = Path(__file__).resolve().parents[2] / "ros2_ws/src/dcsteer_bag/config/recorder.yaml"


def _start_recorder(tmp_path: Path, bag: Path, **overrides: Any) -> subprocess.Popen[str]:
    run_file = tmp_path / "run.yaml"
    run_file.write_text(yaml.safe_dump({"recorder": {"ros__parameters": {"bag_path": str(bag), **overrides}}}))
    return subprocess.Popen(
        [str(package_prefix("dcsteer_bag") / "lib/dcsteer_bag/recorder"), "--ros-args",
         "--params-file", str(CONFIG), "--params-file", str(run_file)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )


def _publish(node: Any, spin: Any, seconds: float, rate_hz: float) -> int:
    """Publish ActuatorState at ``rate_hz`` for ``seconds``; return how many were sent."""
    publisher = node.create_publisher(ActuatorState, "/actuator/state", SENSOR_QOS)
    status = node.create_publisher(FailSafeStatus, "/failsafe/status", STATUS_QOS)
    status.publish(FailSafeStatus(mode=FailSafeStatus.NORMAL, mode_name="NORMAL"))
    assert spin(node, lambda: publisher.get_subscription_count() > 0, 15.0), "recorder never subscribed"
    sent = 0
    period = 1.0 / rate_hz
    start = time.monotonic()
    while time.monotonic() - start < seconds:
        msg = ActuatorState(position_m=sent * 1e-6, pressure_a_pa=1e5 + sent)
        publisher.publish(msg)
        sent += 1
        next_time = start + sent * period
        while time.monotonic() < next_time:
            pass
    return sent


def test_bag_opens_everywhere_and_holds_every_message(tmp_path: Path, ros_node: Any, spin: Any) -> None:
    bag = tmp_path / "bag"
    recorder = _start_recorder(tmp_path, bag)
    try:
        sent = _publish(ros_node, spin, 3.0, 1000.0)
        time.sleep(0.5)
    finally:
        recorder.send_signal(signal.SIGINT)
        output = recorder.communicate(timeout=20)[0]
    assert recorder.returncode == 0, output
    assert "/actuator/state" in output
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts["/actuator/state"] == sent
    assert counts["/failsafe/status"] == 1
    with AnyReader([bag]) as reader:
        decoded = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()
                   if c.topic == "/actuator/state"]
        assert sum(1 for _ in reader.messages()) == meta["message_count"]
    assert len(decoded) == sent
    assert [round(m.pressure_a_pa) for m in decoded] == [100000 + i for i in range(sent)]
    with open(bag / "bag_0.mcap", "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        positions = [m.position_m for _, c, _, m in reader.iter_decoded_messages() if c.topic == "/actuator/state"]
    assert positions == [i * 1e-6 for i in range(sent)]


def test_no_message_lost_at_the_graphs_full_rates_over_20_s(tmp_path: Path, ros_node: Any, spin: Any) -> None:
    """Seven 1 kHz streams and two 100 Hz streams, as the lockstep graph at real time, for 20 s."""
    from dcsteer_msgs.msg import (
        ControllerState,
        GroundTruth,
        HandwheelState,
        PumpState,
        SteeringSetpoint,
        SwashPlateCommand,
        ValveCommand,
        VehicleState,
    )

    fast = {"/actuator/state": ActuatorState, "/pump/state": PumpState, "/handwheel/state": HandwheelState,
            "/steering/setpoint": SteeringSetpoint, "/steering/controller_state": ControllerState,
            "/pump/swash_plate_command": SwashPlateCommand, "/pump/valve_command": ValveCommand}
    slow = {"/vehicle/state": VehicleState, "/sim/ground_truth": GroundTruth}
    bag = tmp_path / "bag"
    recorder = _start_recorder(tmp_path, bag)
    publishers = {t: (ros_node.create_publisher(m, t, SENSOR_QOS), m()) for t, m in {**fast, **slow}.items()}
    sent = dict.fromkeys(publishers, 0)
    try:
        assert spin(ros_node, lambda: all(p.get_subscription_count() for p, _ in publishers.values()), 15.0)
        start = time.monotonic()
        for step in range(20_000):
            for topic in fast if step % 10 else publishers:
                publisher, msg = publishers[topic]
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(step * 1_000_000, 1_000_000_000)
                publisher.publish(msg)
                sent[topic] += 1
            while time.monotonic() < start + (step + 1) * 1e-3:
                pass
        # A sample lost in transport at the very end has no later sample to reveal the gap: the writer's
        # next heartbeat (Fast DDS: 3 s) does, and the repair comes from its history.
        time.sleep(3.5)
    finally:
        recorder.send_signal(signal.SIGINT)
        output = recorder.communicate(timeout=30)[0]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert {t: counts.get(t) for t in sent} == sent, output


def test_sigkill_loses_at_most_the_flush_interval(tmp_path: Path, ros_node: Any, spin: Any,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "bag"
    rate_hz, flush_s = 500.0, 0.25
    recorder = _start_recorder(tmp_path, bag, flush_interval_s=flush_s)
    try:
        sent = _publish(ros_node, spin, 2.0, rate_hz)
        time.sleep(0.05)
    finally:
        os.kill(recorder.pid, signal.SIGKILL)
        recorder.communicate(timeout=10)
    records = list(iter_complete_records(bag / "bag_0.mcap"))
    kept = [r for r in records if r[1].topic == "/actuator/state"]
    # Messages of the last flush interval, plus a margin of one discovery/flush period of jitter.
    allowed_loss = int(rate_hz * (flush_s + 0.05)) + int(rate_hz * 0.05)
    assert sent - allowed_loss <= len(kept) <= sent
    assert not is_closed(bag)
    assert cli_main(["bag", "info", str(bag)]) == 0
    info = capsys.readouterr().out
    assert "state:     not closed" in info and f"messages:  {len(records)}" in info
    assert re.search(rf"/actuator/state +{len(kept)}  dcsteer_msgs/msg/ActuatorState", info), info
    repaired = repair(bag)
    assert repaired.messages == len(records) and repaired.original == bag / "bag_0.mcap.unclosed"
    assert is_closed(bag) and repair_if_unclosed(bag) is None
    with AnyReader([bag]) as reader:
        assert sum(1 for c, _, _ in reader.messages() if c.topic == "/actuator/state") == len(kept)
    with open(bag / "bag_0.mcap", "rb") as stream:  # the mcap library's reader takes it whole, with its index
        summary = make_reader(stream).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == len(records)
    assert cli_main(["bag", "info", str(bag)]) == 0
    assert "state:     closed" in capsys.readouterr().out
    # The file as the recorder left it is kept: the repair loses nothing of it.
    assert list(iter_complete_records(repaired.original)) == records


def test_unwritable_directory_is_a_clear_error(tmp_path: Path) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    # root ignores permission bits, but nobody can create a directory in /proc
    bag = Path("/proc/dcsteer_cannot_write_here/bag") if os.geteuid() == 0 else locked / "bag"
    recorder = _start_recorder(tmp_path, bag)
    output = recorder.communicate(timeout=30)[0]
    assert recorder.returncode != 0
    assert "cannot create bag" in output and str(bag.parent) in output


def test_a_nearly_full_disk_closes_the_bag_and_says_so(tmp_path: Path, ros_node: Any, spin: Any) -> None:
    """Below min_free_bytes (here 1 PiB, more than any disk has) the bag is closed, readable, and the error shown."""
    reports: list[str] = []
    ros_node.create_subscription(
        DiagnosticArray, "/diagnostics",
        lambda m: reports.extend(s.message for s in m.status if s.level == DiagnosticStatus.ERROR), DIAGNOSTICS_QOS,
    )
    bag = tmp_path / "bag"
    recorder = _start_recorder(tmp_path, bag, min_free_bytes=1 << 50)
    output = recorder.communicate(timeout=30)[0]
    assert recorder.returncode == 3, output
    assert f"below min_free_bytes = {1 << 50}: bag closed, recording stopped" in output
    assert spin(ros_node, lambda: any("below min_free_bytes" in r for r in reports), 10.0), reports
    assert (bag / "metadata.yaml").exists()
    with open(next(bag.glob("*.mcap")), "rb") as stream:
        assert make_reader(stream).get_summary() is not None  # closed with its summary and index


def test_float_arrays_and_definitions_roundtrip(tmp_path: Path, ros_node: Any, spin: Any) -> None:
    bag = tmp_path / "bag"
    recorder = _start_recorder(tmp_path, bag)
    publisher = ros_node.create_publisher(Float64MultiArray, "/probe/array", SENSOR_QOS)
    try:
        assert spin(ros_node, lambda: publisher.get_subscription_count() > 0, 15.0)
        publisher.publish(Float64MultiArray(data=[1.5, -2.25, 3e9]))
        spin(ros_node, lambda: False, 0.5)
    finally:
        recorder.send_signal(signal.SIGINT)
        recorder.communicate(timeout=20)
    with AnyReader([bag]) as reader:
        (connection, _, raw), = [m for m in reader.messages() if m[0].topic == "/probe/array"]
        assert list(reader.deserialize(raw, connection.msgtype).data) == [1.5, -2.25, 3e9]
