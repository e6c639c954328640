"""`scripts/dcsteer sim`: the whole graph, lockstep, recorded, reported, reproducible."""

from __future__ import annotations

import itertools
import json
import math
import os
import re
import signal
import subprocess
import sys
import threading
from collections import defaultdict
from pathlib import Path
from typing import Any

import pytest
import yaml
from rosbags.highlevel import AnyReader

from dcsteer_bag.bag import header_stamp_ns
from dcsteer_bag.contract import last_sensor_step, missing_steps
from dcsteer_bringup.sim import SUPERVISOR_PROCESS, apply_layout, process_options

pytestmark = pytest.mark.graph

#: Streams the graph computes each step; their bytes must not depend on the machine's load.
CONTRACT_TOPICS = (
    "/actuator/state", "/pump/state", "/handwheel/state", "/vehicle/state", "/sim/ground_truth",
    "/steering/setpoint", "/steering/controller_state", "/pump/swash_plate_command", "/pump/valve_command",
    "/pump/charge_pump_command", "/handwheel/torque_command",
)


def _sim(out: Path, *options: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "dcsteer_bringup.cli", "sim", "--out", str(out), *options],
        capture_output=True, text=True, timeout=300, check=False,
    )


#: Topics whose messages tell the wall-clock life of the processes (start-up, logging), not the steps.
WALL_CLOCK_TOPICS = ("/diagnostics", "/rosout", "/parameter_events")


def _stream_bytes(bag: Path) -> dict[str, list[bytes]]:
    """Every recorded message's bytes by topic in the order of their stamps (each stream's step order), but those
    of WALL_CLOCK_TOPICS. Not in log-time order: a log time is when the recorder heard the message, and under
    load a stream that reaches it by DDS rather than the process tap is heard later than its neighbours."""
    data: dict[str, list[tuple[int, bytes]]] = defaultdict(list)
    with AnyReader([bag]) as reader:
        for connection, _, raw in reader.messages():
            if connection.topic not in WALL_CLOCK_TOPICS:
                data[connection.topic].append((header_stamp_ns(bytes(raw)), bytes(raw)))
    return {topic: [raw for _, raw in sorted(pairs, key=lambda pair: pair[0])] for topic, pairs in data.items()}


def _log_times_follow_the_stamps(bag: Path) -> bool:
    """True when the log times of /actuator/state are the simulation's: within the run, and the typical one
    (the median) within 0.1 s of its stamp. A recorder whose clock missed /clock logs every message at 0; one
    that falls behind under load logs some late, which is the truth of when it heard them."""
    with AnyReader([bag]) as reader:
        pairs = [(timestamp, header_stamp_ns(bytes(raw))) for _, timestamp, raw in
                 reader.messages(connections=[c for c in reader.connections if c.topic == "/actuator/state"])]
    lags = sorted(abs(log_ns - stamp_ns) for log_ns, stamp_ns in pairs)
    last_ns = max(stamp for _, stamp in pairs)
    return (len(pairs) > 1000 and lags[len(lags) // 2] <= 100_000_000
            and all(0 <= log_ns <= last_ns + 2_000_000_000 for log_ns, _ in pairs))


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, str]:
    """Two runs with the same seed in the default layout (the 1 kHz chain in one process)."""
    base = tmp_path_factory.mktemp("sim")
    first = _sim(base / "a", "--duration", "1.5", "--seed", "3")
    assert first.returncode == 0, first.stdout + first.stderr
    second = _sim(base / "b", "--duration", "1.5", "--seed", "3")
    assert second.returncode == 0, second.stdout + second.stderr
    return base / "a", base / "b", first.stdout


@pytest.fixture(scope="module")
def isolated_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The same run with every node a process of its own."""
    run = tmp_path_factory.mktemp("isolated") / "run"
    result = _sim(run, "--duration", "1.5", "--seed", "3", "--layout", "isolated")
    assert result.returncode == 0, result.stdout + result.stderr
    assert len(yaml.safe_load((run / "profile.yaml").read_text())["nodes"]) == 6
    return run


def test_sim_records_every_step_of_every_stream(two_runs: tuple[Path, Path, str]) -> None:
    run, _, output = two_runs
    meta = yaml.safe_load((run / "bag/metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    steps = 1500
    for topic in ("/actuator/state", "/pump/state", "/handwheel/state", "/steering/setpoint",
                  "/steering/controller_state", "/pump/swash_plate_command", "/pump/valve_command"):
        # Step 0 may be said more than once while the graph matches; each step is in the bag once.
        assert counts[topic] == steps + 1, (topic, counts[topic])
    assert counts["/vehicle/state"] == steps // 10 + 1
    assert counts["/clock"] == steps + 1
    assert "stopped cleanly" in output
    assert missing_steps(run / "bag", steps) == 0


def test_sim_writes_a_report_with_the_headline_figures(two_runs: tuple[Path, Path, str]) -> None:
    run, _, output = two_runs
    figures = json.loads((run / "report/metrics.json").read_text())
    assert figures["true_tracking_error_max_m"] < 1e-3
    assert 0.0 < figures["feedforward_share"] <= 1.0
    assert figures["valve_voltage_peak_v"] <= 10.0
    for name in ("position.png", "error.png", "swash_plate.png", "pressures.png", "report.html"):
        assert (run / "report" / name).stat().st_size > 1000, name
    assert "true_tracking_error_max_m" in output


def test_a_clean_end_is_the_plant_finishing_and_says_nothing_keeps_running(two_runs: tuple[Path, Path, str]) -> None:
    output = two_runs[2]
    assert "node plant finished (code 0) in process steering_chain; stopping the graph" in output, output
    assert "the rest keeps running" not in output, output


def test_same_seed_gives_identical_streams(two_runs: tuple[Path, Path, str]) -> None:
    first, second, _ = two_runs
    a, b = _stream_bytes(first / "bag"), _stream_bytes(second / "bag")
    assert set(CONTRACT_TOPICS) <= set(a)
    assert set(a) == set(b)
    for topic in a:
        assert a[topic] == b[topic], topic


def test_the_composed_and_isolated_layouts_give_identical_streams(two_runs: tuple[Path, Path, str],
                                                                   isolated_run: Path) -> None:
    composed, isolated = _stream_bytes(two_runs[0] / "bag"), _stream_bytes(isolated_run / "bag")
    tapped = re.search(r"messages \((\d+) through process taps\)", two_runs[2])
    assert tapped is not None and int(tapped.group(1)) > 10_000  # what only the recorder reads came the tap's way
    assert set(composed) == set(isolated)
    for topic in composed:
        assert composed[topic] == isolated[topic], topic
    assert _log_times_follow_the_stamps(two_runs[0] / "bag") and _log_times_follow_the_stamps(isolated_run / "bag")


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (("--fault", "pump_los@1"), "kind 'pump_los' is not one of"),
        (("--fault", "sensor_stuck:nose@1"), "target 'nose'"),
        (("--fault", "pump_loss"), "has no time"),
        (("--fault", "sensor_drift:piston_position@1"), "sensor_drift needs a magnitude, the drift rate"),
        (("--speed", "50"), "refused --speed 50: allowed 0..35"),
        (("--process-option", "process_tap=maybe"), "process_tap 'maybe' must be true or false"),
        (("--process-option", "gc_freez=true"), "unknown option(s) gc_freez"),
        (("--layout", "isolated", "--process-option", "gc_freeze=true"), "needs a layout with a shared process"),
        (("--set", "supervisor.clutch_installed=false"),
         "refused --set 'supervisor.clutch_installed=false': write NODE.PARAMETER=VALUE with NODE one of recorder, "),
        (("--set", "plant.sim.seed.x=1"), "seed is a parameter of plant, not a group of them"),
    ],
)
def test_bad_options_are_refused_before_anything_starts(tmp_path: Path, options: tuple[str, ...], message: str) -> None:
    result = _sim(tmp_path / "x", *options)
    assert result.returncode == 2
    assert message in result.stdout
    assert "started" not in result.stdout
    assert not (tmp_path / "x").exists()


def test_process_options_go_to_the_layouts_shared_process_read_as_yaml() -> None:
    assert process_options("composed", ["gc_freeze=true", "cpu_affinity=[0]"]) == {
        "steering_chain": {"gc_freeze": True, "cpu_affinity": [0]}}
    assert process_options("controllers", ["process_tap=false"]) == {"controllers": {"process_tap": False}}
    assert process_options("isolated", []) == {}
    # Real time: the chain SCHED_FIFO unless asked otherwise, and the supervisor one below it, never above it.
    def supervisor(priority: int) -> dict[str, dict[str, Any]]:
        return {"failsafe_supervisor": {"sched_fifo_priority": priority, "intra_process": False}}

    assert process_options("composed", [], realtime=True) == {"steering_chain": {"sched_fifo_priority": 50},
                                                              **supervisor(49)}
    assert process_options("composed", ["sched_fifo_priority=0", "process_tap=false"], realtime=True) == {
        "steering_chain": {"sched_fifo_priority": 0, "process_tap": False}, **supervisor(0)}
    assert process_options("controllers", ["sched_fifo_priority=1"], realtime=True) == {
        "controllers": {"sched_fifo_priority": 1}, **supervisor(0)}
    assert process_options("controllers", ["sched_fifo_priority=70"], realtime=True)["failsafe_supervisor"] == \
        supervisor(69)["failsafe_supervisor"]
    assert process_options("isolated", [], realtime=True) == supervisor(0)  # no chain in SCHED_FIFO to stay below


@pytest.mark.parametrize("layout", ["composed", "controllers", "isolated"])
def test_in_real_time_the_supervisor_has_the_process_its_options_name(layout: str) -> None:
    nodes = [{"name": n} for n in ("recorder", "plant", "handwheel_feedback", "steering_controller",
                                   "swash_plate_controller", "failsafe_supervisor")]
    realtime = {n["name"]: n.get("process") for n in apply_layout(nodes, layout, "plant", realtime=True)}
    lockstep = {n["name"]: n.get("process") for n in apply_layout(nodes, layout, "plant")}
    assert realtime["failsafe_supervisor"] == SUPERVISOR_PROCESS
    assert SUPERVISOR_PROCESS in process_options(layout, [], realtime=True)
    assert lockstep["failsafe_supervisor"] is None
    assert {n: p for n, p in realtime.items() if n != "failsafe_supervisor"} == \
        {n: p for n, p in lockstep.items() if n != "failsafe_supervisor"}


def _replay(bag: Path, out: Path, *options: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "dcsteer_bringup.cli", "replay", str(bag), "--out", str(out), *options],
        capture_output=True, text=True, timeout=300, check=False,
    )


def _comparison_rows(output: str) -> dict[str, list[str]]:
    return {line.split()[0]: line.split()[1:] for line in output.splitlines() if line.startswith("/")}


@pytest.mark.parametrize("layout", ["composed", "isolated"])
def test_replay_through_the_same_controllers_is_bit_for_bit(two_runs: tuple[Path, Path, str], isolated_run: Path,
                                                            tmp_path: Path, layout: str) -> None:
    run = two_runs[0] if layout == "composed" else isolated_run
    result = _replay(run / "bag", tmp_path / "replay", "--through", "handwheel_feedback", "steering_controller",
                     "swash_plate_controller")
    assert result.returncode == 0, result.stdout + result.stderr
    rows = _comparison_rows(result.stdout)
    for topic in ("/steering/setpoint", "/pump/swash_plate_command", "/pump/valve_command",
                  "/steering/controller_state", "/handwheel/torque_command", "/pump/charge_pump_command"):
        steps, identical, missing = (int(v) for v in rows[topic][:3])
        assert steps >= 1500 and identical == steps and missing == 0, (topic, rows[topic])


def test_replay_with_a_changed_gain_shows_the_difference(two_runs: tuple[Path, Path, str], tmp_path: Path) -> None:
    run, _, _ = two_runs
    result = _replay(run / "bag", tmp_path / "replay", "--through", "steering_controller",
                     "--set", "steering_controller.arc2.gain_k1_1_s=40.0")
    assert result.returncode == 0, result.stdout + result.stderr
    steps, identical, missing, difference = _comparison_rows(result.stdout)["/pump/swash_plate_command"][:4]
    assert int(missing) == 0 and int(identical) < int(steps)
    assert float(difference) > 1e-4


def test_replay_refuses_unknown_nodes_and_bad_settings(two_runs: tuple[Path, Path, str], tmp_path: Path) -> None:
    run, _, _ = two_runs
    unknown = _replay(run / "bag", tmp_path / "r1", "--through", "steering_wheel")
    assert unknown.returncode == 2 and "cannot replay through steering_wheel" in unknown.stderr
    bad = _replay(run / "bag", tmp_path / "r2", "--through", "steering_controller", "--set", "gain=3")
    assert bad.returncode == 2 and "NODE.PARAMETER=VALUE" in bad.stderr


def test_ctrl_c_stops_the_graph_and_keeps_a_whole_bag(tmp_path: Path) -> None:
    import os
    import signal
    import time

    sim = subprocess.Popen(
        [sys.executable, "-m", "dcsteer_bringup.cli", "sim", "--duration", "60", "--out", str(tmp_path / "run")],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
    )
    started: list[str] = []
    try:
        assert sim.stdout is not None
        for line in sim.stdout:
            started.append(line)
            if "ready:" in line:
                break
        assert "ready:" in started[-1], "".join(started)[-3000:]
        time.sleep(3.0)
        sim.send_signal(signal.SIGINT)
        output = sim.communicate(timeout=60)[0]
    finally:
        if sim.poll() is None:
            os.killpg(sim.pid, signal.SIGKILL)
    assert "SIGINT received; stopping the graph" in output, "".join(started)[-2000:] + output[-3000:]
    bag = tmp_path / "run" / "bag"
    last = last_sensor_step(bag)
    assert last is not None and last > 100, output
    assert f"steps of the lockstep streams missing from the bag: 0 (steps 0..{last - 1})" in output, output[-3000:]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    with AnyReader([bag]) as reader:
        assert sum(1 for _ in reader.messages()) == meta["message_count"] > 1000
    assert (tmp_path / "run" / "report" / "metrics.json").is_file()


def test_where_the_plant_outlives_the_front_a_killed_front_leaves_the_rest_running(tmp_path: Path) -> None:
    import os
    import signal
    import time

    sim = subprocess.Popen(
        [sys.executable, "-m", "dcsteer_bringup.cli", "sim", "--duration", "60", "--layout", "controllers",
         "--out", str(tmp_path / "run")],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
    )
    seen = []
    try:
        assert sim.stdout is not None
        for line in sim.stdout:
            seen.append(line)
            if "[plant]: simulated" in line:
                break
        children = subprocess.run(["ps", "-ww", "-o", "pid=,args=", "--ppid", str(sim.pid)], capture_output=True,
                                  text=True, check=False).stdout.splitlines()
        processes = {("controllers" if "container" in args else args.split()[1].rsplit("/", 1)[-1]): int(pid)
                     for pid, args in (line.split(None, 1) for line in children)}
        assert set(processes) == {"controllers", "truck_sim", "recorder", "failsafe_supervisor"}, children
        os.killpg(processes["controllers"], signal.SIGKILL)
        for line in sim.stdout:
            seen.append(line)
            if "node swash_plate_controller ended with its process controllers" in line:
                break
        time.sleep(2.0)
        for name in ("truck_sim", "recorder", "failsafe_supervisor"):
            assert sim.poll() is None and Path(f"/proc/{processes[name]}").exists(), (name, "".join(seen))
        sim.send_signal(signal.SIGINT)
        output = "".join(seen) + sim.communicate(timeout=60)[0]
    finally:
        if sim.poll() is None:
            os.killpg(sim.pid, signal.SIGKILL)
    for node in ("handwheel_feedback", "steering_controller", "swash_plate_controller"):
        assert f"node {node} ended with its process controllers (code -9); the rest keeps running" in output
    failed = re.search(r"\[dcsteer launch\] failed: (.*)", output)
    assert failed is not None, output[-3000:]
    assert failed.group(1).split(", ") == ["handwheel_feedback", "steering_controller", "swash_plate_controller"], \
        output[-3000:]
    assert (tmp_path / "run" / "bag" / "metadata.yaml").is_file()


def test_linear_cylinder_follows_a_step_on_the_graph(tmp_path: Path) -> None:
    """Square handwheel on the linear cylinder: every node its own process, lockstep."""
    import numpy as np

    from dcsteer_bag.report import load_series

    result = _sim(tmp_path / "run", "--scenario", "square", "--actuator", "linear", "--duration", "3.8")
    assert result.returncode == 0, result.stdout + result.stderr
    series, _, _ = load_series(tmp_path / "run" / "bag")
    t, error = series["tracking_error_m"]
    _, desired = series["setpoint_m"]
    plateau = (t > 1.5) & (t < 1.9)
    assert np.min(np.abs(desired[plateau])) > 0.02  # on the first plateau of the square
    assert np.ptp(desired[plateau]) < 1e-4  # the driver's hands settle there within 0.1 mm
    assert np.max(np.abs(error[plateau])) < 1e-4  # under 0.1 mm at steady state


def test_the_graph_behind_the_can_bridge_drives_the_truck_as_on_the_simulated_plant(
        two_runs: tuple[Path, Path, str], tmp_path: Path) -> None:
    """``--plant can``: the truck behind its bus and the bridge on the plant's topics, nothing else changed.

    Lockstep over the bus gives the run of the simulated plant up to the frames' resolution.
    """
    import numpy as np

    from dcsteer_bag.report import load_series

    sim_run, _, _ = two_runs
    result = _sim(tmp_path / "run", "--plant", "can", "--duration", "1.5", "--seed", "3")
    assert result.returncode == 0, result.stdout[-3000:]
    nodes = {n["name"]: n["executable"] for n in yaml.safe_load((tmp_path / "run/profile.yaml").read_text())["nodes"]}
    assert nodes["plant"] == "truck_can_sim" and nodes["can_bridge"] == "can_bridge"
    assert missing_steps(tmp_path / "run/bag", 1500) == 0
    on_can, _, _ = load_series(tmp_path / "run/bag")
    on_sim, _, _ = load_series(sim_run / "bag")
    for name, tolerance_m in (("true_position_m", 5e-5), ("setpoint_m", 5e-5)):
        (t_can, x_can), (t_sim, x_sim) = on_can[name], on_sim[name]
        common, i_can, i_sim = np.intersect1d(np.round(t_can, 6), np.round(t_sim, 6), return_indices=True)
        assert common.size >= 150, name
        assert np.ptp(x_sim[i_sim]) > 1e-3, name  # the truck steers, so the comparison means something
        assert np.max(np.abs(x_can[i_can] - x_sim[i_sim])) < tolerance_m, name


def test_the_composed_chain_runs_in_real_time_with_commands_flowing_both_ways(tmp_path: Path) -> None:
    """Real time at 1 kHz on the wall clock: sensors reach the controllers, their commands reach the plant.

    Flow, not speed, is checked (a loaded machine overruns; bench realtime has the figures).
    """
    result = _sim(tmp_path / "run", "--mode", "realtime", "--duration", "2")
    assert result.returncode == 0, result.stdout[-3000:]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in yaml.safe_load(
        (tmp_path / "run/bag/metadata.yaml").read_text())["rosbag2_bagfile_information"]["topics_with_message_count"]}
    for topic in ("/actuator/state", "/steering/setpoint", "/pump/swash_plate_command", "/pump/valve_command"):
        assert counts[topic] > 100, counts
    figures = json.loads(result.stdout.split("[plant]: real-time figures ", 1)[1].splitlines()[0])
    assert figures["steps"] == 2000
    assert figures["sensor_to_valve"]["count"] > 100  # the plant received the chain's answers
    assert figures["sensor_to_valve"]["p50_us"] > 0


def test_sim_on_the_can_bus_runs_in_real_time_too(tmp_path: Path) -> None:
    result = _sim(tmp_path / "run", "--plant", "can", "--mode", "realtime", "--duration", "2")
    assert result.returncode == 0, result.stdout[-3000:]
    metadata = yaml.safe_load((tmp_path / "run/bag/metadata.yaml").read_text())
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in metadata["rosbag2_bagfile_information"]["topics_with_message_count"]}
    # Stamped by the bridge on receipt; real time on a shared machine: flow, not rates (bench can has those).
    for topic in ("/actuator/state", "/pump/state", "/handwheel/state", "/pump/valve_command"):
        assert counts[topic] > 100, counts
    for topic in ("/vehicle/state", "/rear_axle/state", "/sim/ground_truth"):
        assert counts[topic] > 10, counts
    metrics = json.loads((tmp_path / "run/report/metrics.json").read_text())
    assert math.isfinite(metrics["true_tracking_error_rms_m"])  # truth and setpoint stamps were matched up


def test_truck_runs_the_graph_on_a_can_bus_with_the_bridge_in_place_of_the_plant(tmp_path: Path) -> None:
    """``dcsteer truck`` against a bus served on 127.0.0.1 (a simulated truck) instead of can0."""
    import subprocess as sp

    from dcsteer_bringup.profile import package_prefix
    from dcsteer_common.config import share_path
    from dcsteer_plant.can_bus import free_port

    port = free_port()
    config = share_path("dcsteer_plant", "config")
    run_file = tmp_path / "truck.yaml"
    run_file.write_text(yaml.safe_dump({"plant": {"ros__parameters": {
        "sim": {"duration_s": 60.0, "wait_for_subscribers_s": 0.0, "speed_m_s": 5.0},
        "can_server": {"port": port}}}}))
    command = [str(package_prefix("dcsteer_plant") / "lib/dcsteer_plant/truck_can_sim"), "--ros-args"]
    for path in (share_path("dcsteer_common", "config/graph_realtime.yaml"), config / "fl60_truck.yaml",
                 config / "actuator_single_rack.yaml", config / "simulation.yaml", config / "can_truck.yaml",
                 run_file):
        command += ["--params-file", str(path)]
    truck = sp.Popen(command, stdout=sp.PIPE, stderr=sp.STDOUT, text=True)
    try:
        result = subprocess.run(
            [sys.executable, "-m", "dcsteer_bringup.cli", "truck", "--interface", "remote",
             "--channel", f"ws://127.0.0.1:{port}/", "--duration", "4", "--out", str(tmp_path / "run")],
            capture_output=True, text=True, timeout=300, check=False,
        )
    finally:
        truck.terminate()
        truck.communicate(timeout=20)
    assert result.returncode == 0, result.stdout[-3000:]
    nodes = [n["executable"] for n in yaml.safe_load((tmp_path / "run/profile.yaml").read_text())["nodes"]]
    assert sorted(nodes) == ["can_bridge", "failsafe_supervisor", "handwheel_feedback", "recorder",
                             "steering_controller", "swash_plate_controller"]
    metadata = yaml.safe_load((tmp_path / "run/bag/metadata.yaml").read_text())
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in metadata["rosbag2_bagfile_information"]["topics_with_message_count"]}
    # From the bus and from the controllers; real time on a shared machine: flow, not rates, is checked here.
    for topic in ("/actuator/state", "/pump/state", "/steering/setpoint", "/pump/valve_command"):
        assert counts.get(topic, 0) > 100, counts
    figures = json.loads((tmp_path / "run/report/metrics.json").read_text())
    assert math.isfinite(figures["measured_tracking_error_rms_m"])


def test_truck_without_a_bus_says_nothing_came_and_fails(tmp_path: Path) -> None:
    """No server at the address: the bridge keeps trying until the run ends, and the run is not a success."""
    from dcsteer_plant.can_bus import free_port

    result = subprocess.run(
        [sys.executable, "-m", "dcsteer_bringup.cli", "truck", "--interface", "remote",
         "--channel", f"ws://127.0.0.1:{free_port()}/", "--duration", "3", "--out", str(tmp_path / "run")],
        capture_output=True, text=True, timeout=300, check=False,
    )
    assert result.returncode != 0
    assert "nothing came from the bus on /actuator/state, /pump/state, /vehicle/state" in result.stdout


def _parent(pid: int) -> int:
    # /proc/PID/stat: "pid (comm) state ppid ..."; comm may hold spaces, so split after its ")".
    return int((Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[1])


def _pid_of(ancestor: int, executable: str) -> int:
    """The pid of the process of ``executable`` (PACKAGE/NAME) that ``ancestor`` started (the launcher's)."""
    for entry in Path("/proc").iterdir():
        try:
            command = (entry / "cmdline").read_bytes().split(b"\0")
            if not any(a.endswith(f"/{executable}".encode()) for a in command):
                continue
            pid = int(entry.name)
            while pid > 1:
                pid = _parent(pid)
                if pid == ancestor:
                    return int(entry.name)
        except (OSError, ValueError, IndexError):
            continue
    raise AssertionError(f"no process {executable} started by {ancestor}")


def _sim_killing(run: Path, executable: str, *options: str) -> tuple[str, float, int]:
    """A lockstep sim of 4 s in which ``executable``'s process is SIGKILLed once the plant has simulated 1 s;
    (what it printed, the simulated time the plant reported just before the kill, its exit code)."""
    sim = subprocess.Popen([sys.executable, "-m", "dcsteer_bringup.cli", "sim", "--duration", "4", "--out", str(run),
                            *options], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines, killed_at_s = [], None
    try:
        assert sim.stdout is not None
        for line in sim.stdout:
            lines.append(line)
            progress = re.search(r"\[plant\]: simulated ([0-9.]+) of", line)
            if killed_at_s is None and progress and float(progress.group(1)) >= 1.0:
                os.kill(_pid_of(sim.pid, executable), signal.SIGKILL)
                killed_at_s = float(progress.group(1))
    finally:
        sim.wait(timeout=300)
    output = "".join(lines)
    assert killed_at_s is not None, output
    name = executable.rsplit("/", 1)[-1]
    assert f"node {name} exited with code -9; the rest keeps running" in output
    assert re.search(r"\[plant\]: simulated 4\.000 s in", output), output  # the plant ran to the end
    return output, killed_at_s, sim.returncode


def test_a_killed_recorder_leaves_the_steering_running_and_its_bag_is_repaired(tmp_path: Path) -> None:
    run = tmp_path / "run"
    output, killed_at_s, code = _sim_killing(run, "dcsteer_bag/recorder")
    assert code == 1, output  # a node died: not a clean stop
    assert re.search(r"dcsteer sim: bag .* was not closed .*; repaired: \d+ messages kept", output), output
    bag = run / "bag"
    with AnyReader([bag]) as reader:
        assert {c.topic for c in reader.connections} >= set(CONTRACT_TOPICS)
    # Every step up to the recorder's flush interval before the kill: 0.5 s of wall time, which is the real-time
    # factor times as much simulated time when lockstep runs faster than real time.
    factor = re.search(r"\[plant\]: simulated 4\.000 s in [0-9.]+ s of wall time \(real-time factor ([0-9.]+)\)",
                       output)
    assert factor is not None, output
    assert missing_steps(bag, round((killed_at_s - 0.5 * max(1.0, float(factor.group(1)))) * 1000)) == 0
    assert (run / "report" / "report.html").is_file()


def test_every_step_is_recorded_while_cpu_hogs_keep_both_cores_busy(tmp_path: Path) -> None:
    """Two busy loops at the graph's own priority, one a core: lockstep slows, and the bag still holds every step
    (the writers keep 10 s of every stream for a stalled recorder: dcsteer_common/qos.py)."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(os.cpu_count() or 2)]
    try:
        result = _sim(tmp_path / "run", "--duration", "3")
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
    assert result.returncode == 0, result.stdout[-3000:]
    assert "steps of the lockstep streams missing from the bag: 0 (steps 0..3000)" in result.stdout
    assert missing_steps(tmp_path / "run/bag", 3000) == 0


def _stamp_s(msg: Any) -> float:
    return float(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)


def test_a_dead_supervisor_leaves_the_front_steering_and_the_report_and_diagnostics_say_so(tmp_path: Path) -> None:
    from dcsteer_bag.contract import EVERY_STEP

    run = tmp_path / "run"
    output, killed_at_s, code = _sim_killing(run, "dcsteer_failsafe/failsafe_supervisor")
    assert code == 1, output  # a node died: not a clean stop
    steps: dict[str, set[int]] = defaultdict(set)
    plant_said = []
    with AnyReader([run / "bag"]) as reader:
        for connection, _, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            if connection.topic in EVERY_STEP:
                steps[connection.topic].add(round(_stamp_s(msg) * 1000))
            if connection.topic == "/diagnostics":
                plant_said += [v.key for st in msg.status if st.hardware_id == "plant" for v in st.values]
    # The front steered on to the end: every step of every 1 kHz stream is in the bag.
    for topic in EVERY_STEP:
        assert steps[topic] == set(range(4001)), (topic, sorted(set(range(4001)) - steps[topic])[:5])
    # The plant held the supervisor's commands and said so; the report names the node and when it went silent.
    assert any(k.startswith("command timeout (rear_axle, clutch, yaw_request)") for k in plant_said), plant_said
    silent = json.loads((run / "report/metrics.json").read_text())["silent_from_s"]
    assert set(silent) == {"failsafe_supervisor"}, silent
    assert killed_at_s - 0.05 <= silent["failsafe_supervisor"] <= killed_at_s + 0.5, (killed_at_s, silent)
    assert "silent_from_s" in output and "failsafe_supervisor" in output.split("silent_from_s", 1)[1]




#: Each front node and the stream it sends.
FRONT_OUTPUTS = [("steering_controller", "/steering/controller_state"),
                 ("swash_plate_controller", "/pump/valve_command"), ("handwheel_feedback", "/steering/setpoint")]


def _front_and_fallback(bag: Path) -> tuple[dict[str, list[float]], list[Any], list[Any]]:
    """The stamps (s) by topic, the /failsafe/status messages and the /rear_axle/command messages of ``bag``."""
    stamps: dict[str, list[float]] = defaultdict(list)
    statuses, rear = [], []
    with AnyReader([bag]) as reader:
        for connection, _, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            if hasattr(msg, "header"):
                stamps[connection.topic].append(_stamp_s(msg))
            if connection.topic == "/failsafe/status":
                statuses.append(msg)
            elif connection.topic == "/rear_axle/command":
                rear.append(msg)
    return stamps, statuses, rear


@pytest.mark.parametrize(("node", "output"), FRONT_OUTPUTS)
def test_a_dead_front_node_is_declared_lost_by_the_supervisor_and_the_plant_runs_to_the_end(
        tmp_path: Path, node: str, output: str) -> None:
    run = tmp_path / "run"
    printed, killed_at_s, code = _sim_killing(run, f"dcsteer_control/{node}", "--layout", "isolated")
    assert code == 1, printed
    stamps, statuses, _ = _front_and_fallback(run / "bag")
    # The plant's streams, the supervisor's commands and the recorder went on to the end.
    for topic in ("/actuator/state", "/pump/state", "/rear_axle/command", "/rear_axle/state"):
        assert max(stamps[topic]) == pytest.approx(4.0), topic
    lost = [s for s in statuses if "front lost" in s.reason]
    assert lost, [s.reason for s in statuses]
    # The first step the supervisor computed without the front's message: the first status after the dead
    # node's last recorded message that names the silence (one at start-up, before the graph armed, is no
    # loss). The bag's last message of the dead node may be earlier than the last one sent: a SIGKILLed
    # publisher's last messages die with it when the recorder lags the chain, as the supervisor heard them.
    recorded_s = max(stamps[output])
    missed_s = _stamp_s(next(s for s in statuses if _stamp_s(s) > recorded_s
                             and ("front_silent" in s.reason or "controller_holding" in s.reason)))
    assert missed_s <= killed_at_s + 1.0, (recorded_s, missed_s, killed_at_s)
    # Lost 0.1 s (failsafe_supervisor.yaml: controller_hold_confirm_s) after the front's last message.
    assert _stamp_s(lost[0]) - (missed_s - 0.001) <= 0.1 + 1e-6, (missed_s, _stamp_s(lost[0]), lost[0].reason)
    assert lost[-1].mode_name in ("REAR_AXLE", "CLUTCH") and _stamp_s(lost[-1]) == pytest.approx(4.0)


#: Real time on a loaded machine: inputs count as fresh for 0.5 s in every node, not 5 ms, so the graph arms.
SLACK_INPUTS = [option for node in ("handwheel_feedback", "steering_controller", "swash_plate_controller",
                                    "failsafe_supervisor")
                for option in ("--set", f"{node}.limits.input_timeout_s=0.5")]


@pytest.mark.parametrize(("node", "output"), FRONT_OUTPUTS)
def test_in_real_time_a_dead_front_node_is_declared_lost_and_the_plant_runs_to_the_end(
        tmp_path: Path, ros_node: Any, spin: Any, node: str, output: str) -> None:
    """Real time at 1 kHz, every node its own process: ``node`` is SIGKILLed once the supervisor is armed (its
    /diagnostics say so; from then on a lost front latches), and its watchdog hands over without the front.

    Behaviour, not speed: on a loaded machine the graph may lose its front to the load before the kill (a
    correct decision, which bench realtime measures), so the hand-over's timing is checked only when the front
    was lost after it died."""
    from diagnostic_msgs.msg import DiagnosticArray

    from dcsteer_common.qos import DIAGNOSTICS_QOS

    armed: list[str] = []
    ros_node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: armed.extend(
        v.value for s in m.status if s.hardware_id == "failsafe_supervisor" for v in s.values if v.key == "armed"),
        DIAGNOSTICS_QOS)
    run = tmp_path / "run"
    sim = subprocess.Popen([sys.executable, "-m", "dcsteer_bringup.cli", "sim", "--mode", "realtime",
                            "--duration", "10", "--layout", "isolated", *SLACK_INPUTS, "--out", str(run)],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    drain = threading.Thread(target=lambda: lines.extend(sim.stdout or ()), daemon=True)  # a full pipe stalls it
    drain.start()
    try:
        assert spin(ros_node, lambda: "True" in armed or sim.poll() is not None, 120.0), "".join(lines)
        assert sim.poll() is None, "".join(lines)
        os.kill(_pid_of(sim.pid, f"dcsteer_control/{node}"), signal.SIGKILL)
    finally:
        sim.wait(timeout=300)
        drain.join(timeout=30)
    printed = "".join(lines)
    assert sim.returncode == 1, printed  # a node died: not a clean stop
    assert f"node {node} exited with code -9; the rest keeps running" in printed
    figures = json.loads(printed.split("[plant]: real-time figures ", 1)[1].splitlines()[0])
    assert figures["steps"] == 10000, printed  # the plant ran to the end
    stamps, statuses, rear = _front_and_fallback(run / "bag")
    for topic in ("/actuator/state", "/pump/state", "/handwheel/state"):  # every step the plant made is in the bag
        assert len(stamps[topic]) == 10000, (topic, len(stamps[topic]))
    front_stopped_s = max(stamps[output])
    lost = [s for s in statuses if "front lost" in s.reason]
    assert lost and lost[-1].mode_name in ("REAR_AXLE", "CLUTCH"), [s.reason for s in statuses[-3:]]
    in_force = [s for s in statuses if _stamp_s(s) <= front_stopped_s][-1:]
    if _stamp_s(lost[0]) > front_stopped_s and in_force and in_force[0].mode_name == "NORMAL":
        # Lost for the kill, from a quiet NORMAL: never before controller_hold_confirm_s of silence. (A condition
        # the load raised before the kill, DEGRADED then, may confirm sooner: its clock ran from before.)
        assert _stamp_s(lost[0]) - front_stopped_s >= 0.1 - 1e-3, (front_stopped_s, _stamp_s(lost[0]))
    # The supervisor went on commanding the rear axle to about the plant's last step.
    after = [r for r in rear if _stamp_s(r) > front_stopped_s]
    assert len(after) > 10 and (after[-1].active or lost[-1].mode_name != "REAR_AXLE"), after[-1:]
    assert max(stamps["/rear_axle/command"]) >= max(stamps["/actuator/state"]) - 1.0


def test_at_safe_stop_the_brakes_stop_the_truck_and_the_run_ends_once_it_stands(tmp_path: Path) -> None:
    """No steering path left (pump lost, rear axle out, no clutch, differential braking spent): the supervisor
    asks the brakes for its SAFE_STOP deceleration, the truck stands, and the graph ends there, cleanly."""
    run = tmp_path / "run"
    result = _sim(run, "--speed", "10", "--duration", "30", "--fault", "rear_actuator_unavailable@0.3",
                  "--fault", "pump_loss@0.5", "--set", "failsafe_supervisor.clutch_installed=false",
                  "--set", "failsafe_supervisor.differential_braking_max_s=0.5")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "missing from the bag: 0 " in result.stdout, result.stdout
    modes, speeds, requests = [], [], []
    with AnyReader([run / "bag"]) as reader:
        for connection, _, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            if connection.topic == "/failsafe/status":
                modes.append((_stamp_s(msg), msg.mode_name))
            elif connection.topic == "/sim/ground_truth":
                speeds.append((_stamp_s(msg), msg.speed_m_s))
            elif connection.topic == "/brake/yaw_request":
                requests.append((_stamp_s(msg), msg.deceleration_m_s2))
    safe_stop_s = min(t for t, mode in modes if mode == "SAFE_STOP")
    assert 0.5 < safe_stop_s < 2.0, modes
    # Nothing is asked of the brakes before SAFE_STOP; from then on 2 m/s^2 (failsafe_supervisor.yaml).
    assert all(d == 0.0 for t, d in requests if t < safe_stop_s)
    assert {d for t, d in requests if t > safe_stop_s + 0.011} == {2.0}
    # From 10 m/s at 2 m/s^2 the truck stands 5 s later, and the run ends there rather than at 30 s.
    end_s = speeds[-1][0]
    assert speeds[-1][1] < 0.05 and safe_stop_s + 4.9 < end_s < safe_stop_s + 5.2, (safe_stop_s, speeds[-3:])
    assert all(later <= earlier for (_, earlier), (_, later) in itertools.pairwise(speeds))
    assert "the truck stands on the fail-safe's stop request" in result.stdout + result.stderr
