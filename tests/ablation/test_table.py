"""The results table: values from test_metrics.json, mean/std over seeds, deltas against the reference row."""
import csv
import json
import math
from pathlib import Path

import pytest

from hipkit.ablation.plan import load_plan
from hipkit.ablation.table import collect, markdown, write_results

PLAN = """
name: demo
title: Demo table
metrics:
  - {name: FGD, key: test/fgd}
  - {name: SRGR, key: test/srgr, better: higher}
reference: ref
variants:
  - {name: ref, configs: [r.yaml], labels: {F: "×"}, paper: {FGD: 119.3, SRGR: 0.2}}
  - {name: face, configs: [r.yaml], labels: {F: "✓"}, paper: {FGD: 97.2}}
  - {name: broken, configs: [r.yaml]}
  - {name: later, configs: [r.yaml]}
"""


@pytest.fixture
def plan(tmp_path):
    (tmp_path / "r.yaml").write_text("{}\n")
    (tmp_path / "demo.yaml").write_text(PLAN)
    return load_plan(tmp_path / "demo.yaml")


def finish(run_dir: Path, **metrics: float) -> Path:
    run_dir.mkdir(parents=True)
    (run_dir / "test_metrics.json").write_text(json.dumps({f"test/{k}": v for k, v in metrics.items()}))
    return run_dir


def test_values_means_and_deltas(plan, tmp_path):
    runs = tmp_path / "runs"
    dirs = {"ref": [finish(runs / "ref" / f"seed{k}", fgd=100.0 + 2 * k, srgr=0.25) for k in range(2)],
            "face": [finish(runs / "face" / "seed0", fgd=90.0, srgr=0.3),
                     finish(runs / "face" / "seed1", fgd=96.0, srgr=0.2)],
            "broken": [runs / "broken" / "seed0", runs / "broken" / "seed1"],
            "later": [finish(runs / "later" / "seed0", fgd=80.0, srgr=0.5, extra=1.0), runs / "later" / "seed1"]}
    rows = {row.variant: row for row in collect(plan, dirs, failures={"broken": 3})}
    ref, face = rows["ref"].cells, rows["face"].cells
    assert ref["FGD"].values == [100.0, 102.0] and ref["FGD"].mean == 101.0
    assert math.isclose(ref["FGD"].std, math.sqrt(2.0))  # sample std of (100, 102)
    assert ref["FGD"].delta is None and ref["FGD"].paper_delta is None
    assert face["FGD"].mean == 93.0 and face["FGD"].delta == -8.0
    assert math.isclose(face["FGD"].paper_delta, 97.2 - 119.3)
    assert math.isclose(face["SRGR"].delta, 0.0, abs_tol=1e-12) and face["SRGR"].paper_delta is None
    assert rows["later"].cells["FGD"].delta == 80.0 - 101.0 and rows["later"].cells["FGD"].std is None
    statuses = [rows[n].status for n in ("ref", "face", "broken", "later")]
    assert statuses == ["ok", "ok", "failed (exit 3)", "partial 1/2"]
    assert rows["broken"].cells["FGD"].mean is None and rows["broken"].cells["FGD"].delta is None

    text = markdown(plan, list(rows.values()))
    lines = text.splitlines()
    assert lines[0] == "## Demo table"
    assert lines[4] == ("| Variant | F | FGD ↓ | FGD paper | Δ FGD | Δ FGD paper "
                        "| SRGR ↑ | SRGR paper | Δ SRGR | Δ SRGR paper | Status |")
    assert "| ref | × | 101 ± 1.4 | 119.3 |  |  | 0.25 ± 0 | 0.2 |  |  | ok |" in lines
    assert "| face | ✓ | 93 ± 4.2 | 97.2 | −8 | −22.1 | 0.25 ± 0.071 |  | +0 |  | ok |" in lines
    assert "| broken |  |  |  |  |  |  |  |  |  | failed (exit 3) |" in lines


def test_written_files_round_trip(plan, tmp_path):
    runs = tmp_path / "runs"
    dirs = {"ref": [finish(runs / "ref", fgd=100.0, srgr=0.25)], "face": [finish(runs / "face", fgd=90.5, srgr=0.3)],
            "broken": [runs / "broken"], "later": [runs / "later"]}
    rows = collect(plan, dirs, failures={})
    text = write_results(plan, rows, runs, seeds=1)
    assert (runs / "results.md").read_text() == text
    assert sorted(p.name for p in runs.iterdir()) == ["face", "ref", "results.csv", "results.json", "results.md"]
    with (runs / "results.csv").open() as handle:
        table = list(csv.DictReader(handle))
    assert [r["variant"] for r in table] == ["ref", "face", "broken", "later"]
    assert table[1]["FGD"] == "90.5" and table[1]["FGD_delta"] == "-9.5" and table[1]["FGD_n"] == "1"
    assert table[0]["FGD_delta"] == "" and table[2]["status"] == "not run" and table[1]["F"] == "✓"
    saved = json.loads((runs / "results.json").read_text())
    assert saved["reference"] == "ref" and saved["seeds"] == 1
    assert saved["rows"][1]["metrics"]["FGD"] == {"values": [90.5], "mean": 90.5, "std": None, "paper": 97.2,
                                                  "delta": -9.5, "paper_delta": pytest.approx(97.2 - 119.3)}


def test_a_metric_the_run_did_not_log_is_reported_not_fatal(plan, tmp_path):
    dirs = {"ref": [finish(tmp_path / "ref", fgd=1.0)], "face": [finish(tmp_path / "face", fgd=3.0, srgr=0.5)],
            "broken": [], "later": []}
    ref, face, *_ = collect(plan, dirs, failures={})
    assert ref.status == "missing test/srgr" and ref.cells["SRGR"].values == [] and ref.cells["FGD"].mean == 1.0
    assert face.status == "ok" and face.cells["FGD"].delta == 2.0 and face.cells["SRGR"].delta is None
    assert "| ref | × | 1 | 119.3 |  |  |  | 0.2 |  |  | missing test/srgr |" in markdown(plan, [ref, face])
