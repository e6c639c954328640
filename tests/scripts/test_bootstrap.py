"""The set-up names a missing prerequisite and the Debian package that provides it."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _path_without(tmp_path: Path, missing: str) -> str:
    """A PATH with every tool of the machine's PATH but ``missing``."""
    tools = tmp_path / "bin"
    tools.mkdir()
    for folder in os.environ["PATH"].split(os.pathsep):
        if not Path(folder).is_dir():
            continue
        for tool in Path(folder).iterdir():
            if tool.name != missing and not (tools / tool.name).exists() and os.access(tool, os.X_OK):
                (tools / tool.name).symlink_to(tool)
    return str(tools)


@pytest.mark.parametrize(("tool", "package"), [("cmake", "cmake"), ("g++", "g++"), ("make", "make"), ("gcc", "gcc")])
def test_missing_build_tool_is_named_with_its_package(tmp_path: Path, tool: str, package: str) -> None:
    python = shutil.which("python3.11")
    assert python is not None
    env = {"PATH": _path_without(tmp_path, tool), "HOME": os.environ.get("HOME", "/root"),
           "DCSTEER_PYTHON": python}
    result = subprocess.run(["bash", "-c", f"source {REPO}/scripts/lib/bootstrap.sh"], env=env,
                            capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 3
    assert f"{tool} not found (Debian 12 package: {package})" in result.stderr


def test_wrong_python_is_refused(tmp_path: Path) -> None:
    fake = tmp_path / "python3.11"
    fake.write_text("#!/bin/sh\nexit 1\n")
    fake.chmod(0o755)
    env = {**os.environ, "DCSTEER_PYTHON": str(fake)}
    result = subprocess.run(["bash", "-c", f"source {REPO}/scripts/lib/bootstrap.sh"], env=env,
                            capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 3
    assert "is not CPython 3.11" in result.stderr


def test_the_install_of_a_package_gone_from_src_is_removed() -> None:
    ghost = REPO / "ros2_ws/install/dcsteer_gone"
    (ghost / "share/dcsteer_gone").mkdir(parents=True)
    try:
        result = subprocess.run(["bash", "-c", f"source {REPO}/scripts/lib/bootstrap.sh"], capture_output=True,
                                text=True, timeout=600, check=False, env=dict(os.environ))
        assert result.returncode == 0, result.stderr[-2000:]
        assert "removing the install of dcsteer_gone, a package no longer in ros2_ws/src" in result.stderr
        assert not ghost.exists()
        assert (REPO / "ros2_ws/install/dcsteer_common/share/dcsteer_common").is_dir()  # the others stay
    finally:
        shutil.rmtree(ghost, ignore_errors=True)
