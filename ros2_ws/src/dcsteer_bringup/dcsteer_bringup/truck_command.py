"""``scripts/dcsteer truck``: the graph on the truck, the CAN bridge where the simulated plant was.

The same nodes, parameter files and recorder as ``scripts/dcsteer sim``,
in real time, with the plant node replaced by the CAN bridge on the truck's
bus (SocketCAN ``can0`` by default). It records until Ctrl-C or
``--duration`` and writes the report next to the bag; without a simulated
truck there is no ground truth, so the report gives the measured figures.
"""

from __future__ import annotations

import argparse
from typing import Any

from dcsteer_bag.bag import message_counts
from dcsteer_bringup.run_profile import add_ros_interface_option, launch_and_report, run_directory, write_run_profile
from dcsteer_bringup.sim import (
    ACTUATORS,
    CONTROLLERS,
    LAYOUTS,
    add_process_option,
    apply_layout,
    can_bridge_node,
    process_options,
    recorder_and_controllers,
)

#: python-can interfaces the bridge takes here: the truck's SocketCAN, or a bus served on 127.0.0.1.
INTERFACES = ("socketcan", "remote")


def run_truck(args: argparse.Namespace) -> int:
    """Start the graph on the truck's bus; record it; report on it."""
    if args.duration is not None and not 0.001 <= args.duration <= 36000.0:
        print(f"dcsteer truck: refused --duration {args.duration:g}: allowed 0.001..36000")
        return 2
    try:
        processes = process_options(args.layout, args.process_option, realtime=True)
    except ValueError as exc:
        print(f"dcsteer truck: refused {exc}")
        return 2
    run_dir = run_directory(args.out, "truck", "truck")
    if run_dir is None:
        return 2
    recorder, *controllers = recorder_and_controllers("realtime", args.actuator)
    nodes = apply_layout([recorder, can_bridge_node("realtime", args.actuator), *controllers], args.layout,
                         "can_bridge", realtime=True)
    overrides: dict[str, Any] = {
        "recorder": {"bag_path": str(run_dir / "bag")},
        "steering_controller": {"controller": args.controller},
        "can_bridge": {"can": {"interface": args.interface, "channel": args.channel}},
    }
    profile = write_run_profile(run_dir, nodes, overrides,
                                f"dcsteer truck ({args.controller}, {args.actuator}, {args.interface} {args.channel})",
                                processes=processes)
    print(f"dcsteer truck: {args.controller}, {args.actuator}, CAN {args.interface} {args.channel}; "
          f"run in {run_dir}; Ctrl-C ends it", flush=True)
    code, bag = launch_and_report(profile, "truck", args.duration, args.ros_interface)
    if bag is None:
        return code
    print(f"dcsteer truck: bag {bag}\ndcsteer truck: report {run_dir / 'report'}")
    counts = message_counts(bag)
    silent = [t for t in BUS_TOPICS if counts.get(t, 0) == 0]
    if silent:
        # The bridge may still have been waiting for the bus when the run ended: say so, whatever the exit.
        print(f"dcsteer truck: nothing came from the bus on {', '.join(silent)} ({args.interface} {args.channel})")
        return code or 1
    return code


#: Topics the bridge publishes from the truck's frames: a run without any of them recorded nothing of the truck.
BUS_TOPICS = ("/actuator/state", "/pump/state", "/vehicle/state")



def add_parser(sub: Any) -> None:
    """The ``truck`` subcommand's options."""
    truck = sub.add_parser("truck", help="the graph on the truck: the CAN bridge in place of the simulated plant")
    truck.add_argument("--interface", default="socketcan", choices=INTERFACES, help="python-can interface")
    truck.add_argument("--channel", default="can0", help="the bus: can0, or ws://127.0.0.1:PORT/ for remote")
    truck.add_argument("--controller", default="arc2", choices=CONTROLLERS)
    truck.add_argument("--actuator", default="single_rack", choices=ACTUATORS)
    truck.add_argument("--layout", default="composed", choices=list(LAYOUTS),
                       help="which nodes share a process: " + "; ".join(f"{k}: {v}" for k, v in LAYOUTS.items()))
    add_process_option(truck)
    add_ros_interface_option(truck)
    truck.add_argument("--duration", type=float, metavar="SECONDS", help="end after this long (default: Ctrl-C)")
    truck.add_argument("--out", help="run directory (default: runs/<time>-truck)")
    truck.set_defaults(func=run_truck)
