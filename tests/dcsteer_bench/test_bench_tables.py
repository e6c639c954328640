"""The benchmark tables of docs/ are what docs/benchmarks/*.json say (dcsteer_bench.bench_tables)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from dcsteer_bench.bench_tables import PAGES, TABLES, render_page, stale_pages

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_every_generated_table_of_docs_is_its_json() -> None:
    assert stale_pages(DOCS, write=False) == [], "run `scripts/dcsteer docs-tables` after a benchmark"
    used = {name for page in PAGES for name in TABLES if f"<!-- generated: {name} -->" in (DOCS / page).read_text()}
    assert used == set(TABLES)


def test_a_figure_changed_in_the_json_makes_its_page_stale_until_rewritten(tmp_path: Path) -> None:
    docs = tmp_path / "docs"
    shutil.copytree(DOCS, docs)
    graph = docs / "benchmarks/graph.json"
    document = json.loads(graph.read_text())
    document["layouts"]["composed"]["lockstep_real_time_factor"] = 1.5
    graph.write_text(json.dumps(document))
    assert stale_pages(docs, write=True) == ["benchmarks.md"]
    assert "| `composed` (default): real-time factor, CPU per step of all processes | 1.50x," in (
        docs / "benchmarks.md").read_text()
    assert stale_pages(docs, write=False) == []


def test_an_unknown_table_is_refused_by_name(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="generated table 'nonsense' is not one of tracking_perturbed"):
        render_page("<!-- generated: nonsense -->\n<!-- end generated -->\n", tmp_path)
