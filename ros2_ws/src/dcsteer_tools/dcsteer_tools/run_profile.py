"""Profiles written for one run (sim, replay): the nodes plus a file of run parameters."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from dcsteer_tools.launcher import launch
from dcsteer_tools.profile import ProfileError, load_profile


def write_run_profile(run_dir: Path, nodes: list[dict[str, Any]], run_parameters: dict[str, dict[str, Any]],
                      description: str, on_node_exit: str = "stop") -> Path:
    """Write ``run_dir/run_parameters.yaml`` and ``run_dir/profile.yaml``; return the profile's path.

    ``run_parameters`` maps node names to parameters that this run sets
    (bag paths, scenario, seed); each node's parameter list gets the file
    last, so it overrides the installed defaults.
    """
    run_dir.mkdir(parents=True, exist_ok=True)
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
    profile.write_text(yaml.safe_dump(
        {"description": description, "on_node_exit": on_node_exit, "nodes": entries}, sort_keys=False
    ))
    return profile


def launch_run(profile_path: Path, duration_s: float | None = None) -> int:
    """Check and launch a run profile; exit code as ``scripts/dcsteer launch``."""
    try:
        profile = load_profile(str(profile_path))
    except ProfileError as exc:
        print(f"dcsteer: refused: {exc}")
        return 2
    return launch(profile, duration_s=duration_s)
