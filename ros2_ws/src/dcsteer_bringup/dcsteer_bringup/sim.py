"""``scripts/dcsteer sim``: the whole graph on the simulated truck, recorded, with a report."""

from __future__ import annotations

import argparse
from typing import Any

import yaml

from dcsteer_bag.contract import last_sensor_step, missing_steps
from dcsteer_bringup.run_profile import (
    add_ros_interface_option,
    apply_settings,
    launch_and_report,
    run_directory,
    write_run_profile,
)
from dcsteer_common.config import share_path
from dcsteer_common.limits import ACTUATORS
from dcsteer_common.node_launch import NODE_LAUNCHES
from dcsteer_common.step_inputs import MODES
from dcsteer_control.steering import CONTROLLERS
from dcsteer_plant.scenario_presets import scenario_presets

PLANTS = ("sim", "can")
#: The 1 kHz chain: the three control nodes and the node that speaks the plant's topics.
CHAIN_CONTROLLERS = ("handwheel_feedback", "steering_controller", "swash_plate_controller")
#: How the chain shares processes. The fail-safe supervisor and the recorder are processes of their own in
#: every layout: the fallback must outlive the front (section 6.2), and a recorder must not slow what it records.
LAYOUTS = {
    "composed": "the chain (three controllers and the plant or the CAN bridge) in one process",
    "controllers": "the three controllers in one process, the plant or the CAN bridge in its own: "
                   "the plant outlives the front's process",
    "isolated": "every node a process of its own",
}


#: The process of several nodes in each layout that has one.
SHARED_PROCESS = {"composed": "steering_chain", "controllers": "controllers"}


#: Process options of the shared process in real time, unless --process-option says otherwise: the 1 kHz
#: chain SCHED_FIFO at 50, the priority of ros2_control's controller manager (its ``thread_priority``), so
#: the recorder and the supervisor never preempt a step; where the OS refuses it, the process says so and
#: runs SCHED_OTHER (docs/composition.md, "Real time").
REALTIME_PROCESS_OPTIONS = {"sched_fifo_priority": 50}
#: In real time the fail-safe supervisor runs in a process of its own (over plain DDS, as in lockstep),
#: SCHED_FIFO one priority below the chain's (:func:`supervisor_options`): it judges each step by its age,
#: and as SCHED_OTHER the recorder's slices left its inputs over 5 ms old, which is a silent front to it
#: (docs/composition.md, "Real time").
SUPERVISOR_NODE = SUPERVISOR_PROCESS = "failsafe_supervisor"


def supervisor_options(chain_priority: int) -> dict[str, Any]:
    """The supervisor's process options in real time: SCHED_FIFO just below ``chain_priority`` (so it never
    preempts a step), SCHED_OTHER where the chain has no SCHED_FIFO (1 or less) to stay below."""
    return {"sched_fifo_priority": chain_priority - 1 if chain_priority > 1 else 0, "intra_process": False}


def process_options(layout: str, options: list[str], realtime: bool = False) -> dict[str, dict[str, Any]]:
    """The profile's ``processes:`` section for ``--process-option NAME=VALUE`` (each value read as YAML),
    for the shared process of ``layout`` (in ``realtime``, over REALTIME_PROCESS_OPTIONS), and in
    ``realtime`` the supervisor's (:func:`supervisor_options`); CompositionError names what is wrong."""
    from dcsteer_bringup.container import CompositionError, check_options

    if layout not in SHARED_PROCESS:
        if options:
            raise CompositionError(f"--process-option needs a layout with a shared process "
                                   f"({', '.join(SHARED_PROCESS)}), not {layout}")
        return {SUPERVISOR_PROCESS: supervisor_options(0)} if realtime else {}
    values: dict[str, Any] = dict(REALTIME_PROCESS_OPTIONS) if realtime else {}
    for option in options:
        name, sep, value = option.partition("=")
        if not sep or not name:
            raise CompositionError(f"--process-option {option!r} must be NAME=VALUE")
        values[name] = yaml.safe_load(value)
    process = SHARED_PROCESS[layout]
    shared = {process: check_options(values, f"--process-option (process {process})")} if values else {}
    if realtime:
        shared[SUPERVISOR_PROCESS] = supervisor_options(values.get("sched_fifo_priority", 0))
    return shared


def apply_layout(nodes: list[dict[str, Any]], layout: str, plant_side: str,
                 realtime: bool = False) -> list[dict[str, Any]]:
    """``nodes`` with the ``process`` of each chain node in ``layout``, and in ``realtime`` the supervisor's
    (SUPERVISOR_PROCESS); the plant side (``plant`` or ``can_bridge``) is built last in its process, after the
    controllers it serves."""
    if layout not in LAYOUTS:
        raise ValueError(f"layout {layout!r} is not one of {', '.join(LAYOUTS)}")
    shared = {"composed": (*CHAIN_CONTROLLERS, plant_side), "controllers": CHAIN_CONTROLLERS, "isolated": ()}[layout]
    process = SHARED_PROCESS.get(layout)
    # Where the plant outlives the front, a lost front leaves the rest running (section 6.2's fallback).
    on_exit = {"on_exit": "continue"} if layout == "controllers" else {}
    placed = [{**n, "process": process, **on_exit} if n["name"] in shared else n for n in nodes]
    if realtime:
        placed = [{**n, "process": SUPERVISOR_PROCESS} if n["name"] == SUPERVISOR_NODE else n for n in placed]
    return sorted(placed, key=lambda n: n["name"] == plant_side and layout == "composed")


def fault_kinds() -> list[tuple[str, str]]:
    """Fault kinds with their one-line meaning, from the FaultInjection message definition."""
    lines = share_path("dcsteer_msgs", "msg/FaultInjection.msg").read_text().splitlines()
    kinds = []
    for line in lines:
        if line.startswith("string ") and "=" in line.split("#")[0]:
            value = line.split("=", 1)[1].split("#")[0].strip().strip('"')
            meaning = line.split("#", 1)[1].strip() if "#" in line else ""
            kinds.append((value, meaning))
    return kinds


def profile_entry(executable: str, mode: str, actuator: str, **extra: Any) -> dict[str, Any]:
    """A node of a run as its profile lists it: name, package, executable and parameter files from the graph's
    description (:data:`dcsteer_common.node_launch.NODE_LAUNCHES`), and ``extra`` entries."""
    node = NODE_LAUNCHES[executable]
    return {"name": node.name, "package": node.package, "executable": node.executable,
            "parameters": node.parameter_uris(mode, actuator), **extra}


def recorder_and_controllers(mode: str, actuator: str) -> list[dict[str, Any]]:
    """The nodes every run has whatever the plant: the recorder (stopped last), the three controllers and the
    fail-safe supervisor. None of them ends the graph when it dies: the plant steps on (holding a dead node's
    commands), the supervisor takes over from a dead front, and the launcher names the dead node."""
    goes_on = {"on_exit": "continue"}
    return [profile_entry("recorder", mode, actuator, stop_last=True, **goes_on),
            *(profile_entry(name, mode, actuator, **goes_on) for name in (*CHAIN_CONTROLLERS, SUPERVISOR_NODE))]


def can_bridge_node(mode: str, actuator: str) -> dict[str, Any]:
    """The CAN bridge in place of the simulated plant (its bus is set by the run's parameters)."""
    return profile_entry("can_bridge", mode, actuator, on_exit="continue")


def sim_nodes(args: argparse.Namespace) -> list[dict[str, Any]]:
    """The nodes of a simulation run, each with its installed parameter files."""
    plant = [profile_entry("truck_sim", args.mode, args.actuator)]
    if args.plant == "can":
        # The truck behind its CAN bus, and the bridge that puts the bus on the plant's topics.
        plant = [profile_entry("truck_can_sim", args.mode, args.actuator), can_bridge_node(args.mode, args.actuator)]
    recorder, *controllers = recorder_and_controllers(args.mode, args.actuator)
    return apply_layout([recorder, *plant, *controllers], args.layout, "can_bridge" if args.plant == "can" else "plant",
                        realtime=args.mode == "realtime")


def run_sim(args: argparse.Namespace) -> int:
    """Run one simulation; write the bag and the report into the run directory."""
    from dcsteer_plant.fault_schedule import parse_fault

    for spec in args.fault:
        try:
            parse_fault(spec)
        except ValueError as exc:
            print(f"dcsteer sim: refused --fault: {exc}")
            return 2
    for name, value, low, high in (("--speed", args.speed, 0.0, 35.0), ("--duration", args.duration, 0.001, 36000.0)):
        if value is not None and not low <= value <= high:
            print(f"dcsteer sim: refused {name} {value:g}: allowed {low:g}..{high:g}")
            return 2
    try:
        processes = process_options(args.layout, args.process_option, realtime=args.mode == "realtime")
    except ValueError as exc:
        print(f"dcsteer sim: refused {exc}")
        return 2
    presets = scenario_presets()
    preset = presets[args.scenario]
    run_dir = run_directory(args.out, args.scenario, "sim")
    if run_dir is None:
        return 2
    sim = {
        "scenario": preset["kind"],
        "speed_m_s": float(args.speed if args.speed is not None else preset["speed_m_s"]),
        "engine_speed_rpm": float(preset["engine_speed_rpm"]),
        "path_size_m": float(preset["path_size_m"]),
        "amplitude_rad": float(preset["amplitude_rad"]),
        "frequency_hz": float(preset["frequency_hz"]),
        "seed": int(args.seed),
        "duration_s": float(args.duration if args.duration is not None else preset["duration_s"]),
        "faults": ";".join(args.fault),
    }
    overrides: dict[str, Any] = {"plant": {"sim": sim}, "recorder": {"bag_path": str(run_dir / "bag")},
                                 "steering_controller": {"controller": args.controller}}
    if args.plant == "can":
        from dcsteer_plant.can_bus import free_port

        port = free_port()
        overrides["plant"]["can_server"] = {"port": port}
        # The bridge, like the simulated plant, holds the first step until the recorder hears it.
        overrides["can_bridge"] = {"can": {"interface": "remote", "channel": f"ws://127.0.0.1:{port}/",
                                           "wait_for_subscribers_s": 30.0}}
    nodes = sim_nodes(args)
    try:
        apply_settings(overrides, args.set, [n["name"] for n in nodes])
    except ValueError as exc:
        print(f"dcsteer sim: refused {exc}")
        return 2
    profile = write_run_profile(
        run_dir,
        nodes,
        overrides,
        f"dcsteer sim {args.scenario} ({args.controller}, {args.actuator}, {args.mode}, plant {args.plant})",
        processes=processes,
    )
    print(f"dcsteer sim: {args.scenario} at {sim['speed_m_s']:g} m/s for {sim['duration_s']:g} s, "
          f"{args.controller}, {args.actuator}, {args.mode}, layout {args.layout}; run in {run_dir}", flush=True)
    code, bag = launch_and_report(profile, "sim", ros_interface=args.ros_interface)
    if bag is None:
        return code
    if args.mode == "lockstep":
        # A run stopped early (Ctrl-C, a recorder that died) is checked up to the last step its bag reached.
        total, last = round(sim["duration_s"] * 1000), last_sensor_step(bag)
        if last is None:
            print("dcsteer sim: steps of the lockstep streams missing from the bag: not checked (no step recorded)")
        else:
            stopped = last < total
            steps = max(0, last - 1) if stopped else total
            print(f"dcsteer sim: steps of the lockstep streams missing from the bag: "
                  f"{missing_steps(bag, steps, stopped=stopped)} "
                  f"(steps 0..{steps})")
    print(f"dcsteer sim: bag {bag}\ndcsteer sim: report {run_dir / 'report'}")
    return code


def add_process_option(parser: argparse.ArgumentParser) -> None:
    """``--process-option NAME=VALUE``, repeatable (``sim`` and ``truck``)."""
    from dcsteer_bringup.container import PROCESS_OPTIONS

    parser.add_argument("--process-option", action="append", default=[], metavar="NAME=VALUE",
                        help="an option of the layout's shared process (repeatable): "
                             + "; ".join(f"{k}: {v}" for k, v in PROCESS_OPTIONS.items()))


def add_parser(sub: Any) -> None:
    """The ``sim`` subcommand's options."""
    sim = sub.add_parser("sim", help="run the whole graph on the simulated truck, record it, report on it")
    sim.add_argument("--scenario", default="double_lane_change", choices=list(scenario_presets()))
    sim.add_argument("--speed", type=float, metavar="M_S", help="truck speed, m/s (default: the scenario's)")
    sim.add_argument("--duration", type=float, metavar="SECONDS", help="simulated time (default: the scenario's)")
    sim.add_argument("--fault", action="append", default=[], metavar="KIND@SECONDS",
                     help="inject a fault, KIND[:TARGET[:MAGNITUDE]]@SECONDS (repeatable; see `scenarios`)")
    sim.add_argument("--controller", default="arc2", choices=CONTROLLERS)
    sim.add_argument("--actuator", default="single_rack", choices=ACTUATORS)
    sim.add_argument("--plant", default="sim", choices=PLANTS)
    sim.add_argument("--mode", default="lockstep", choices=MODES)
    sim.add_argument("--layout", default="composed", choices=list(LAYOUTS),
                     help="which nodes share a process: " + "; ".join(f"{k}: {v}" for k, v in LAYOUTS.items()))
    add_process_option(sim)
    add_ros_interface_option(sim)
    sim.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                     help="change a parameter of a node of the run (repeatable; the value read as YAML, so a "
                          "float parameter is written 3.0), e.g. failsafe_supervisor.clutch_installed=false")
    sim.add_argument("--seed", type=int, default=1)
    sim.add_argument("--out", help="run directory (default: runs/<time>-<scenario>)")
    sim.set_defaults(func=run_sim)
