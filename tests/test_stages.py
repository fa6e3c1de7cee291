"""hipkit fit: stages trained once and reused by content hash, frozen in the system, resumable runs."""
import csv
import json
import os

import pytest
import torch
import yaml

from hipkit.lightning_cli import HipkitCLI

RECIPE = {
    "seed_everything": 0,
    "trainer": {"max_epochs": 2, "enable_progress_bar": False, "enable_model_summary": False},
    "model": {"class_path": "toy_system.ToySystem",
              "init_args": {"encoder": {"class_path": "toy_system.ToyStage", "init_args": {"width": 4}}}},
    "data": {"class_path": "toy_system.ToyData", "init_args": {"width": 4}},
    "stages": {"encoder": {"max_epochs": 3, "enable_progress_bar": False}},
}


def fit(tmp_path, name="toy", **overrides):
    recipe = json.loads(json.dumps(RECIPE))
    for dotted, value in overrides.items():
        *parents, last = dotted.split(".")
        node = recipe
        for key in parents:
            node = node[key]
        node[last] = value
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(recipe))
    return HipkitCLI(args=["fit", "--config", str(path)])


def stage_dirs(tmp_path):
    return sorted(p.name for p in (tmp_path / "runs" / ".stages").iterdir() if not p.name.startswith("."))


def test_stage_is_trained_once_reused_and_frozen(tmp_path, capsys):
    cli = fit(tmp_path)
    out = capsys.readouterr().out
    assert "[stage encoder] training" in out and "test/mse" in out
    (stage,) = stage_dirs(tmp_path)
    weights = torch.load(tmp_path / "runs" / ".stages" / stage / "weights.pt", weights_only=True)
    # the system trained its head but left the frozen stage exactly as the stage cache has it
    assert torch.equal(cli.model.encoder.layer.weight, weights["layer.weight"])
    record = json.loads((tmp_path / "runs" / ".stages" / stage / "stage.json").read_text())
    assert record["name"] == "encoder" and record["threads"] == torch.get_num_threads()
    assert not any(p.requires_grad for p in cli.model.encoder.parameters())
    metrics = json.loads((tmp_path / "runs" / "toy" / "test_metrics.json").read_text())
    assert set(metrics) == {"test/mse"}
    assert (tmp_path / "runs" / "toy" / "checkpoints" / "last.ckpt").is_file()
    assert (tmp_path / "runs" / "toy" / "metrics.csv").is_file()

    fit(tmp_path, name="other_recipe", **{"model.init_args.lr": 0.01})  # system-only change
    assert "[stage encoder] reused" in capsys.readouterr().out
    assert stage_dirs(tmp_path) == [stage]

    fit(tmp_path, name="third", **{"stages.encoder.max_epochs": 4})  # stage setting changed
    assert "[stage encoder] training" in capsys.readouterr().out
    assert len(stage_dirs(tmp_path)) == 2


def test_changed_audio_encoder_settings_retrain_the_stage(tmp_path, capsys, monkeypatch):
    import toy_system

    class Encoder:
        hop = 160

        def settings(self):
            return {"hop": self.hop}

    monkeypatch.setattr(toy_system.ToyData, "audio_encoder", Encoder(), raising=False)
    fit(tmp_path)
    fit(tmp_path, name="same")
    assert "[stage encoder] reused" in capsys.readouterr().out
    monkeypatch.setattr(Encoder, "hop", 320)  # e.g. a new hipkit default: same config, other features
    fit(tmp_path, name="other_features")
    assert "[stage encoder] training" in capsys.readouterr().out and len(stage_dirs(tmp_path)) == 2


def test_killed_stage_resumes_from_its_last_checkpoint(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("TOY_FAIL_AT_STEP", "9")  # 4 steps per epoch: killed in the third epoch
    with pytest.raises((KeyboardInterrupt, SystemExit)):
        fit(tmp_path)
    capsys.readouterr()
    (stage,) = stage_dirs(tmp_path)
    folder = tmp_path / "runs" / ".stages" / stage
    assert (folder / "last.ckpt").is_file() and not (folder / "stage.json").exists()
    fit(tmp_path)
    out = capsys.readouterr().out
    assert "(resuming)" in out and (folder / "stage.json").is_file()
    assert torch.load(folder / "last.ckpt", weights_only=False)["global_step"] == 12
    with (folder / "metrics.csv").open(newline="") as file:  # the epochs before the kill are still logged
        assert [row["epoch"] for row in csv.DictReader(file) if row["train/loss"]] == ["0", "1", "2"]


def test_rerun_of_a_finished_run_resumes_instead_of_restarting(tmp_path, capsys):
    fit(tmp_path)
    capsys.readouterr()
    checkpoint = tmp_path / "runs" / "toy" / "checkpoints" / "last.ckpt"
    before = os.path.getmtime(checkpoint)
    fit(tmp_path)
    out = capsys.readouterr().out
    assert "[fit] resuming from" in out
    assert torch.load(checkpoint, weights_only=False)["global_step"] == 8
    assert os.path.getmtime(checkpoint) >= before


def test_a_stage_lock_makes_a_concurrent_run_wait(tmp_path):
    """Two runs needing one stage (hipkit ablate --jobs): the second waits until the first has released the lock."""
    import threading
    import time

    from hipkit.stages import _exclusive

    lock, order = tmp_path / "pd-0.lock", []

    def second() -> None:
        with _exclusive(lock):
            order.append("second")

    with _exclusive(lock):
        waiting = threading.Thread(target=second)
        waiting.start()
        time.sleep(0.3)
        order.append("first done")
    waiting.join(5)
    assert order == ["first done", "second"]
