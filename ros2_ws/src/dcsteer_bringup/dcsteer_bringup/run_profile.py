"""Profiles written for one run (sim, replay): the nodes plus a file of run parameters."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import yaml

from dcsteer_bag.report_page import VERSION_FILE
from dcsteer_bringup.launcher import launch
from dcsteer_bringup.profile import ProfileError, load_profile
from dcsteer_common.config import code_version
from dcsteer_common.dds import LOOPBACK, check_interface


def apply_settings(run_parameters: dict[str, dict[str, Any]], settings: list[str], nodes: list[str]) -> None:
    """Set each ``NODE.PARAM=VALUE`` of ``settings`` (``--set``) in ``run_parameters``, the value read as
    YAML, a dotted PARAM nested as the parameter files nest it (so it overrides what the run sets there).
    ValueError names a malformed item or a node not among ``nodes``; the node itself refuses a parameter
    it does not have, naming it."""
    for item in settings:
        target, _, value = item.partition("=")
        node, _, name = target.partition(".")
        if node not in nodes or not name or not value:
            raise ValueError(f"--set {item!r}: write NODE.PARAMETER=VALUE with NODE one of {', '.join(nodes)}")
        *groups, leaf = name.split(".")
        where = run_parameters.setdefault(node, {})
        for group in groups:
            where = where.setdefault(group, {})
            if not isinstance(where, dict):
                raise ValueError(f"--set {item!r}: {group} is a parameter of {node}, not a group of them")
        where[leaf] = yaml.safe_load(value)


def write_run_profile(run_dir: Path, nodes: list[dict[str, Any]], run_parameters: dict[str, dict[str, Any]],
                      description: str, *, on_node_exit: str = "stop",
                      processes: dict[str, dict[str, Any]] | None = None) -> Path:
    """Write ``run_dir/run_parameters.yaml``, ``run_dir/profile.yaml`` and the code's version (``version.txt``,
    which the report shows); return the profile's path.

    ``run_parameters`` maps node names to parameters that this run sets
    (bag paths, scenario, seed); each node's parameter list gets the file
    last, so it overrides the installed defaults. ``processes`` is the profile's ``processes:`` section.
    """
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / VERSION_FILE).write_text((code_version() or "unknown") + "\n")
    parameters_file = run_dir / "run_parameters.yaml"
    parameters_file.write_text(yaml.safe_dump(
        {name: {"ros__parameters": values} for name, values in run_parameters.items()}, sort_keys=False
    ))
    entries = []
    for node in nodes:
        entry = dict(node)
        if node["name"] in run_parameters:
            entry["parameters"] = [*node.get("parameters", []), str(parameters_file)]
        entries.append(entry)
    profile = run_dir / "profile.yaml"
    document: dict[str, Any] = {"description": description, "on_node_exit": on_node_exit, "nodes": entries}
    if processes:
        document["processes"] = processes
    profile.write_text(yaml.safe_dump(document, sort_keys=False))
    return profile


def run_directory(out: str | None, name: str, command: str) -> Path | None:
    """The run's directory (``out``, else runs/<time>-<name>); None, and said, if it holds a bag already."""
    run_dir = Path(out or Path.cwd() / "runs" / f"{time.strftime('%Y%m%d-%H%M%S')}-{name}").resolve()
    if (run_dir / "bag").exists():
        print(f"dcsteer {command}: {run_dir / 'bag'} exists already; give another --out")
        return None
    return run_dir


def add_ros_interface_option(parser: argparse.ArgumentParser) -> None:
    """``--ros-interface ADDRESS`` (``launch``, ``sim`` and ``truck``)."""
    def interface(address: str) -> str:
        try:
            return check_interface(address)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parser.add_argument("--ros-interface", default=LOOPBACK, type=interface, metavar="ADDRESS",
                        help="an address of this machine whose interface the graph's DDS may use besides "
                             "127.0.0.1 (a graph over hosts, a viewer elsewhere); unauthenticated and "
                             "unencrypted, so the default is 127.0.0.1 alone")


def launch_and_report(profile_path: Path, command: str, duration_s: float | None = None,
                      ros_interface: str = LOOPBACK) -> tuple[int, Path | None]:
    """Launch a run profile, then write the report next to its bag and print the summary.

    Returns the launch's exit code and the bag (None, and said, if the run wrote none).
    """
    code = launch_run(profile_path, duration_s, ros_interface)
    run_dir = profile_path.parent
    bag = run_dir / "bag"
    if not (bag / "metadata.yaml").exists():
        print(f"dcsteer {command}: no bag was written (exit code {code})")
        return code or 1, None
    from dcsteer_bag.report import write_report

    repair_if_unclosed_and_say(bag, command)

    print(write_report(bag, run_dir / "report"))
    return code, bag


def launch_run(profile_path: Path, duration_s: float | None = None, ros_interface: str = LOOPBACK) -> int:
    """Check and launch a run profile; exit code as ``scripts/dcsteer launch``."""
    try:
        profile = load_profile(str(profile_path))
    except ProfileError as exc:
        print(f"dcsteer: refused: {exc}")
        return 2
    return launch(profile, duration_s=duration_s, figures_path=profile_path.parent / "processes.json",
                  ros_interface=ros_interface)


def repair_if_unclosed_and_say(bag: Path, command: str) -> None:
    """Before a command reads a bag: repair it if its recorder did not close it, and say so in one line."""
    from dcsteer_bag.bag import repair_if_unclosed

    said = repair_if_unclosed(bag)
    if said:
        print(f"dcsteer {command}: {said}", flush=True)
