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
