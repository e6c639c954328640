"""How a benchmark of the graph reports: its (figure, value, target) table, the machine line, the JSON."""

from __future__ import annotations

import json
import os
import platform
from collections.abc import Iterable
from pathlib import Path
from typing import Any


def machine() -> dict[str, Any]:
    """What the figures were measured on, and at which commit."""
    from dcsteer_bench.bench_tracking import machine as host

    return {"machine": platform.machine(), "cpus": os.cpu_count(), "python": platform.python_version(),
            "system": platform.platform(), "commit": host()["commit"]}


def emit_figures(rows: Iterable[tuple[str, str, str]], results: dict[str, Any], json_path: Path | None) -> int:
    """Print the (figure, value, target) table and the machine line of ``results`` (:func:`machine`), write
    ``results`` to ``json_path`` if given; the exit code, 0."""
    print(f"{'figure':58s} {'value':>10s} {'target':>9s}")
    for name, value, target in rows:
        print(f"{name:58s} {value:>10s} {target:>9s}")
    print(f"machine: {results['cpus']} cpus, {results['system']}, python {results['python']}, "
          f"commit {results['commit']}")
    if json_path:
        json_path.write_text(json.dumps(results, indent=2))
    return 0
