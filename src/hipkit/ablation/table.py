"""The results table of an ablation: one row per variant with our value, the paper's, and both deltas.

A variant's value is read from ``<runs>/<plan>/<variant>[/seed<k>]/test_metrics.json`` (written by ``hipkit fit``).
With several seeds the value is the mean, shown with the sample standard deviation (n - 1 in the denominator).
Deltas are ``value - value of the reference row`` for ours and for the paper's numbers (the paper's "Δ" column).
"""
from __future__ import annotations

import csv
import json
import statistics
from dataclasses import dataclass, field
from pathlib import Path

from hipkit.ablation.plan import Plan
from hipkit.atomic import atomic_path, atomic_write_text

METRICS_FILE = "test_metrics.json"


@dataclass
class Cell:
    """One metric of one variant."""

    values: list[float]  # one per finished seed
    paper: float | None
    delta: float | None = None
    paper_delta: float | None = None

    @property
    def mean(self) -> float | None:
        return statistics.fmean(self.values) if self.values else None

    @property
    def std(self) -> float | None:
        return statistics.stdev(self.values) if len(self.values) > 1 else None


@dataclass
class Row:
    variant: str
    status: str  # "ok", "not run", "failed (exit N)", "partial k/K", "missing test/x" (a finished run lacks it)
    labels: dict
    cells: dict[str, Cell] = field(default_factory=dict)


def read_metrics(run_dir: Path) -> dict[str, float] | None:
    """The run's test metrics, or None when it has not finished."""
    path = run_dir / METRICS_FILE
    if not path.is_file():
        return None
    metrics = json.loads(path.read_text())
    if not isinstance(metrics, dict):
        raise ValueError(f"{path}: expected a JSON object {{metric: value}}, got {type(metrics).__name__}")
    return metrics


def collect(plan: Plan, run_dirs: dict[str, list[Path]], failures: dict[str, int]) -> list[Row]:
    """Rows of every variant of the plan.

    ``run_dirs``: variant -> its run folders (one per seed); ``failures``: variant -> exit code of a failed run.
    A metric that a finished run did not log leaves the cell empty and the status ``missing <key>``.
    """
    rows = []
    for variant in plan.variants:
        finished = [m for d in run_dirs[variant.name] if (m := read_metrics(d)) is not None]
        cells = {metric.name: Cell([float(m[metric.key]) for m in finished if metric.key in m],
                                   variant.paper.get(metric.name)) for metric in plan.metrics}
        missing = [metric.key for metric in plan.metrics if any(metric.key not in m for m in finished)]
        total = len(run_dirs[variant.name])
        if variant.name in failures:
            status = f"failed (exit {failures[variant.name]})"
        elif missing:
            status = f"missing {', '.join(missing)}"
        elif len(finished) == total:
            status = "ok"
        else:
            status = f"partial {len(finished)}/{total}" if finished else "not run"
        rows.append(Row(variant.name, status, dict(variant.labels), cells))
    reference = next(r for r in rows if r.variant == plan.reference)
    for row in rows:
        if row is reference:
            continue
        for name, cell in row.cells.items():
            ref = reference.cells[name]
            if cell.mean is not None and ref.mean is not None:
                cell.delta = cell.mean - ref.mean
            if cell.paper is not None and ref.paper is not None:
                cell.paper_delta = cell.paper - ref.paper
    return rows


def _number(value: float | None, signed: bool = False) -> str:
    if value is None:
        return ""
    text = f"{value:+.4g}" if signed else f"{value:.4g}"
    return text.replace("-", "−")


def _ours(cell: Cell) -> str:
    text = _number(cell.mean)
    return f"{text} ± {cell.std:.2g}" if cell.std is not None else text


def markdown(plan: Plan, rows: list[Row]) -> str:
    """The table as GitHub markdown, with a title line; the reference row has no deltas."""
    header = ["Variant", *plan.label_names]
    for metric in plan.metrics:
        name = metric.name
        header += [f"{name} {metric.arrow}", f"{name} paper", f"Δ {name}", f"Δ {name} paper"]
    header.append("Status")
    lines = [f"## {plan.title}", "", f"Δ = value − value of `{plan.reference}`.", "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        cells = [row.variant, *(str(row.labels.get(label, "")) for label in plan.label_names)]
        for metric in plan.metrics:
            cell = row.cells[metric.name]
            cells += [_ours(cell), _number(cell.paper), _number(cell.delta, True), _number(cell.paper_delta, True)]
        cells.append(row.status)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def flat_rows(plan: Plan, rows: list[Row]) -> tuple[list[str], list[list]]:
    """(columns, rows) of plain values for the CSV file and the wandb table; None for a missing value."""
    columns = ["variant", "status", *plan.label_names]
    for metric in plan.metrics:
        columns += [f"{metric.name}{suffix}" for suffix in ("", "_std", "_n", "_paper", "_delta", "_paper_delta")]
    data = []
    for row in rows:
        values = [row.variant, row.status, *(str(row.labels.get(label, "")) for label in plan.label_names)]
        for metric in plan.metrics:
            cell = row.cells[metric.name]
            values += [cell.mean, cell.std, len(cell.values), cell.paper, cell.delta, cell.paper_delta]
        data.append(values)
    return columns, data


def as_json(plan: Plan, rows: list[Row], seeds: int) -> dict:
    return {
        "plan": plan.name, "title": plan.title, "reference": plan.reference, "seeds": seeds,
        "metrics": [{"name": m.name, "key": m.key, "better": m.better} for m in plan.metrics],
        "rows": [{"variant": row.variant, "status": row.status, "labels": row.labels,
                  "metrics": {name: {"values": cell.values, "mean": cell.mean, "std": cell.std, "paper": cell.paper,
                                     "delta": cell.delta, "paper_delta": cell.paper_delta}
                              for name, cell in row.cells.items()}}
                 for row in rows],
    }


def write_results(plan: Plan, rows: list[Row], folder: Path, seeds: int) -> str:
    """Write ``results.md``, ``results.csv`` and ``results.json`` atomically into ``folder``; return the markdown."""
    text = markdown(plan, rows)
    atomic_write_text(folder / "results.md", text)
    columns, data = flat_rows(plan, rows)
    with atomic_path(folder / "results.csv") as temp, temp.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        writer.writerows(data)
    atomic_write_text(folder / "results.json", json.dumps(as_json(plan, rows, seeds), indent=2, ensure_ascii=False))
    return text
