"""`scripts/dcsteer replay-can`: a CAN log decoded as the bridge hears it, into a bag the report reads."""

from __future__ import annotations

import math
import subprocess
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import pytest
from rosbags.highlevel import AnyReader

from dcsteer_bag.bag import header_stamp_ns
from dcsteer_bag.can_replay import replay_can_log
from dcsteer_plant.can_bus import open_can_log, to_message
from dcsteer_plant.can_codec import STEERING_TO_TRUCK, TRUCK_TO_STEERING, CanCodec, Frame, default_dbc_path


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "dcsteer_bringup.cli", *args], capture_output=True, text=True,
                          timeout=300, check=False)


def _by_topic(bag: Path) -> dict[str, dict[int, bytes]]:
    """Each topic's messages by stamp, ns (a repeat of a step is the same bytes)."""
    out: dict[str, dict[int, bytes]] = defaultdict(dict)
    with AnyReader([bag]) as reader:
        for connection, _, raw in reader.messages():
            if connection.msgtype.startswith("dcsteer_msgs/"):
                out[connection.topic][header_stamp_ns(bytes(raw))] = bytes(raw)
    return out


def _fields(bag: Path, topic: str) -> dict[int, Any]:
    with AnyReader([bag]) as reader:
        return {header_stamp_ns(bytes(raw)): reader.deserialize(raw, c.msgtype)
                for c, _, raw in reader.messages(connections=[c for c in reader.connections if c.topic == topic])}


#: The wall time the short log starts at (2027), s.
LOG_START_S = 1_800_000_000.0


def _a_short_log(path: Path) -> None:
    """Ten 1 ms cycles of the truck's sensor frames and the valve command, and one ActuatorState whose CRC is
    wrong, written by the bridge's own log writer."""
    codec = CanCodec(default_dbc_path())
    writer = open_can_log(str(path))
    for step in range(10):
        for name, fields in (("ActuatorState", {"position_m": 0.001 * step, "velocity_m_s": 0.01,
                                                "output_angle_rad": 0.0, "road_wheel_angle_rad": 0.002 * step,
                                                "pressure_a_pa": 2.0e6, "pressure_b_pa": 2.1e6}),
                             ("ValveCommand", {"voltage_v": 0.1 * step})):
            frame = codec.encode(name, {s.name: fields.get(s.name, 0.0) for s in codec.data_signals(name)})
            if step == 5 and name == "ActuatorState":
                frame = Frame(frame.arbitration_id, frame.is_extended, frame.is_fd,
                              bytes([frame.data[0] ^ 0x01]) + frame.data[1:])
            writer.on_message_received(to_message(frame, LOG_START_S + step * 1e-3))
    writer.stop()


@pytest.mark.parametrize("suffix", [".log", ".asc", ".blf"])
def test_each_log_format_replays_to_the_same_messages_with_the_refusals_counted(tmp_path: Path, suffix: str) -> None:
    log = tmp_path / f"truck{suffix}"
    _a_short_log(log)
    replay = replay_can_log(log, tmp_path / "bag")
    assert replay.frames == 20
    assert replay.refused == {"E2E wrong CRC (ActuatorState)": 1}
    assert replay.messages["/actuator/state"] == 9 and replay.messages["/pump/valve_command"] == 10
    # Stamped with the frames' log times (no simulation step in this log): a .log keeps them to the microsecond,
    # an .asc counts from its first frame, a .blf from its start (a calendar time to the millisecond).
    actuator = _fields(tmp_path / "bag", "/actuator/state")
    start_ns = min(actuator)
    assert start_ns == {".log": round(LOG_START_S * 1e9), ".asc": 0}.get(suffix, start_ns)
    assert suffix != ".blf" or abs(start_ns * 1e-9 - LOG_START_S) < 1e-3
    assert [round((stamp - start_ns) * 1e-6) for stamp in sorted(actuator)] == [s for s in range(10) if s != 5]
    for stamp, msg in actuator.items():
        step = round((stamp - start_ns) * 1e-6)
        assert msg.road_wheel_angle_rad == pytest.approx(0.002 * step, abs=1e-5)
        assert msg.pressure_b_pa == pytest.approx(2.1e6, rel=1e-3)
    valve = _fields(tmp_path / "bag", "/pump/valve_command")
    assert [round(m.voltage_v, 3) for _, m in sorted(valve.items())] == [round(0.1 * s, 3) for s in range(10)]


@pytest.mark.parametrize(("name", "message"), [
    ("truck.txt", "a CAN log is .log, .asc, .blf (by its extension), not .txt"),
    ("missing.log", "no such file"),
])
def test_a_path_that_is_no_can_log_is_refused_by_name(tmp_path: Path, name: str, message: str) -> None:
    (tmp_path / "truck.txt").write_text("not a log")
    result = _cli("replay-can", str(tmp_path / name), "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    assert name in result.stderr and message in result.stderr, result.stderr
    assert not (tmp_path / "out").exists()  # nothing made for a refused log


def test_a_bridge_log_file_that_cannot_be_written_is_refused_by_name(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"'.*truck\.csv': a CAN log is \.log, \.asc, \.blf"):
        open_can_log(str(tmp_path / "truck.csv"))
    (tmp_path / "file").write_text("")
    with pytest.raises(ValueError, match="cannot be written"):
        open_can_log(str(tmp_path / "file" / "truck.log"))


@pytest.mark.graph
def test_a_log_the_bridge_wrote_replays_to_the_topics_the_bridge_published(tmp_path: Path) -> None:
    """A lockstep `sim --plant can` with `can.log_file`: its log, replayed, gives the truck's topics byte for byte
    as the bridge published them (same core, same stamps), and the commands within their frames' resolution."""
    log = tmp_path / "can.log"
    sim = _cli("sim", "--plant", "can", "--duration", "1", "--set", f"can_bridge.can.log_file={log}",
               "--out", str(tmp_path / "run"))
    assert sim.returncode == 0, sim.stdout[-3000:] + sim.stderr[-3000:]
    result = _cli("replay-can", str(log), "--out", str(tmp_path / "replay"))
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "frames" in result.stdout and (tmp_path / "replay/report/metrics.json").is_file()
    recorded, replayed = _by_topic(tmp_path / "run/bag"), _by_topic(tmp_path / "replay/bag")
    for group in TRUCK_TO_STEERING:
        topic = f"/{group.topic}"
        assert len(recorded[topic]) > 90, topic
        assert replayed[topic] == recorded[topic], topic
    codec = CanCodec(default_dbc_path())
    for group in STEERING_TO_TRUCK:
        topic = f"/{group.topic}"
        sent, decoded = _fields(tmp_path / "run/bag", topic), _fields(tmp_path / "replay/bag", topic)
        assert set(decoded) == set(sent), topic  # every command the graph sent went out, at its step
        for signal in codec.data_signals(group.frames[0]):
            for stamp, msg in decoded.items():
                want, got = getattr(sent[stamp], signal.name), getattr(msg, signal.name)
                assert (got == want if signal.length == 1 else math.isclose(got, want, abs_tol=signal.scale)), \
                    (topic, signal.name, stamp, got, want)


@pytest.mark.graph
def test_with_a_rate_the_decoded_log_is_played_onto_the_graph(tmp_path: Path, ros_node: Any, spin: Any) -> None:
    from dcsteer_common.qos import SENSOR_QOS
    from dcsteer_msgs.msg import ActuatorState

    log = tmp_path / "truck.log"
    _a_short_log(log)
    heard: list[float] = []
    ros_node.create_subscription(ActuatorState, "/actuator/state", lambda m: heard.append(m.position_m), SENSOR_QOS)
    play = subprocess.Popen([sys.executable, "-m", "dcsteer_bringup.cli", "replay-can", str(log), "--rate", "0.5",
                             "--await-reader", "/actuator/state", "--out", str(tmp_path / "out")],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert spin(ros_node, lambda: len(heard) >= 9 or play.poll() is not None, 120.0)
        output = play.communicate(timeout=120)[0]
    finally:
        if play.poll() is None:
            play.kill()
    assert play.returncode == 0, output[-3000:]
    # What the bag holds (the frame with the wrong CRC refused), in the log's order.
    recorded = [m.position_m for _, m in sorted(_fields(tmp_path / "out/bag", "/actuator/state").items())]
    assert heard == recorded and len(recorded) == 9, (heard, recorded)


def test_a_rate_out_of_range_is_refused_before_anything_is_decoded(tmp_path: Path) -> None:
    log = tmp_path / "truck.log"
    _a_short_log(log)
    result = _cli("replay-can", str(log), "--rate", "0", "--out", str(tmp_path / "out"))
    assert result.returncode == 2 and "refused --rate 0: allowed [0.01, 1000]" in result.stderr, result.stderr
    assert not (tmp_path / "out").exists()
