"""``scripts/dcsteer``: the subcommands users type."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dcsteer_bringup.profile import ProfileError, installed_profiles, load_profile


def _launch(args: argparse.Namespace) -> int:
    from dcsteer_bringup.launcher import launch

    try:
        profile = load_profile(args.profile)
    except ProfileError as exc:
        print(f"dcsteer launch: refused: {exc}", file=sys.stderr)
        return 2
    if args.check:
        print(f"dcsteer launch: {profile.path}: {len(profile.nodes)} node(s), all found")
        print("\n".join(profile.plan()))
        return 0
    return launch(profile, domain_id=args.domain_id, duration_s=args.duration, ros_interface=args.ros_interface)


def _replay(args: argparse.Namespace) -> int:
    import time

    from dcsteer_bringup.run_profile import launch_run, repair_if_unclosed_and_say, write_run_profile

    bag = Path(args.bag).resolve()
    if not bag.exists():
        print(f"dcsteer replay: bag {bag} does not exist", file=sys.stderr)
        return 2
    repair_if_unclosed_and_say(bag, "replay")
    if args.through:
        from dcsteer_bringup.replay_through import replay_through

        try:
            return replay_through(bag, args.through, args.set, Path(args.out) if args.out else None)
        except ValueError as exc:
            print(f"dcsteer replay: refused: {exc}", file=sys.stderr)
            return 2
    run_dir = Path(args.out or bag.parent / f"replay-{time.strftime('%Y%m%d-%H%M%S')}").resolve()
    overrides: dict[str, object] = {
        "bag_path": str(bag), "rate": args.rate, "loop": args.loop, "start_offset_s": args.start,
        "publish_clock": not args.no_clock, "await_readers": ",".join(args.await_reader),
    }
    if args.topics:
        overrides["include_regex"] = args.topics
    profile = write_run_profile(
        run_dir,
        [{"name": "player", "package": "dcsteer_bag", "executable": "player",
          "parameters": ["package://dcsteer_bag/config/player.yaml"]}],
        {"player": overrides},
        f"replay of {bag}",
    )
    return launch_run(profile)


def _replay_can(args: argparse.Namespace) -> int:
    from dcsteer_bag.can_replay import main as replay_can
    from dcsteer_bag.can_replay import output_dir
    from dcsteer_bag.player import PlayerParams
    from dcsteer_common.spec import field_specs

    rate = dict(field_specs(PlayerParams))["rate"]
    if args.rate is not None and not (rate.low or 0.0) <= args.rate <= (rate.high or float("inf")):
        print(f"dcsteer replay-can: refused --rate {args.rate:g}: allowed {rate.describe_range()}", file=sys.stderr)
        return 2
    code = replay_can(args)
    if code != 0 or args.rate is None:
        return code
    # Then the decoded topics on the graph at the log's timing times --rate, as `replay BAG --rate R` plays them.
    bag = output_dir(Path(args.log).resolve(), args.out) / "bag"
    return _replay(argparse.Namespace(bag=str(bag), through=None, set=[], out=str(bag.parent / "play"),
                                      rate=args.rate, loop=False, start=0.0, no_clock=False, topics=None,
                                      await_reader=args.await_reader))


def _report(args: argparse.Namespace) -> int:
    from dcsteer_bag.report import write_report
    from dcsteer_bringup.run_profile import repair_if_unclosed_and_say

    bag = Path(args.bag).resolve()
    if not (bag / "metadata.yaml").exists() and not bag.is_file():
        print(f"dcsteer report: {bag} is not a bag (no metadata.yaml)", file=sys.stderr)
        return 2
    repair_if_unclosed_and_say(bag, "report")
    out = Path(args.out).resolve() if args.out else bag.parent / "report"
    print(write_report(bag, out))
    print(f"dcsteer report: {out}")
    return 0


def _bag(args: argparse.Namespace) -> int:
    from dcsteer_bag.bag import BagError, repair, summarize

    bag = Path(args.bag).resolve()
    try:
        if args.action == "repair":
            print(f"dcsteer bag repair: {repair(bag).describe(bag)}")
            return 0
        closed, topics, first_ns, last_ns = summarize(bag)
    except (BagError, OSError) as exc:
        print(f"dcsteer bag {args.action}: {exc}", file=sys.stderr)
        return 2
    state = "closed" if closed else "not closed (read up to its last whole chunk; `scripts/dcsteer bag repair`)"
    print(f"bag:       {bag}\nstate:     {state}\nmessages:  {sum(t.messages for t in topics)}\n"
          f"duration:  {(last_ns - first_ns) * 1e-9:.3f} s ({first_ns * 1e-9:.3f} to {last_ns * 1e-9:.3f})")
    width = max((len(t.topic) for t in topics), default=5)
    for topic in topics:
        print(f"  {topic.topic:{width}s} {topic.messages:9d}  {topic.msg_type}")
    return 0


def _docs_tables(args: argparse.Namespace) -> int:
    from dcsteer_bench.bench_tables import stale_pages

    stale = stale_pages(Path(args.docs), write=not args.check)
    for page in stale:
        print(f"dcsteer docs-tables: {args.docs}/{page} {'differs from' if args.check else 'rewritten from'} "
              "its benchmarks' JSON")
    return 1 if stale and args.check else 0


def _bench(args: argparse.Namespace) -> int:
    rest = [*(["--json", args.json] if args.json else []), *args.rest]
    if args.what == "plant":
        from dcsteer_bench.bench_plant import main as bench_plant

        return bench_plant(rest)
    if args.what == "tracking":
        from dcsteer_bench.bench_tracking import main as bench_tracking

        return bench_tracking(rest)
    if args.what == "failsafe":
        from dcsteer_bench.bench_failsafe import main as bench_failsafe

        return bench_failsafe(rest)
    if args.what == "can":
        from dcsteer_bringup.bench_can import main as bench_can

        return bench_can(rest)
    if args.what == "realtime":
        from dcsteer_bringup.bench_realtime import main as bench_realtime

        return bench_realtime(rest)
    if args.what == "sweep":
        from dcsteer_bench.bench_sweep import main as bench_sweep

        return bench_sweep(rest)
    from dcsteer_bringup.bench_graph import main as bench_graph

    return bench_graph([args.what, *rest])


def _scenarios(_args: argparse.Namespace) -> int:
    from dcsteer_bringup.sim import fault_kinds
    from dcsteer_plant.scenario_presets import scenario_presets

    print("scenarios (--scenario):")
    for name, preset in scenario_presets().items():
        print(f"  {name:20s} {preset['description']} ({preset['speed_m_s']:g} m/s, {preset['duration_s']:g} s)")
    print("faults (--fault KIND[:TARGET[:MAGNITUDE]]@SECONDS):")
    for kind, meaning in fault_kinds():
        print(f"  {kind:28s} {meaning}")
    from dcsteer_plant.faults import SENSOR_UNITS

    print("sensor targets (TARGET of the sensor faults) and the unit of their readings and magnitudes:")
    for target, unit in SENSOR_UNITS.items():
        print(f"  {target:28s} {unit}")
    return 0


def _profiles(_args: argparse.Namespace) -> int:
    for name, path in installed_profiles().items():
        print(f"{name:24s} {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(
        prog="scripts/dcsteer",
        description="dcsteer: the DC steer-by-wire graph. The first call sets up .venv and builds ros2_ws.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    from dcsteer_bringup.run_profile import add_ros_interface_option

    launch = sub.add_parser("launch", help="start the nodes of a launch profile (a process each, or sharing the "
                                           "process they name)")
    launch.add_argument("profile", help="a profile YAML file, or the name of an installed profile")
    launch.add_argument("--domain-id", type=int, choices=range(0, 233), metavar="0..232",
                        help="ROS_DOMAIN_ID for the graph (default: a free one, reserved for this run)")
    launch.add_argument("--duration", type=float, metavar="SECONDS", help="stop the graph after this long")
    launch.add_argument("--check", action="store_true", help="check the profile and exit without starting it")
    add_ros_interface_option(launch)
    launch.set_defaults(func=_launch)

    replay = sub.add_parser("replay", help="publish a bag's messages with their original timing (and /clock)")
    replay.add_argument("bag", help="bag directory (or .mcap file)")
    replay.add_argument("--rate", type=float, default=1.0, help="speed factor (default 1)")
    replay.add_argument("--await-reader", action="append", default=[], metavar="TOPIC",
                        help="play once TOPIC has a reader (repeatable; a viewer, a node under test)")
    replay.add_argument("--topics", metavar="REGEX", help="only topics matching this regular expression")
    replay.add_argument("--loop", action="store_true", help="start again at the end")
    replay.add_argument("--start", type=float, default=0.0, metavar="SECONDS", help="skip the bag's first seconds")
    replay.add_argument("--no-clock", action="store_true", help="do not publish /clock")
    replay.add_argument("--out", help="directory for the run's files (default: next to the bag)")
    replay.add_argument("--through", nargs="+", metavar="NODE",
                        help="feed the recorded inputs in lockstep through fresh control nodes "
                             "(handwheel_feedback, steering_controller, swash_plate_controller) and compare")
    replay.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                        help="with --through: change a parameter of a replayed node")
    replay.set_defaults(func=_replay)

    replay_can = sub.add_parser("replay-can", help="decode a CAN log (.log, .asc, .blf) as the CAN bridge hears "
                                                   "it into a bag and its report")
    replay_can.add_argument("log", help="the CAN log: candump .log, Vector .asc or .blf")
    replay_can.add_argument("--out", help="directory for the bag and the report (default: next to the log, "
                                          "its name plus -replay)")
    replay_can.add_argument("--dbc", default="", help="the frame database (default: the bridge's dcsteer.dbc)")
    replay_can.add_argument("--accepted-sources", default="", metavar="FRAME:ADDR,...;...",
                            help="J1939 source addresses accepted, as the bridge's can.accepted_sources")
    replay_can.add_argument("--rate", type=float, metavar="R", help="then publish the decoded topics (and /clock) "
                                                                     "at R times the log's timing, as replay does")
    replay_can.add_argument("--await-reader", action="append", default=[], metavar="TOPIC",
                            help="with --rate: play once TOPIC has a reader (repeatable)")
    replay_can.set_defaults(func=_replay_can)

    from dcsteer_bench.sweep import add_parser as add_sweep_parser
    from dcsteer_bringup.sim import add_parser as add_sim_parser
    from dcsteer_bringup.truck_command import add_parser as add_truck_parser

    add_sim_parser(sub)
    add_truck_parser(sub)
    add_sweep_parser(sub)

    report = sub.add_parser("report", help="plots, metrics.json and an HTML page next to a bag")
    report.add_argument("bag", help="bag directory")
    report.add_argument("--out", help="report directory (default: <bag>/../report)")
    report.set_defaults(func=_report)

    bag = sub.add_parser("bag", help="a bag's topics and counts (info), or make an unclosed bag whole (repair)")
    bag.add_argument("action", choices=("info", "repair"))
    bag.add_argument("bag", help="bag directory (or .mcap file)")
    bag.set_defaults(func=_bag)

    bench = sub.add_parser(
        "bench", help="benchmarks: plant, tracking, failsafe, graph, realtime, record, can, sweep (print a table, "
                      "write JSON)")
    bench.add_argument("what", choices=("plant", "tracking", "failsafe", "graph", "realtime", "record", "can",
                                        "sweep"))
    bench.add_argument("--json", metavar="FILE", help="write the results as JSON")
    bench.add_argument("rest", nargs=argparse.REMAINDER, help="options of the benchmark (see its --help)")
    bench.set_defaults(func=_bench)

    tables = sub.add_parser("docs-tables", help="fill the benchmark tables of docs/ from docs/benchmarks/*.json")
    tables.add_argument("--docs", default="docs", help="the docs directory (default: docs)")
    tables.add_argument("--check", action="store_true", help="change nothing; exit 1 if a page differs")
    tables.set_defaults(func=_docs_tables)

    scenario_list = sub.add_parser("scenarios", help="list the scenarios and faults of `sim`")
    scenario_list.set_defaults(func=_scenarios)

    profiles = sub.add_parser("profiles", help="list the installed launch profiles")
    profiles.set_defaults(func=_profiles)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of scripts/dcsteer."""
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
