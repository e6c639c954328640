"""Where the installed parameter files and other shared data of a package are."""

from __future__ import annotations

from pathlib import Path


def share_path(package: str, relative: str = "") -> Path:
    """``share/<package>/<relative>`` of the installed workspace (ament index)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        return Path(get_package_share_directory(package)) / relative
    except PackageNotFoundError:
        raise FileNotFoundError(f"package {package!r} is not installed (is the workspace built and sourced?)") from None


def code_version() -> str:
    """The code's version: ``git describe --always --dirty`` of the checkout it runs from; "" outside one."""
    import subprocess

    try:
        return subprocess.run(["git", "describe", "--always", "--dirty"], capture_output=True, text=True,
                              check=False, cwd=Path(__file__).resolve().parent, timeout=10).stdout.strip()
    except (OSError, subprocess.TimeoutExpired):
        return ""
