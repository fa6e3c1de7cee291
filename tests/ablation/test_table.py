"""The results table: values from test_metrics.json, mean/std over seeds, deltas against the reference row, their
p-values (Welch over seeds, paired bootstrap over test files), and the budget / evaluator flags."""
import csv
import json
import math
from pathlib import Path

import pytest
import scipy.stats
import torch

from hipkit.ablation import stats
from hipkit.ablation.plan import load_plan
from hipkit.ablation.table import collect, markdown, write_results
from hipkit.systems import file_states
from hipkit.systems.file_states import FileStates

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
FILES = ["2_scott_0_1_1", "2_scott_0_2_2", "4_lawrence_0_1_1", "4_lawrence_0_2_2", "6_carla_0_1_1", "6_carla_0_2_2",
         "8_catherine_0_1_1", "8_catherine_0_2_2"]
REF_FGD = [10.0, 14.0, 7.0, 12.0, 9.0, 15.0, 11.0, 8.0]  # per-file values: a spread far wider than the shifts below
SHA = {"a": "a" * 64, "b": "b" * 64}


@pytest.fixture
def plan(tmp_path):
    (tmp_path / "r.yaml").write_text("{}\n")
    (tmp_path / "demo.yaml").write_text(PLAN)
    return load_plan(tmp_path / "demo.yaml")


def finish(run_dir: Path, **metrics: float) -> Path:
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "test_metrics.json").write_text(json.dumps({f"test/{k}": v for k, v in metrics.items()}))
    return run_dir


def scored(run_dir: Path, fgd: list[float], files: list[str] = FILES, samples: list[list[float]] = ()) -> Path:
    """A finished run whose per-file states give file i the FGD-like value fgd[i] with weight 100 + 10 i (a
    SumRatio: Σ value · weight / Σ weight) and SRGR 0.5 everywhere; test_metrics.json holds their float32 values.
    ``samples``: per-file values of samples 1..K-1 of a test over K samples (logged: the mean over samples)."""
    def ratio(value: float, weight: float) -> dict:
        return {"numerator": torch.tensor(value * weight, dtype=torch.float64),
                "denominator": torch.tensor(weight, dtype=torch.float64)}

    def per_file(values: list[float]) -> dict:
        return {name: {"test/fgd": ratio(v, 100.0 + 10 * i), "test/srgr": ratio(0.5, 100.0)}
                for i, (name, v) in enumerate(zip(files, values))}

    states = FileStates({"test/fgd": {"kind": "ratio"}, "test/srgr": {"kind": "ratio"}}, per_file(fgd),
                        [per_file(values) for values in samples])
    run_dir.mkdir(parents=True, exist_ok=True)
    file_states.write(run_dir, states)
    logged = {key: torch.tensor(value, dtype=torch.float32).item() for key, value in states.values().items()}
    return finish(run_dir, **{key.removeprefix("test/"): value for key, value in logged.items()},
                  **({"SampleDiversity": 3.0} if samples else {}))


def configure(run_dir: Path, max_epochs: int = 40, fgd_epochs: int = 15, sha: str | None = SHA["a"],
              stages: str = "") -> Path:
    """The run's resolved config (budget; ``stages``: more lines of its stages block) and, unless ``sha`` is None,
    its evaluator.json (lightning_cli's form)."""
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "ablation_config.yaml").write_text(
        f"# lightning.pytorch==2.6.6\nseed_everything: 0\ntrainer:\n  max_epochs: {max_epochs}\n  max_steps: -1\n"
        f"  max_time: null\n  log_every_n_steps: 5\nstages:\n  fgd: {{max_epochs: {fgd_epochs}}}\n{stages}model: {{}}\n")
    if sha is not None:
        (run_dir / "evaluator.json").write_text(json.dumps(
            {"source": "stage", "stage": "fgd-0123456789abcdef", "key": "0123456789abcdef", "file": "weights.pt",
             "file_sha256": "f" * 64, "weights_sha256": sha}))
    return run_dir


def header_index(lines: list[str]) -> int:
    return next(i for i, line in enumerate(lines) if line.startswith("| Variant"))


def test_values_means_deltas_and_welch(plan, tmp_path):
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
    assert ref["FGD"].delta is None and ref["FGD"].paper_delta is None and ref["FGD"].test is None
    assert face["FGD"].mean == 93.0 and face["FGD"].delta == -8.0
    assert math.isclose(face["FGD"].paper_delta, 97.2 - 119.3)
    assert face["FGD"].test.test == stats.WELCH
    assert face["FGD"].test.p == pytest.approx(scipy.stats.ttest_ind([90, 96], [100, 102], equal_var=False).pvalue)
    assert not face["FGD"].resolved  # p = 0.20
    assert math.isclose(face["SRGR"].delta, 0.0, abs_tol=1e-12) and face["SRGR"].paper_delta is None
    assert face["SRGR"].test.p == pytest.approx(1.0)
    assert rows["later"].cells["FGD"].delta == 80.0 - 101.0 and rows["later"].cells["FGD"].std is None
    assert rows["later"].cells["FGD"].test.p is None  # one seed of two finished
    statuses = [rows[n].status for n in ("ref", "face", "broken", "later")]
    assert statuses == ["ok", "ok", "failed (exit 3)", "partial 1/2"]
    assert rows["broken"].cells["FGD"].mean is None and rows["broken"].cells["FGD"].delta is None

    text = markdown(plan, list(rows.values()))
    lines = text.splitlines()
    assert lines[0] == "## Demo table"
    assert lines[2].startswith("- Δ = value − value of `ref`; p = two-sided p-value of Δ: Welch's t-test over the seeds")
    assert "- Budget of `ref`: unknown (no ablation_config.yaml)." in lines
    assert "- Evaluator of `ref`: unknown (no evaluator.json)." in lines
    start = header_index(lines)
    assert lines[start] == ("| Variant | F | FGD ↓ | FGD paper | Δ FGD | p FGD | Δ FGD paper "
                            "| SRGR ↑ | SRGR paper | Δ SRGR | p SRGR | Δ SRGR paper | Status |")
    assert lines[start + 2] == "| ref | × | 101 ± 1.4 | 119.3 |  |  |  | 0.25 ± 0 | 0.2 |  |  |  | ok |"
    assert lines[start + 3] == "| face | ✓ | 93 ± 4.2 | 97.2 | −8 | 0.2 | −22.1 | 0.25 ± 0.071 |  | +0 | 1 |  | ok |"
    assert lines[start + 4] == "| broken |  |  |  |  |  |  |  |  |  |  |  | failed (exit 3) |"
    assert ("- No p for `later` (FGD, SRGR): Welch's t-test needs 2 or more seeds on both sides, got 1 and 2."
            in lines)


def test_a_welch_resolved_delta_is_bold(plan, tmp_path):
    runs = tmp_path / "runs"
    dirs = {"ref": [finish(runs / "ref" / f"seed{k}", fgd=100.0 + k, srgr=0.25 + 0.01 * k) for k in range(3)],
            "face": [finish(runs / "face" / f"seed{k}", fgd=90.0 + k, srgr=0.25 - 0.01 * k) for k in range(3)],
            "broken": [], "later": []}
    rows = collect(plan, dirs, failures={})
    face = rows[1].cells
    assert face["FGD"].test.p == pytest.approx(scipy.stats.ttest_ind([90, 91, 92], [100, 101, 102],
                                                                     equal_var=False).pvalue)
    assert face["FGD"].resolved and not face["SRGR"].resolved
    assert "| face | ✓ | 91 ± 1 | 97.2 | **−10** | <0.001 | −22.1 |" in markdown(plan, rows)


def test_one_run_per_row_gets_a_paired_bootstrap_over_test_files(plan, tmp_path):
    runs = tmp_path / "runs"
    shift = [0.05, -0.05, 0.02, -0.02, 0.0, 0.01, -0.01, 0.03]
    dirs = {"ref": [scored(runs / "ref", REF_FGD)],
            "face": [scored(runs / "face", [v - 0.5 + s for v, s in zip(REF_FGD, shift)])],  # every file lower
            "broken": [scored(runs / "broken", REF_FGD)],  # the same as the reference
            "later": [scored(runs / "later", REF_FGD, files=[f"{name}_b" for name in FILES])]}
    rows = {row.variant: row for row in collect(plan, dirs, failures={})}
    face, same = rows["face"].cells["FGD"], rows["broken"].cells["FGD"]
    assert face.test.test == stats.BOOTSTRAP and face.test.resamples == stats.BOOTSTRAP_RESAMPLES
    assert face.test.p == 0.0 and face.resolved and face.delta == pytest.approx(-0.496, abs=1e-3)
    assert same.test.p == 1.0 and same.delta == 0.0 and not same.resolved
    assert rows["face"].cells["SRGR"].test.p == 1.0  # SRGR 0.5 on every file of both runs
    later = rows["later"].cells["FGD"].test
    assert later.p is None and "were tested on different files (8 and 8, 0 in common)" in later.reason

    text = markdown(plan, list(rows.values()))
    assert "paired bootstrap over the test files (2000 resamples with replacement" in text
    assert "| face | ✓ | 10.22 | 97.2 | **−0.496** | <0.001 | −22.1 |" in text
    assert "| broken |  | 10.71 |  | +0 | 1 |  |" in text
    assert "- No p for `later` (FGD, SRGR): " in text


def test_the_bootstrap_needs_states_of_this_test(plan, tmp_path):
    runs = tmp_path / "runs"
    dirs = {"ref": [scored(runs / "ref", REF_FGD)], "face": [scored(runs / "face", REF_FGD)],
            "broken": [finish(runs / "broken", fgd=9.0, srgr=0.5)], "later": []}
    finish(runs / "face", fgd=11.0, srgr=0.5)  # a later test overwrote the metrics but not the states
    rows = {row.variant: row for row in collect(plan, dirs, failures={})}
    assert rows["face"].cells["FGD"].test.p is None
    assert "gives test/fgd = 10.71" in rows["face"].cells["FGD"].test.reason
    assert "test_metrics.json 11: not this test's" in rows["face"].cells["FGD"].test.reason
    assert rows["face"].cells["SRGR"].test.p == 1.0  # SRGR still matches
    assert rows["broken"].cells["FGD"].test.reason == f"no test_file_states.pt in {runs / 'broken'}"


def test_budget_and_evaluator_are_stated_and_differences_flagged(plan, tmp_path):
    runs = tmp_path / "runs"
    dirs = {"ref": [configure(finish(runs / "ref" / f"seed{k}", fgd=100.0 + k, srgr=0.2)) for k in range(2)],
            "face": [configure(finish(runs / "face" / f"seed{k}", fgd=100.0 + k, srgr=0.2), sha=SHA["b"])
                     for k in range(2)],
            "broken": [configure(finish(runs / "broken" / f"seed{k}", fgd=80.0 + k, srgr=0.2), max_epochs=20)
                       for k in range(2)],
            "later": [configure(finish(runs / "later" / f"seed{k}", fgd=100.0 + k, srgr=0.2), sha=None)
                      for k in range(2)]}
    rows = {row.variant: row for row in collect(plan, dirs, failures={})}
    assert rows["ref"].budget == {"trainer": {"max_epochs": 40, "max_steps": -1, "max_time": None},
                                  "stages": {"fgd": {"max_epochs": 15}}}
    assert [rows[n].status for n in ("ref", "face", "broken", "later")] == [
        "ok", "ok; evaluator differs", "ok; budget differs", "ok; evaluator differs"]  # later: evaluator unknown
    broken = rows["broken"].cells["FGD"]
    assert broken.test.resolved and not broken.resolved  # p < 0.05, but trained under another budget

    text = markdown(plan, list(rows.values()))
    assert ("- Budget of `ref`: trainer {max_epochs: 40, max_steps: -1, max_time: null}; "
            "stages {fgd: {max_epochs: 15}}.") in text
    assert "- Evaluator of `ref`: fgd sha256 aaaaaaaa (fgd-0123456789abcdef)." in text
    assert ("- **Other budget**: `broken` trainer {max_epochs: 20, max_steps: -1, max_time: null}; "
            "stages {fgd: {max_epochs: 15}}.") in text
    assert ("- **Other evaluator**: `face` fgd sha256 bbbbbbbb (fgd-0123456789abcdef); "
            "`later` unknown (no evaluator.json).") in text
    assert "| broken |  | 80.5 ± 0.71 |  | −20 | 0.0012 |  |" in text  # not bold
    assert "only rows with the budget and evaluator of `ref`" in text


def test_a_stage_budget_difference_is_flagged_too(plan, tmp_path):
    runs = tmp_path / "runs"
    dirs = {"ref": [configure(finish(runs / "ref", fgd=1.0, srgr=0.2))],
            "face": [configure(finish(runs / "face", fgd=1.0, srgr=0.2), fgd_epochs=5)],
            "broken": [configure(runs / "broken", max_epochs=1)],  # not finished: nothing to compare
            "later": []}
    rows = {row.variant: row for row in collect(plan, dirs, failures={})}
    assert rows["face"].status == "ok; budget differs" and rows["broken"].status == "not run"


def test_a_stage_of_the_rows_own_system_is_stated_not_flagged(plan, tmp_path):
    runs = tmp_path / "runs"
    dirs = {"ref": [configure(finish(runs / "ref", fgd=1.0, srgr=0.2))],
            "face": [configure(finish(runs / "face", fgd=1.0, srgr=0.2), stages="  pd: {max_epochs: 30}\n")],
            "broken": [], "later": []}
    rows = collect(plan, dirs, failures={})
    assert rows[1].status == "ok"
    assert "- Stages of the rows' own systems beside those: `face` {pd: {max_epochs: 30}}." in markdown(plan, rows)


def test_written_files_round_trip(plan, tmp_path):
    runs = tmp_path / "runs"
    dirs = {"ref": [finish(runs / "ref", fgd=100.0, srgr=0.25)], "face": [finish(runs / "face", fgd=90.5, srgr=0.3)],
            "broken": [runs / "broken"], "later": [runs / "later"]}
    rows = collect(plan, dirs, failures={})
    text = write_results(plan, rows, runs, seeds=1)
    assert (runs / "results.md").read_text() == text
    assert sorted(p.name for p in runs.iterdir()) == ["face", "ref", "results.csv", "results.json", "results.md"]
    reason = f"no test_file_states.pt in {runs / 'face'}"
    with (runs / "results.csv").open() as handle:
        table = list(csv.DictReader(handle))
    assert [r["variant"] for r in table] == ["ref", "face", "broken", "later"]
    assert table[1]["FGD"] == "90.5" and table[1]["FGD_delta"] == "-9.5" and table[1]["FGD_n"] == "1"
    assert table[1]["FGD_values"] == "[90.5]" and table[1]["FGD_p"] == "" and table[1]["FGD_test"] == "bootstrap"
    assert table[1]["FGD_p_reason"] == reason and table[1]["FGD_resolved"] == "False"
    assert table[0]["FGD_delta"] == "" and table[2]["status"] == "not run" and table[1]["F"] == "✓"
    saved = json.loads((runs / "results.json").read_text())
    assert saved["reference"] == "ref" and saved["seeds"] == 1 and saved["alpha"] == 0.05
    assert saved["bootstrap"] == {"resamples": stats.BOOTSTRAP_RESAMPLES, "seed": stats.BOOTSTRAP_SEED}
    assert saved["rows"][1]["metrics"]["FGD"] == {
        "values": [90.5], "mean": 90.5, "std": None, "n": 1, "paper": 97.2, "delta": -9.5,
        "paper_delta": pytest.approx(97.2 - 119.3), "p": None, "test": "bootstrap", "p_reason": reason,
        "resamples": None, "resolved": False}
    assert saved["rows"][1]["budget"] is None and saved["rows"][1]["budget_differs"] is False
    assert saved["rows"][1]["evaluators"] == [{"identity": None, "label": "unknown (no evaluator.json)"}]
    assert saved["rows"][2]["evaluators"] == [None]


def test_a_metric_the_run_did_not_log_is_reported_not_fatal(plan, tmp_path):
    dirs = {"ref": [finish(tmp_path / "ref", fgd=1.0)], "face": [finish(tmp_path / "face", fgd=3.0, srgr=0.5)],
            "broken": [], "later": []}
    ref, face, *_ = collect(plan, dirs, failures={})
    assert ref.status == "missing test/srgr" and ref.cells["SRGR"].values == [] and ref.cells["FGD"].mean == 1.0
    assert face.status == "ok" and face.cells["FGD"].delta == 2.0 and face.cells["SRGR"].delta is None
    assert face.cells["SRGR"].test is None
    assert "| ref | × | 1 | 119.3 |  |  |  |  | 0.2 |  |  |  | missing test/srgr |" in markdown(plan, [ref, face])


def test_resampled_values_are_cached_per_run_until_its_states_change(plan, tmp_path, monkeypatch):
    runs = tmp_path / "runs"
    dirs = {"ref": [scored(runs / "ref", REF_FGD)], "face": [scored(runs / "face", [v - 1 for v in REF_FGD])],
            "broken": [], "later": []}
    first = collect(plan, dirs, failures={})[1].cells["FGD"].test
    cache = torch.load(runs / "face" / "test_bootstrap.pt", weights_only=True)
    assert cache["meta"]["resamples"] == stats.BOOTSTRAP_RESAMPLES and cache["meta"]["seed"] == stats.BOOTSTRAP_SEED
    assert set(cache["values"]) == {"test/fgd", "test/srgr"} and cache["values"]["test/fgd"].shape == (2000,)

    def fail(*args):
        raise AssertionError("recomputed")

    monkeypatch.setattr(stats, "bootstrap_values", fail)
    assert collect(plan, dirs, failures={})[1].cells["FGD"].test == first  # both runs from their caches
    scored(runs / "face", [v - 2 for v in REF_FGD])  # tested again: other states
    with pytest.raises(AssertionError, match="recomputed"):
        collect(plan, dirs, failures={})


def fgd_run(run_dir: Path, shift: float) -> Path:
    """A finished run with FGD states of 4 features: per file, 20 real windows and 20 generated ones moved by
    ``shift`` in every feature."""
    generator = torch.Generator().manual_seed(0)
    files = {}
    for name in FILES:
        real = torch.randn(20, 4, generator=generator, dtype=torch.float64)
        fake = real + shift + 0.3 * torch.randn(20, 4, generator=generator, dtype=torch.float64)
        files[name] = {"test/fgd": {f"{side}_{state}": value for side, feats in (("real", real), ("fake", fake))
                                    for state, value in (("sum", feats.sum(0)), ("outer", feats.T @ feats),
                                                         ("n", torch.tensor(20.0, dtype=torch.float64)))}}
    states = FileStates({"test/fgd": {"kind": "fgd", "mode": "official"}}, files)
    run_dir.mkdir(parents=True, exist_ok=True)
    file_states.write(run_dir, states)
    return finish(run_dir, fgd=torch.tensor(states.values()["test/fgd"], dtype=torch.float32).item(), srgr=0.5)


def test_fgd_is_recomputed_from_resampled_feature_sums(plan, tmp_path):
    runs = tmp_path / "runs"
    dirs = {"ref": [fgd_run(runs / "ref", 0.0)], "face": [fgd_run(runs / "face", 0.5)],
            "broken": [fgd_run(runs / "broken", 0.0)], "later": []}
    rows = {row.variant: row for row in collect(plan, dirs, failures={})}
    face, same = rows["face"].cells["FGD"], rows["broken"].cells["FGD"]
    assert face.delta == pytest.approx(4 * 0.5 ** 2, rel=0.3)  # the mean shift's ‖Δμ‖² dominates
    assert face.test.p < 0.01 and face.resolved
    assert same.test.p == 1.0 and not same.resolved
    assert rows["face"].cells["SRGR"].test.reason.startswith("no per-file states of test/srgr")


def test_scaled_metrics_and_not_built_rows(tmp_path):
    """``scale`` multiplies our values (the paired bootstrap still reads the logged ones); a not_built row shows
    its paper numbers and says why it has no values."""
    (tmp_path / "r.yaml").write_text("{}\n")
    (tmp_path / "demo.yaml").write_text(
        "metrics:\n  - {name: FGD, key: test/fgd, scale: 10}\nreference: ref\nvariants:\n"
        "  - {name: ref, configs: [r.yaml], paper: {FGD: 100.0}}\n  - {name: face, configs: [r.yaml]}\n"
        "  - {name: emage, not_built: 'not a plugin yet', paper: {FGD: 55.1}}\n")
    plan = load_plan(tmp_path / "demo.yaml")
    runs = tmp_path / "runs"
    dirs = {"ref": [scored(runs / "ref", REF_FGD)], "face": [scored(runs / "face", [v - 0.5 for v in REF_FGD])],
            "emage": [runs / "emage"]}
    rows = {row.variant: row for row in collect(plan, dirs, failures={})}
    ref, face = rows["ref"].cells["FGD"], rows["face"].cells["FGD"]
    logged = json.loads((runs / "ref" / "test_metrics.json").read_text())["test/fgd"]
    assert ref.values == [pytest.approx(10 * logged)] and face.delta == pytest.approx(-5.0, abs=1e-4)
    assert face.test.p == 0.0 and face.resolved  # every file lower: the bootstrap found the logged values
    assert rows["emage"].status == "not built: not a plugin yet" and rows["emage"].cells["FGD"].values == []
    assert rows["emage"].cells["FGD"].paper_delta == pytest.approx(-44.9)
    text = markdown(plan, list(rows.values()))
    assert "| emage |  | 55.1 |  |  | −44.9 | not built: not a plugin yet |" in text and "| FGD ×10 ↓ |" in text
    finish(runs / "emage", fgd=1.0)  # a stale folder of a row that is never run is not read
    assert collect(plan, dirs, failures={})[2].cells["FGD"].values == []


def test_a_run_tested_over_several_samples_is_bootstrapped_with_every_sample_of_each_drawn_file(plan, tmp_path):
    """Sample 0 is 1.5 below the reference on every file, sample 1 0.5 above: the logged mean (and the delta) is
    0.5 below, on every file, so every resample is lower. Sample 0 alone would give -1.5 and not reproduce the log."""
    runs = tmp_path / "runs"
    sampled = scored(runs / "face", [v - 1.5 for v in REF_FGD], samples=[[v + 0.5 for v in REF_FGD]])
    dirs = {"ref": [scored(runs / "ref", REF_FGD)], "face": [sampled], "broken": [], "later": []}
    face = {row.variant: row for row in collect(plan, dirs, failures={})}["face"].cells["FGD"]
    assert face.delta == pytest.approx(-0.5, abs=1e-5)
    assert face.test.p == 0.0 and face.resolved
    one = scored(runs / "old", REF_FGD)  # states of one sample beside a log of several: an older states file
    logged = json.loads((one / "test_metrics.json").read_text())
    (one / "test_metrics.json").write_text(json.dumps({**logged, "test/SampleDiversity": 3.0}))
    dirs["face"] = [one]
    test = {row.variant: row for row in collect(plan, dirs, failures={})}["face"].cells["FGD"].test
    assert test.p is None and "holds one sample's states, but the run was tested over several" in test.reason
