"""Each promise of the README names tests that exist, in the file it names."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_every_promise_names_existing_tests() -> None:
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## What it promises", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("| ") and "`test_" in line]
    assert len(rows) >= 10
    for row in rows:
        named_file = None
        for token in re.findall(r"`([^`]+)`", row.split(" | ")[-1]):
            if token.endswith(".py"):
                named_file = next(ROOT.joinpath("tests").rglob(Path(token).name))
            elif token.startswith("test_"):
                assert named_file is not None, row
                assert f"def {token}(" in named_file.read_text(), (token, named_file)
