"""``runs/<run>/evaluator.json``: which FGD autoencoder scored a run (a cached stage, official weights or a
checkpoint's), with the SHA-256 of its file and of its weights."""
import copy
import hashlib
import json
import os
from pathlib import Path

import pytest
import torch
import yaml
from seeded_toy import RECIPE
from toy_system import ToyStage

from hipkit.lightning_cli import EVALUATOR_FILE, HipkitCLI, weights_sha256


@pytest.fixture(autouse=True)
def _torch_flags_restored():
    """A Trainer's ``deterministic`` setting is process-wide: leave it as found for the other tests."""
    before = torch.are_deterministic_algorithms_enabled()
    yield
    torch.use_deterministic_algorithms(before)


def cli(tmp_path: Path, command: str, run: str, *args: str, recipe: dict = RECIPE) -> HipkitCLI:
    path = tmp_path / "toy.yaml"
    path.write_text(yaml.safe_dump(recipe))
    return HipkitCLI(args=[command, "--config", str(path), "--run_name", run, *args])


def evaluator(run: str) -> dict:
    return json.loads((Path(os.environ["HIPKIT_RUNS"]) / run / EVALUATOR_FILE).read_text())


def sha256(path: Path | str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def test_a_fit_names_its_evaluator_stage_and_every_seed_shares_it(tmp_path):
    fitted = cli(tmp_path, "fit", "seed0")
    record = evaluator("seed0")
    folder = Path(os.environ["HIPKIT_RUNS"]) / ".stages" / record["stage"]
    assert record["source"] == "stage" and record["stage"] == f"fgd-{record['key']}" and folder.is_dir()
    assert record["file"] == str(folder / "weights.pt") and record["file_sha256"] == sha256(folder / "weights.pt")
    assert record["weights_sha256"] == weights_sha256(fitted.model.toy_fgd)
    cli(tmp_path, "fit", "seed1", "--seed_everything", "1")
    assert evaluator("seed1") == record


def test_a_checkpoint_and_official_weights_are_named_as_sources(tmp_path):
    cli(tmp_path, "fit", "fitted")
    checkpoint = Path(os.environ["HIPKIT_RUNS"]) / "fitted" / "checkpoints" / "last.ckpt"
    cli(tmp_path, "test", "retested", "--ckpt_path", str(checkpoint))
    retested = evaluator("retested")
    assert (retested["source"], retested["stage"], retested["key"]) == ("checkpoint", None, None)
    assert retested["file"] == str(checkpoint) and retested["file_sha256"] == sha256(checkpoint)
    assert retested["weights_sha256"] == evaluator("fitted")["weights_sha256"]  # the same weights, another file

    weights = tmp_path / "released.pt"
    torch.save(ToyStage().state_dict(), weights)
    cli(tmp_path, "fit", "official", "--model.init_args.fgd_weights", str(weights))
    official = evaluator("official")
    assert (official["source"], official["stage"], official["file"]) == ("official", None, str(weights))
    assert official["file_sha256"] == sha256(weights)
    loaded = ToyStage()
    loaded.load_state_dict(torch.load(weights, weights_only=True))
    assert official["weights_sha256"] == weights_sha256(loaded) != retested["weights_sha256"]


def test_a_system_without_an_fgd_stage_writes_no_evaluator(tmp_path):
    recipe = {**RECIPE, "model": {"class_path": "toy_system.ToySystem",
                                  "init_args": {"encoder": RECIPE["model"]["init_args"]["encoder"]}},
              "stages": {"encoder": RECIPE["stages"]["encoder"]}}
    cli(tmp_path, "fit", "no_fgd", recipe=recipe)
    assert not (Path(os.environ["HIPKIT_RUNS"]) / "no_fgd" / EVALUATOR_FILE).exists()


def test_weights_sha256_covers_buffers_and_not_the_module_object():
    norm = torch.nn.BatchNorm1d(3)
    digest = weights_sha256(norm)
    assert weights_sha256(copy.deepcopy(norm)) == digest
    norm.running_mean += 1
    assert weights_sha256(norm) != digest
