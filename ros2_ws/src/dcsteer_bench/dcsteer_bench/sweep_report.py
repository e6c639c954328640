"""The report of a robustness sweep: what the signing-off engineer reads instead of one perturbed corner.

For each test of the sweep, and each law beside the others:

* the distribution of the true RMS error over the plants: a histogram and
  the empirical CDF (:func:`ecdf`), with the median and the p95;
* the error against each drawn parameter (the sensitivity: which plants
  make the worst errors);
* the worst plants (at most WORST_SHOWN a law and test), with their drawn
  parameters and the command that reproduces each;
* the runs that failed, with their errors.

PNGs and ``report.html`` (the PNGs embedded) go to ``DIR/report``, next to
``sweep.parquet``, as ``scripts/dcsteer report`` writes them next to a bag.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

#: Worst plants listed per law and test.
WORST_SHOWN = 10
#: Scatter plots a line of the sensitivity figure.
SENSITIVITY_COLUMNS = 3


def ecdf(values: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """The empirical CDF of ``values``: the values sorted, and at the i-th (from 1) of n, i / n."""
    x = np.sort(np.asarray(values, dtype=float))
    return x, np.arange(1, x.size + 1) / max(1, x.size)


def finished_rows(rows: Sequence[Mapping[str, Any]], law: str, test: str) -> list[Mapping[str, Any]]:
    """The runs of ``law`` on ``test`` that finished with a finite true RMS error."""
    return [r for r in rows if r.get("law") == law and r.get("test") == test and r.get("error") is None
            and r.get("true_rms") is not None and np.isfinite(r["true_rms"])]


def worst_runs(rows: Sequence[Mapping[str, Any]], law: str, test: str) -> list[Mapping[str, Any]]:
    """The WORST_SHOWN runs of ``law`` on ``test`` with the largest true RMS error, worst first."""
    return sorted(finished_rows(rows, law, test), key=lambda r: -float(r["true_rms"]))[:WORST_SHOWN]


def _plots(rows: Sequence[Mapping[str, Any]], spec: Mapping[str, Any], units: Mapping[str, str],
           out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    laws, parameters = spec["laws"], list(spec["parameters"])
    written = []
    for test in spec["tests"]:
        unit = units.get(test, "")
        fig, (hist, cdf) = plt.subplots(1, 2, figsize=(10, 3.4))
        for law in laws:
            errors = [float(r["true_rms"]) for r in finished_rows(rows, law, test)]
            if not errors:
                continue
            hist.hist(errors, bins=min(30, max(5, len(errors) // 5)), histtype="step", linewidth=1.5, label=law)
            x, p = ecdf(errors)
            cdf.step(x, p, where="post", label=f"{law}: p50 {np.percentile(errors, 50):.3g}, "
                                                f"p95 {np.percentile(errors, 95):.3g}")
        hist.set_title(f"{test}: true RMS error over the plants")
        hist.set_xlabel(unit)
        hist.set_ylabel("plants")
        cdf.set_title("empirical CDF")
        cdf.set_xlabel(unit)
        cdf.set_ylabel("share of plants at most")
        for ax in (hist, cdf):
            ax.grid(True, alpha=0.3)
            ax.legend(loc="best", fontsize=8)
        fig.tight_layout()
        path = out / f"distribution_{test}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
        if not parameters:
            continue
        columns = min(SENSITIVITY_COLUMNS, len(parameters))
        lines = -(-len(parameters) // columns)
        fig, axes = plt.subplots(lines, columns, figsize=(3.4 * columns, 2.8 * lines), squeeze=False)
        for ax in axes.flat[len(parameters):]:
            ax.set_visible(False)
        for ax, parameter in zip(axes.flat, parameters, strict=False):
            for law in laws:
                good = finished_rows(rows, law, test)
                ax.scatter([r[f"drawn_{parameter}"] for r in good], [r["true_rms"] for r in good], s=8, label=law)
            if "loguniform" in spec["parameters"][parameter]:
                ax.set_xscale("log")  # drawn uniform in its logarithm
            ax.set_xlabel(parameter, fontsize=8)
            ax.set_ylabel(f"true RMS, {unit}", fontsize=8)
            ax.grid(True, alpha=0.3)
        axes.flat[0].legend(loc="best", fontsize=7)
        fig.suptitle(f"{test}: error against each drawn parameter", fontsize=10)
        fig.tight_layout()
        path = out / f"sensitivity_{test}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    return written


def html_table(header: Sequence[str], body: Sequence[Sequence[Any]]) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    cells = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in body)
    return f"<table border='1' cellpadding='3'><tr>{head}</tr>{cells}</table>"


def cell_text(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def write_sweep_report(rows: Sequence[Mapping[str, Any]], spec: Mapping[str, Any], summary: Mapping[str, Any],
                       units: Mapping[str, str], out: Path, *, spec_path: Path | None = None) -> Path:
    """The PNGs and ``report.html`` of a sweep's ``rows`` (``sweep.parquet``) into ``out``; the HTML's path.

    ``spec`` is the sweep's ``spec.json``, ``summary`` its ``summary.json``, ``units`` each test's unit,
    ``spec_path`` the spec file that the reproducing commands name.
    """
    out.mkdir(parents=True, exist_ok=True)
    laws, tests = list(spec["laws"]), list(spec["tests"])
    parameters = list(spec["parameters"])
    plots = _plots(rows, spec, units, out)
    command = f"scripts/dcsteer sweep {spec_path or 'SPEC.yaml'} --rerun"
    table = [[*key.split("/"), g["runs"], g["failed"],
              *(cell_text(g[f"true_rms_{k}"]) if g[f"true_rms_{k}"] is not None else "-"
                for k in ("p50", "p95", "max")),
              units.get(key.split("/")[1], "")] for key, g in summary["groups"].items()]
    sections = ["<h2>True RMS error per law and test</h2>"
                + html_table(["law", "test", "runs", "failed", "p50", "p95", "max", "unit"], table)]
    for law in laws:
        for test in tests:
            worst = worst_runs(rows, law, test)
            if worst:
                body = [[r["run"], cell_text(r["true_rms"]), *(cell_text(r[f"drawn_{p}"]) for p in parameters),
                         f"{command} {r['run']}"] for r in worst]
                sections.append(f"<h3>Worst plants: {html.escape(law)}, {html.escape(test)}</h3>"
                                + html_table(["run", f"true RMS ({units.get(test, '')})", *parameters, "reproduce"],
                                         body))
    failed = [r for r in rows if r.get("error") is not None]
    if failed:
        sections.append("<h2>Failed runs</h2>" + html_table(["run", "error"], [[r["run"], r["error"]] for r in failed]))
    drawn = ", ".join(f"{name} {kind} {bounds}" for name, d in spec["parameters"].items() for kind, bounds in d.items())
    images = "".join(f'<h3>{p.stem.replace("_", " ")}</h3><img alt="{p.stem}" '
                     f'src="data:image/png;base64,{base64.b64encode(p.read_bytes()).decode()}">' for p in plots)
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>dcsteer sweep</title></head><body>"
            f"<h1>dcsteer robustness sweep</h1><p>{spec['plants']} plants, seed {spec['seed']}, laws "
            f"{', '.join(laws)}, tests {', '.join(tests)}; drawn: {html.escape(drawn) or 'nothing'}; "
            f"{len(rows)} runs, {len(failed)} failed.</p>{''.join(sections)}{images}</body></html>")
    path = out / "report.html"
    path.write_text(page)
    return path
