"""A run's result is a function of its config and seeds: not of whether its stages were trained in the same process or
loaded from the cache, nor of what else the system builds; stage seeds (fixed for the FGD evaluator,
``--stage_seed``, ``stages.<name>.seed``); Lightning's deterministic mode by default."""
import json
import os
from pathlib import Path

import pytest
import torch
import yaml
from seeded_toy import RECIPE, STAGE
from shrink import tiny_args

from hipkit.lightning_cli import HipkitCLI


@pytest.fixture(autouse=True)
def _torch_flags_restored():
    """A Trainer's ``deterministic`` setting is process-wide: leave it as found for the other tests."""
    before = torch.are_deterministic_algorithms_enabled()
    yield
    torch.use_deterministic_algorithms(before)


def fit(tmp_path: Path, run: str, *args: str, recipe: dict = RECIPE) -> HipkitCLI:
    path = tmp_path / "toy.yaml"
    path.write_text(yaml.safe_dump(recipe))
    return HipkitCLI(args=["fit", "--config", str(path), "--run_name", run, *args])


def runs() -> Path:
    return Path(os.environ["HIPKIT_RUNS"])


def stage_dirs() -> set[str]:
    return {p.name for p in (runs() / ".stages").iterdir() if not p.name.startswith(".")}


def final_weights(run: str) -> dict[str, torch.Tensor]:
    return torch.load(runs() / run / "checkpoints" / "last.ckpt", weights_only=False)["state_dict"]


def assert_same_results(first: str, second: str) -> None:
    metrics = [json.loads((runs() / run / "test_metrics.json").read_text()) for run in (first, second)]
    assert metrics[0] == metrics[1]
    weights = [final_weights(run) for run in (first, second)]
    assert weights[0].keys() == weights[1].keys()
    assert all(torch.equal(weights[0][name], weights[1][name]) for name in weights[0])


def test_a_run_gives_the_same_result_whether_its_stages_were_trained_or_reused(tmp_path, capsys):
    fit(tmp_path, "trained")
    assert capsys.readouterr().out.count("training ->") == 2
    fit(tmp_path, "reused")
    assert capsys.readouterr().out.count("] reused ") == 2
    assert_same_results("trained", "reused")


def test_a_stage_does_not_depend_on_what_the_system_builds_before_it(tmp_path, monkeypatch):
    fit(tmp_path, "alone")
    alone = runs()
    monkeypatch.setenv("HIPKIT_RUNS", str(tmp_path / "other_runs"))
    fit(tmp_path, "after_extra", "--model.init_args.extra", json.dumps(STAGE))  # drawn before the stages
    assert stage_dirs() == {p.name for p in (alone / ".stages").iterdir() if not p.name.startswith(".")}
    for stage in stage_dirs():
        weights = [torch.load(root / ".stages" / stage / "weights.pt", weights_only=True) for root in (alone, runs())]
        assert all(torch.equal(weights[0][name], weights[1][name]) for name in weights[0]), stage


def stage_seeds() -> dict[str, int]:
    return {p.name: json.loads((p / "stage.json").read_text())["seed"] for p in (runs() / ".stages").iterdir() if not p.name.startswith(".")}


def test_the_evaluator_has_a_fixed_seed_and_other_stages_follow_stage_seed(tmp_path):
    fit(tmp_path, "seed0")
    first = stage_seeds()
    assert sorted(first.values()) == [0, 0]
    fit(tmp_path, "seed1", "--seed_everything", "1")  # the fgd stage is reused, the encoder trained with seed 1
    second = stage_seeds()
    assert len(second) == 3 and [s for name, s in second.items() if name not in first] == [1]
    assert next(name for name in second if name not in first).startswith("encoder-")
    fit(tmp_path, "seed2_stages0", "--seed_everything", "2", "--stage_seed", "0")  # both stages reused
    assert stage_seeds() == second
    own = json.loads(json.dumps(RECIPE))
    own["stages"]["fgd"]["seed"] = 3  # a stage's own seed, not a Trainer argument
    fit(tmp_path, "fgd_seed3", recipe=own)
    (new,) = set(stage_seeds()) - set(second)
    assert new.startswith("fgd-") and stage_seeds()[new] == 3
    old = next(name for name in first if name.startswith("fgd-"))
    trained = [torch.load(runs() / ".stages" / name / "weights.pt", weights_only=True) for name in (old, new)]
    assert not torch.equal(trained[0]["layer.weight"], trained[1]["layer.weight"])


def test_a_stage_seed_must_be_an_integer(tmp_path):
    bad = json.loads(json.dumps(RECIPE))
    bad["stages"]["encoder"]["seed"] = "one"
    with pytest.raises(ValueError, match="stages.encoder.seed must be an integer, got 'one'"):
        fit(tmp_path, "bad", recipe=bad)


def test_runs_are_deterministic_by_default_and_a_stage_keeps_its_own_setting_to_itself(tmp_path):
    loose_stage = json.loads(json.dumps(RECIPE))
    loose_stage["stages"]["encoder"]["deterministic"] = False
    fit(tmp_path, "loose_stage", recipe=loose_stage)
    assert torch.are_deterministic_algorithms_enabled()  # the system's default, back after the stage's False
    fit(tmp_path, "loose", "--trainer.deterministic", "false")
    assert not torch.are_deterministic_algorithms_enabled()


@pytest.mark.slow
def test_the_hip_recipe_gives_the_same_result_whether_its_stages_were_trained_or_reused(tmp_path):
    recipe = Path(__file__).resolve().parents[1] / "recipes" / "hip_full.yaml"
    for run in ("trained", "reused"):
        HipkitCLI(args=["fit", "--config", str(recipe), *tiny_args(tmp_path), "--trainer.limit_val_batches", "1",
                        "--run_name", run])
    assert_same_results("trained", "reused")
    evaluators = [json.loads((runs() / run / "evaluator.json").read_text()) for run in ("trained", "reused")]
    assert evaluators[0] == evaluators[1] and evaluators[0]["stage"].startswith("fgd-")
