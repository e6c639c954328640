"""``scripts/dcsteer``: the subcommands users type."""

from __future__ import annotations

import argparse
import sys

from dcsteer_tools.profile import ProfileError, installed_profiles, load_profile


def _launch(args: argparse.Namespace) -> int:
    from dcsteer_tools.launcher import launch

    try:
        profile = load_profile(args.profile)
    except ProfileError as exc:
        print(f"dcsteer launch: refused: {exc}", file=sys.stderr)
        return 2
    if args.check:
        print(f"dcsteer launch: {profile.path}: {len(profile.nodes)} node(s), all found")
        return 0
    return launch(profile, domain_id=args.domain_id, duration_s=args.duration)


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

    launch = sub.add_parser("launch", help="start the nodes of a launch profile as separate processes")
    launch.add_argument("profile", help="a profile YAML file, or the name of an installed profile")
    launch.add_argument("--domain-id", type=int, choices=range(0, 233), metavar="0..232",
                        help="ROS_DOMAIN_ID for the graph (default: a free one, reserved for this run)")
    launch.add_argument("--duration", type=float, metavar="SECONDS", help="stop the graph after this long")
    launch.add_argument("--check", action="store_true", help="check the profile and exit without starting it")
    launch.set_defaults(func=_launch)

    profiles = sub.add_parser("profiles", help="list the installed launch profiles")
    profiles.set_defaults(func=_profiles)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of scripts/dcsteer."""
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
