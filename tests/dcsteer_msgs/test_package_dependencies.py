"""Every package's package.xml names what its modules import: a ROS package or rosdep key as a dependency,
a PyPI-only package in its comment (requirements/lock.txt installs those)."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "ros2_ws/src"
PYTHON_PACKAGES = ("dcsteer_common", "dcsteer_control", "dcsteer_failsafe", "dcsteer_plant", "dcsteer_bag",
                   "dcsteer_bench", "dcsteer_bringup")
#: An imported module's name in package.xml: its rosdep key, or its PyPI name where rosdep has none.
DECLARED_AS = {
    "numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml", "can": "python3-can",
    "matplotlib": "python3-matplotlib", "pyarrow": "python3-pyarrow", "cantools": "cantools",
    "can_remote": "python-can-remote", "e2e": "autosar-e2e", "mcap": "mcap", "mcap_ros2": "mcap-ros2-support",
    "rosbags": "rosbags", "dask": "dask",
}


def _imported(package: str) -> set[str]:
    names: set[str] = set()
    for module in (SRC / package / package).glob("*.py"):
        for node in ast.walk(ast.parse(module.read_text())):
            if isinstance(node, ast.Import):
                names.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n != package}


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_package_xml_names_every_import(package: str) -> None:
    manifest = (SRC / package / "package.xml").read_text()
    missing = sorted(name for name in _imported(package)
                     if f"<exec_depend>{DECLARED_AS.get(name, name)}</exec_depend>" not in manifest
                     and not (name in DECLARED_AS and DECLARED_AS[name] in manifest.split("PyPI only", 1)[-1]))
    assert not missing, f"{package}/package.xml does not name {', '.join(missing)}"
