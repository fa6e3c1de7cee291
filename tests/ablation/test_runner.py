"""hipkit ablate on a toy system: checks before running, dry run, failures, resuming, seeds (subprocesses)."""
import json
import math
import os
from pathlib import Path

import pytest

from hipkit.ablation.plan import PlanError, load_plan
from hipkit.ablation.reuse import KEY_FILE, run_key
from hipkit.ablation.runner import CONFIG_FILE, ablate, child_env, fit_command, recipe_seed, run_names, stale_runs

TESTS = Path(__file__).resolve().parents[1]
TOY = TESTS / "ablation" / "toy.yaml"


@pytest.fixture
def toy_env(monkeypatch):
    """Subprocesses import the toy classes from tests/ (ablation.toy, toy_system)."""
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(TESTS), os.environ.get("PYTHONPATH")])))


def write_plan(folder: Path, variants: str) -> Path:
    path = folder / "toy.yaml"
    path.write_text(f"""
base: {TOY}
metrics:
  - {{name: Score, key: test/score}}
  - {{name: Other, key: test/other, better: higher}}
variants:
{variants}""")
    return path


TWO = """
  - name: base
    set: {{model.init_args.level: 1.0, model.init_args.fail_if_exists: {marker}}}
    paper: {{Score: 10}}
  - name: more
    set: {{model.init_args.level: 3.5}}
    paper: {{Score: 7.5, Other: 1}}
"""


def test_commands_runs_and_wandb_environment(tmp_path):
    plan = load_plan(write_plan(tmp_path, TWO.format(marker="x")))
    variant = plan.variant("more")
    assert run_names(plan, variant, 1) == [("toy/more", None)]
    assert run_names(plan, variant, 3) == [("toy/more/seed0", 0), ("toy/more/seed1", 1), ("toy/more/seed2", 2)]
    command = fit_command(plan, variant, "toy/more/seed1", 1, stage_seed=7)  # the seeds share the recipe's stages
    assert command[1:4] == ["-m", "hipkit", "fit"] and command[-6:] == ["--run_name", "toy/more/seed1",
                                                                       "--seed_everything", "1", "--stage_seed", "7"]
    assert fit_command(plan, variant, "toy/more", None, stage_seed=7)[-2:] == ["--run_name", "toy/more"]
    assert fit_command(plan, variant, "toy/more/seed1", 1, stage_seed=None)[-2:] == ["--seed_everything", "1"]
    assert [recipe_seed(f"# lightning==2.6\nseed_everything: {seed}\n") for seed in (3, "true")] == [3, None]
    assert recipe_seed("trainer: {}\n") == 0  # hipkit's default
    env = child_env(plan, variant, tmp_path / "runs")
    assert (env["WANDB_RUN_GROUP"], env["WANDB_JOB_TYPE"], env["WANDB_TAGS"]) == ("toy", "ablation", "toy,more")
    assert env["HIPKIT_RUNS"] == str((tmp_path / "runs").resolve())
    assert env.get("OMP_NUM_THREADS") == os.environ.get("OMP_NUM_THREADS")  # the machine's default unless --jobs
    limited = child_env(plan, variant, tmp_path / "runs", threads=1)
    assert (limited["OMP_NUM_THREADS"], limited["MKL_NUM_THREADS"]) == ("1", "1")


def test_runs_made_with_another_config_are_found(tmp_path):
    plan = load_plan(write_plan(tmp_path, TWO.format(marker="x")))
    runs, now = tmp_path / "runs", {"base": "# lightning==2.7\nlevel: 1.0\n", "more": "level: 3.5\nwidth: 4\n"}
    for name, text in [("toy/base", "# lightning==2.6\nlevel: 1.0\n"), ("toy/more/seed1", "level: 3.0\nwidth: 4\n")]:
        (runs / name).mkdir(parents=True)
        (runs / name / CONFIG_FILE).write_text(text)
    assert stale_runs(plan, list(plan.variants), now, runs, seeds=1) == []  # base: only the version header differs
    assert stale_runs(plan, list(plan.variants), now, runs, seeds=2) == [
        f"  {runs / 'toy/more/seed1'}:\n    @@ -1 +1 @@\n    -level: 3.0\n    +level: 3.5"]


def test_unknown_only_name_fails(tmp_path):
    with pytest.raises(PlanError, match="--only names unknown variant.s. less; variants: base, more"):
        ablate(write_plan(tmp_path, TWO.format(marker="x")), only=["more", "less"], runs=tmp_path / "runs")


def test_unparseable_variants_are_all_reported_before_anything_runs(tmp_path, toy_env):
    (tmp_path / "ghost.yaml").write_text("model:\n  class_path: ablation.toy.NoSuchSystem\n")
    plan = write_plan(tmp_path, """
  - {name: good, set: {model.init_args.level: 2}}
  - {name: typo, set: {model.init_args.levle: 2}}
  - {name: ghost, configs: [ghost.yaml]}
""")
    with pytest.raises(PlanError) as error:
        ablate(plan, runs=tmp_path / "runs")
    message = str(error.value)
    assert message.startswith(f"{plan}: 2 of 3 variant(s) do not parse; nothing was run.")
    assert "variant 'typo'" in message and "levle" in message
    assert "variant 'ghost'" in message and "NoSuchSystem" in message
    assert "variant 'good'" not in message
    assert not (tmp_path / "runs").exists()


def test_dry_run_prints_resolved_configs_and_trains_nothing(tmp_path, toy_env, capsys):
    folder = ablate(write_plan(tmp_path, TWO.format(marker="x")), dry_run=True, runs=tmp_path / "runs")
    out = capsys.readouterr().out
    assert folder == tmp_path / "runs" / "toy"
    base, more = out.split("# === toy/more: hipkit fit ")
    assert base.startswith("# === toy/base: hipkit fit --config") and "level: 1.0" in base
    assert "level: 3.5" in more and "run_name: toy/more" in more and "max_steps: 2" in more
    assert not (tmp_path / "runs").exists()


def test_failed_variant_does_not_stop_the_others_and_a_rerun_finishes(tmp_path, toy_env, capsys):
    marker, runs = tmp_path / "FAIL", tmp_path / "runs"
    marker.touch()
    plan = write_plan(tmp_path, TWO.format(marker=marker))
    with pytest.raises(SystemExit, match=r"1 variant\(s\) failed: base \(exit 1\)"):
        ablate(plan, runs=runs)
    assert "toy failure" in capsys.readouterr().out
    assert "toy failure" in (runs / "toy" / "base" / "log.txt").read_text()
    first = json.loads((runs / "toy" / "results.json").read_text())
    assert [r["status"] for r in first["rows"]] == ["failed (exit 1)", "ok"]
    assert "level: 3.5" in (runs / "toy" / "more" / CONFIG_FILE).read_text()
    finished = runs / "toy" / "more" / "test_metrics.json"
    stamp = finished.stat().st_mtime_ns

    marker.unlink()
    assert ablate(plan, runs=runs) == runs / "toy"
    assert finished.stat().st_mtime_ns == stamp  # finished variant skipped
    assert "[ablate 2/2] toy/more: finished before, skipped" in capsys.readouterr().out
    assert (runs / "toy" / "base" / "log.txt").read_text().count("=== ") == 2  # both attempts kept
    rows = {r["variant"]: r for r in json.loads((runs / "toy" / "results.json").read_text())["rows"]}
    assert rows["base"]["status"] == rows["more"]["status"] == "ok"
    score, other = rows["more"]["metrics"]["Score"], rows["more"]["metrics"]["Other"]
    assert (score["mean"], score["delta"], score["paper_delta"]) == (3.5, 2.5, -2.5)
    assert (other["mean"], other["delta"], other["paper_delta"]) == (7.0, 5.0, None)
    assert "| more | 3.5 | 7.5 | +2.5 |  | −2.5 | 7 | 1 | +5 |  |  | ok |" in (runs / "toy" / "results.md").read_text()

    plan.write_text(plan.read_text().replace("level: 3.5", "level: 4.0"))  # edited plan: no silent reuse
    with pytest.raises(PlanError, match=r"1 run\(s\) were made with another config(.|\n)*-    level: 3.5"):
        ablate(plan, runs=runs)
    assert finished.stat().st_mtime_ns == stamp


@pytest.mark.slow
def test_seeds_give_mean_and_std(tmp_path, toy_env):
    runs = tmp_path / "runs"
    ablate(write_plan(tmp_path, TWO.format(marker="x")), only=["more"], seeds=2, runs=runs)
    assert sorted(p.name for p in (runs / "toy" / "more").iterdir()) == ["seed0", "seed1"]
    rows = {r["variant"]: r for r in json.loads((runs / "toy" / "results.json").read_text())["rows"]}
    score = rows["more"]["metrics"]["Score"]
    assert score["values"] == [3.5, 4.5] and score["mean"] == 4.0 and math.isclose(score["std"], math.sqrt(0.5))
    assert rows["base"]["status"] == "not run"
    assert "| more | 4 ± 0.71 | 7.5 |" in (runs / "toy" / "results.md").read_text()


@pytest.mark.slow
def test_seeds_vary_the_system_and_share_the_recipes_stages(tmp_path, toy_env):
    stage = "{class_path: toy_system.ToyStage, init_args: {width: 4}}"
    (tmp_path / "staged.yaml").write_text(f"""
seed_everything: 5
trainer: {{max_epochs: 2, enable_progress_bar: false, enable_model_summary: false}}
model: {{class_path: seeded_toy.SeededToySystem, init_args: {{extra: null, fgd: {stage}, encoder: {stage}}}}}
data: {{class_path: seeded_toy.ShuffledToyData, init_args: {{width: 4}}}}
stages: {{fgd: {{max_epochs: 2, enable_progress_bar: false}}, encoder: {{max_epochs: 2, enable_progress_bar: false}}}}
""")
    plan = tmp_path / "staged_plan.yaml"
    plan.write_text("base: staged.yaml\nmetrics: [{name: MSE, key: test/mse}]\nvariants: [{name: full}]\n")
    runs = tmp_path / "runs"
    ablate(plan, seeds=2, runs=runs)
    stages = sorted((p.name.split("-")[0], json.loads((p / "stage.json").read_text())["seed"])
                    for p in (runs / ".stages").iterdir() if not p.name.startswith("."))
    assert stages == [("encoder", 5), ("fgd", 0)]  # one of each for both seeds: the recipe's seed, the evaluator's
    logs = [(runs / "staged_plan" / "full" / f"seed{k}" / "log.txt").read_text() for k in (0, 1)]
    assert all(f"--seed_everything {k} --stage_seed 5" in log for k, log in enumerate(logs))
    mse = [json.loads((runs / "staged_plan" / "full" / f"seed{k}" / "test_metrics.json").read_text())["test/mse"]
           for k in (0, 1)]
    assert mse[0] != mse[1]  # the system itself varies with the seed


def test_parallel_jobs_run_every_variant_once(tmp_path, toy_env, capsys):
    runs = tmp_path / "runs"
    ablate(write_plan(tmp_path, TWO.format(marker="x")), runs=runs, jobs=2)
    out = capsys.readouterr().out
    assert out.count("[ablate 1/2] toy/base: running") == 1 and out.count("[ablate 2/2] toy/more: running") == 1
    rows = {r["variant"]: r for r in json.loads((runs / "toy" / "results.json").read_text())["rows"]}
    assert rows["base"]["metrics"]["Score"]["mean"] == 1.0 and rows["more"]["metrics"]["Score"]["mean"] == 3.5
    with pytest.raises(ValueError, match="jobs must be >= 1"):
        ablate(write_plan(tmp_path, TWO.format(marker="x")), runs=runs, jobs=0)


def test_run_key_ignores_the_run_name_and_version_header_not_the_seed_or_threads():
    config = "# lightning.pytorch==2.6\nseed_everything: 0\nlevel: 1.0\nrun_name: {}\n"
    key = run_key(config.format("table4/camn"), None, 0, 1)
    assert key == run_key(config.format("table1/camn").replace("2.6", "2.7"), 0, 0, 1)  # seed 0 = the recipe's
    assert key != run_key(config.format("table1/camn"), 1, 0, 1) and key != run_key(config.format("x"), 0, 0, None)
    assert key != run_key(config.format("x").replace("1.0", "1.5"), 0, 0, 1)


def test_a_run_another_plan_made_is_reused_not_retrained(tmp_path, toy_env, capsys):
    runs, one, two = tmp_path / "runs", tmp_path / "one", tmp_path / "two"
    one.mkdir(), two.mkdir()
    ablate(write_plan(one, TWO.format(marker="x")).rename(one / "first.yaml"), only=["more"], runs=runs)
    second = write_plan(two, TWO.format(marker="x") + "  - {name: less, set: {model.init_args.level: 0.5}}\n")
    ablate(second.rename(two / "second.yaml"), only=["more", "less"], runs=runs)
    out = capsys.readouterr().out
    made, reused = runs / "first" / "more", runs / "second" / "more"
    assert f"[ablate 1/2] second/more: same config and seed as {made}, its results reused" in out
    assert "[ablate 2/2] second/less: running" in out
    assert not (reused / "log.txt").exists() and json.loads((reused / KEY_FILE).read_text())["reused_from"] == str(made)
    assert (reused / "test_metrics.json").read_bytes() == (made / "test_metrics.json").read_bytes()
    rows = {r["variant"]: r for r in json.loads((runs / "second" / "results.json").read_text())["rows"]}
    assert rows["more"]["metrics"]["Score"]["mean"] == 3.5 and rows["less"]["metrics"]["Score"]["mean"] == 0.5

    ablate(write_plan(tmp_path, TWO.format(marker="x")), only=["more"], runs=runs, reuse_runs=False)
    assert "[ablate 1/1] toy/more: running" in capsys.readouterr().out
