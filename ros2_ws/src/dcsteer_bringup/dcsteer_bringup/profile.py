"""Launch profiles: which nodes a graph has, checked before anything starts.

A profile is YAML::

    description: the simulated truck with every controller
    on_node_exit: stop          # or "continue" (fault tests keep the rest running)
    ready_timeout_s: 30
    environment: {NAME: value}  # for every node
    processes:                  # optional: options of the processes that nodes share
      chain: {gc_freeze: true}  # see dcsteer_bringup.container.PROCESS_OPTIONS
    nodes:
      - name: plant             # node name, unique in its namespace
        package: dcsteer_plant
        executable: truck_sim
        namespace: /            # optional
        parameters:             # package://pkg/config/file.yaml, or a path relative to the profile
          - package://dcsteer_plant/config/fl60_truck.yaml
        remappings: {from_topic: to_topic}
        arguments: []           # before --ros-args
        environment: {}
        on_exit: stop           # overrides on_node_exit for this node
        stop_last: false        # true: stopped after the others have ended (a recorder drains)
        process: chain          # optional: nodes naming one process share it (one executor);
                                # without it a node is a process of its own

Every mistake is found by :func:`load_profile` and reported with the entry
it is in, so a bad profile never half-starts a graph.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

EXIT_POLICIES = ("stop", "continue")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_NAMESPACE = re.compile(r"^(/[A-Za-z_][A-Za-z0-9_]*)*/?$")
_PROFILE_KEYS = {"description", "on_node_exit", "ready_timeout_s", "environment", "nodes", "processes"}
_NODE_KEYS = {"name", "package", "executable", "namespace", "parameters", "remappings", "arguments",
              "environment", "on_exit", "stop_last", "process"}
#: Keys of a node entry that belong to an OS process, so a node that shares one cannot have them.
_PROCESS_ONLY_KEYS = ("arguments", "environment", "stop_last")


class ProfileError(ValueError):
    """A profile that cannot be started; the text names the entry and the fault."""


@dataclass(frozen=True)
class NodeSpec:
    """One node of a graph, resolved to an executable and parameter files."""

    name: str
    package: str
    executable: str
    executable_path: Path
    namespace: str = "/"
    parameter_files: tuple[Path, ...] = ()
    remappings: tuple[tuple[str, str], ...] = ()
    arguments: tuple[str, ...] = ()
    environment: Mapping[str, str] = field(default_factory=dict)
    on_exit: str = "stop"
    stop_last: bool = False
    process: str | None = None

    @property
    def full_name(self) -> str:
        """Fully qualified node name, e.g. /truck/plant."""
        return self.namespace.rstrip("/") + "/" + self.name

    def command(self) -> list[str]:
        """The command line that starts this node as a process of its own."""
        return [str(self.executable_path), *self.arguments, *self.ros_arguments()]

    def ros_arguments(self) -> list[str]:
        """``--ros-args`` with the node's name, namespace, parameter files and remappings."""
        cmd = ["--ros-args", "-r", f"__node:={self.name}"]
        if self.namespace != "/":
            cmd += ["-r", f"__ns:={self.namespace.rstrip('/')}"]
        for path in self.parameter_files:
            cmd += ["--params-file", str(path)]
        for source, target in self.remappings:
            cmd += ["-r", f"{source}:={target}"]
        return cmd


@dataclass(frozen=True)
class Profile:
    """A checked launch profile."""

    path: Path
    description: str
    nodes: tuple[NodeSpec, ...]
    ready_timeout_s: float = 30.0
    environment: Mapping[str, str] = field(default_factory=dict)
    processes: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def units(self) -> list[tuple[str, tuple[NodeSpec, ...], Mapping[str, Any]]]:
        """The OS processes of the graph in profile order: (name, nodes, options); a node without a
        ``process`` is a process of its own, named after it."""
        units: dict[str, list[NodeSpec]] = {}
        for node in self.nodes:
            units.setdefault(node.process or node.name, []).append(node)
        return [(name, tuple(specs), self.processes.get(name, {})) for name, specs in units.items()]

    def plan(self) -> list[str]:
        """What ``launch`` would start: each process, its options, and each node with its executable, its
        exit policy (``stop``: its end stops the graph; ``continue``: the rest keeps running) and its
        parameter files."""
        lines = []
        for name, specs, options in self.units():
            shown = ", ".join(f"{k}={v}" for k, v in sorted(options.items()))
            lines.append(f"process {name}" + (f" ({shown})" if shown else ""))
            for spec in specs:
                stop = ", stopped last" if spec.stop_last else ""
                lines.append(f"  {spec.full_name}: {spec.package}/{spec.executable}, on exit {spec.on_exit}{stop}, "
                             f"{len(spec.parameter_files)} parameter file(s)")
        return lines


def package_prefix(package: str) -> Path:
    """The install prefix of a ROS package (ament index); ProfileError if unknown."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        return Path(get_package_prefix(package))
    except PackageNotFoundError:
        raise ProfileError(f"package {package!r} is not installed in this workspace") from None


def resolve_path(reference: str, base: Path, prefix_of: Callable[[str], Path] = package_prefix) -> Path:
    """``package://pkg/rest`` to share/pkg/rest; other paths relative to ``base``."""
    if reference.startswith("package://"):
        package, _, rest = reference[len("package://"):].partition("/")
        return prefix_of(package) / "share" / package / rest
    path = Path(os.path.expandvars(reference)).expanduser()
    return path if path.is_absolute() else base / path


def _string_map(value: Any, where: str) -> dict[str, str]:
    if value is None:
        return {}
    if not isinstance(value, Mapping) or not all(isinstance(k, str) for k in value):
        raise ProfileError(f"{where} must map names to values")
    return {k: str(v) for k, v in value.items()}


def _environment(value: Any, where: str) -> dict[str, str]:
    """An ``environment`` map; the launcher's DDS variables are refused (they keep the graph off the network)."""
    from dcsteer_common.dds import DDS_VARIABLES

    environment = _string_map(value, where)
    taken = sorted(set(environment) & set(DDS_VARIABLES))
    if taken:
        raise ProfileError(f"{where} sets {', '.join(taken)}: the launcher sets them so that DDS stays on "
                           f"127.0.0.1; give `launch`, `sim` or `truck` --ros-interface ADDRESS instead")
    return environment


def _executable_path(where: str, package: str, executable: str, prefix_of: Callable[[str], Path]) -> Path:
    """The installed executable of ``package``; ProfileError names the entry and what the package has."""
    try:
        prefix = prefix_of(package)
    except ProfileError as exc:
        raise ProfileError(f"{where}: {exc}") from None
    path = prefix / "lib" / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        available = sorted(p.name for p in (prefix / "lib" / package).glob("*") if os.access(p, os.X_OK))
        raise ProfileError(
            f"{where}: package {package!r} has no executable {executable!r} "
            f"(it has: {', '.join(available) or 'none'})"
        )
    return path


def _parameter_files(where: str, parameters: Any, base: Path, prefix_of: Callable[[str], Path]) -> list[Path]:
    """The entry's parameter files, each found and valid YAML; ProfileError names the first that is not."""
    if not isinstance(parameters, list) or not all(isinstance(p, str) for p in parameters):
        raise ProfileError(f"{where}: 'parameters' must be a list of file references")
    files = []
    for reference in parameters:
        try:
            path = resolve_path(reference, base, prefix_of)
        except ProfileError as exc:
            raise ProfileError(f"{where}: parameter file {reference!r}: {exc}") from None
        if not path.is_file():
            raise ProfileError(f"{where}: parameter file {reference!r} not found (looked at {path})")
        try:
            yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise ProfileError(f"{where}: parameter file {path} is not valid YAML: {exc}") from None
        files.append(path)
    return files


def _process(where: str, entry: Mapping[str, Any]) -> str | None:
    """The process the entry's node shares, if any: one name, no process-only keys, a composable kind."""
    process = entry.get("process")
    if process is None:
        return None
    if not isinstance(process, str) or not _NAME.match(process):
        raise ProfileError(f"{where}: process {process!r} must be one name ([A-Za-z_][A-Za-z0-9_]*): "
                           "a node runs in one process")
    own = [k for k in _PROCESS_ONLY_KEYS if entry.get(k)]
    if own:
        raise ProfileError(f"{where}: {', '.join(own)} belong(s) to a process; a node in process "
                           f"{process!r} cannot have them")
    from dcsteer_bringup.container import CompositionError, node_class

    try:
        node_class(entry["package"], entry["executable"])
    except CompositionError as exc:
        raise ProfileError(f"{where}: {exc}") from None
    return process


def _node(entry: Any, index: int, base: Path, default_exit: str, prefix_of: Callable[[str], Path]) -> NodeSpec:
    where = f"nodes[{index}]"
    if not isinstance(entry, Mapping):
        raise ProfileError(f"{where} must be a mapping with name, package and executable")
    if isinstance(entry.get("name"), str):
        where = f"nodes[{index}] ({entry['name']})"
    unknown = sorted(set(entry) - _NODE_KEYS)
    if unknown:
        raise ProfileError(f"{where}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(_NODE_KEYS))}")
    for key in ("name", "package", "executable"):
        if not isinstance(entry.get(key), str) or not entry[key]:
            raise ProfileError(f"{where}: '{key}' is required and must be a string")
    name, package, executable = entry["name"], entry["package"], entry["executable"]
    if not _NAME.match(name):
        raise ProfileError(f"{where}: name {name!r} is not a valid ROS node name ([A-Za-z_][A-Za-z0-9_]*)")
    namespace = entry.get("namespace", "/")
    if not isinstance(namespace, str) or not namespace.startswith("/") or not _NAMESPACE.match(namespace):
        raise ProfileError(f"{where}: namespace {namespace!r} must be absolute, like /truck")
    executable_path = _executable_path(where, package, executable, prefix_of)
    parameter_files = _parameter_files(where, entry.get("parameters") or [], base, prefix_of)
    remappings = _string_map(entry.get("remappings"), f"{where}: 'remappings'")
    arguments = entry.get("arguments") or []
    if not isinstance(arguments, list):
        raise ProfileError(f"{where}: 'arguments' must be a list")
    on_exit = entry.get("on_exit", default_exit)
    if on_exit not in EXIT_POLICIES:
        raise ProfileError(f"{where}: on_exit {on_exit!r} must be one of {', '.join(EXIT_POLICIES)}")
    stop_last = entry.get("stop_last", False)
    if not isinstance(stop_last, bool):
        raise ProfileError(f"{where}: stop_last {stop_last!r} must be true or false")
    return NodeSpec(
        process=_process(where, entry),
        stop_last=stop_last,
        name=name,
        package=package,
        executable=executable,
        executable_path=executable_path,
        namespace=namespace,
        parameter_files=tuple(parameter_files),
        remappings=tuple(remappings.items()),
        arguments=tuple(str(a) for a in arguments),
        environment=_environment(entry.get("environment"), f"{where}: 'environment'"),
        on_exit=on_exit,
    )


def parse_profile(document: Any, path: Path, prefix_of: Callable[[str], Path] = package_prefix) -> Profile:
    """Check a loaded profile document; ProfileError names the first fault."""
    if not isinstance(document, Mapping):
        raise ProfileError(f"{path}: a profile is a mapping with a 'nodes' list")
    unknown = sorted(set(document) - _PROFILE_KEYS)
    if unknown:
        raise ProfileError(f"{path}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(_PROFILE_KEYS))}")
    default_exit = document.get("on_node_exit", "stop")
    if default_exit not in EXIT_POLICIES:
        raise ProfileError(f"{path}: on_node_exit {default_exit!r} must be one of {', '.join(EXIT_POLICIES)}")
    timeout = document.get("ready_timeout_s", 30.0)
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not 0.5 <= timeout <= 600:
        raise ProfileError(f"{path}: ready_timeout_s {timeout!r} must be a number of seconds in [0.5, 600]")
    entries = document.get("nodes")
    if not isinstance(entries, list) or not entries:
        raise ProfileError(f"{path}: 'nodes' must be a non-empty list")
    nodes = [_node(e, i, path.parent, default_exit, prefix_of) for i, e in enumerate(entries)]
    seen: dict[str, int] = {}
    for index, node in enumerate(nodes):
        if node.full_name in seen:
            raise ProfileError(
                f"{path}: nodes[{index}] and nodes[{seen[node.full_name]}] are both named {node.full_name!r}"
            )
        seen[node.full_name] = index
    processes = _processes(document.get("processes"), path, nodes)
    return Profile(
        processes=processes,
        path=path,
        description=str(document.get("description", "")),
        nodes=tuple(nodes),
        ready_timeout_s=float(timeout),
        environment=_environment(document.get("environment"), f"{path}: 'environment'"),
    )


def _processes(section: Any, path: Path, nodes: list[NodeSpec]) -> dict[str, dict[str, Any]]:
    """The ``processes`` section: options of processes that nodes name, each checked."""
    from dcsteer_bringup.container import CompositionError, check_options

    if section is None:
        return {}
    if not isinstance(section, Mapping):
        raise ProfileError(f"{path}: 'processes' must map process names to their options")
    named = {n.process for n in nodes if n.process}
    checked = {}
    for name, options in section.items():
        if name not in named:
            raise ProfileError(f"{path}: processes: {name!r} is the process of no node "
                               f"(nodes name: {', '.join(sorted(named)) or 'none'})")
        try:
            checked[name] = check_options(options, f"{path}: processes: {name}")
        except CompositionError as exc:
            raise ProfileError(str(exc)) from None
    return checked


def installed_profiles() -> dict[str, Path]:
    """Profiles installed by the workspace's packages (share/<pkg>/profiles/*.yaml), by name."""
    from ament_index_python.packages import get_packages_with_prefixes

    found: dict[str, Path] = {}
    for package, prefix in sorted(get_packages_with_prefixes().items()):
        if package.startswith("dcsteer_"):
            for path in sorted((Path(prefix) / "share" / package / "profiles").glob("*.yaml")):
                found.setdefault(path.stem, path)
    return found


def load_profile(reference: str) -> Profile:
    """Load and check a profile given as a path or as the name of an installed one."""
    path = Path(reference)
    if not path.is_file():
        profiles = installed_profiles()
        if reference not in profiles:
            raise ProfileError(
                f"profile {reference!r} is neither a file nor an installed profile "
                f"(installed: {', '.join(sorted(profiles)) or 'none'})"
            )
        path = profiles[reference]
    try:
        document = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ProfileError(f"{path}: not valid YAML: {exc}") from None
    return parse_profile(document, path.resolve())
