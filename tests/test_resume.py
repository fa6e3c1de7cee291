"""A killed ``hipkit fit`` resumes exactly (``hipkit.resume``): at an epoch boundary the rerun takes the steps of
the uninterrupted run (same weights, same test metrics); a corrupt ``last.ckpt`` falls back to an intact one."""
import json
import os
from pathlib import Path

import pytest
import torch
import yaml
from seeded_toy import RECIPE

from hipkit.cli import main
from hipkit.resume import KEY


def fit(tmp_path: Path, run: str, epochs: int) -> None:
    recipe = tmp_path / "toy.yaml"
    recipe.write_text(yaml.safe_dump(RECIPE))
    main(["fit", "--config", str(recipe), "--run_name", run, "--trainer.max_epochs", str(epochs)])


def checkpoints(run: str) -> Path:
    return Path(os.environ["HIPKIT_RUNS"]) / run / "checkpoints"


def result(run: str) -> tuple[dict, dict]:
    """(test metrics, final weights) of a run."""
    metrics = json.loads((checkpoints(run).parent / "test_metrics.json").read_text())
    return metrics, torch.load(checkpoints(run) / "last.ckpt", weights_only=True)["state_dict"]


def same_weights(first: dict, second: dict) -> bool:
    return first.keys() == second.keys() and all(torch.equal(first[k], second[k]) for k in first)


def test_a_fit_killed_at_an_epoch_boundary_resumes_to_the_uninterrupted_result(tmp_path):
    """The toy's loader shuffles, so epochs 2-3 depend on torch's generator at their start; without the restored
    state (a checkpoint of the earlier format) the resumed run ends elsewhere."""
    fit(tmp_path, "whole", 4)
    fit(tmp_path, "resumed", 2)  # stopped right after epoch 1's checkpoint, as a kill -9 there would
    fit(tmp_path, "resumed", 4)
    whole, resumed = result("whole"), result("resumed")
    assert resumed[0] == whole[0] and same_weights(resumed[1], whole[1])
    fit(tmp_path, "old_format", 2)
    last = checkpoints("old_format") / "last.ckpt"
    checkpoint = torch.load(last, weights_only=True)
    assert set(checkpoint[KEY]) >= {"torch", "numpy", "python"}
    del checkpoint[KEY]
    torch.save(checkpoint, last)
    fit(tmp_path, "old_format", 4)  # still loads; resumes with the generators as seeded, not as they were
    assert not same_weights(result("old_format")[1], whole[1])


def test_a_corrupt_last_checkpoint_falls_back_to_the_newest_intact_one(tmp_path, capsys):
    fit(tmp_path, "run", 2)
    last = checkpoints("run") / "last.ckpt"
    last.write_bytes(last.read_bytes()[: last.stat().st_size // 2])  # a full disk cut it short
    capsys.readouterr()
    fit(tmp_path, "run", 3)
    out = capsys.readouterr().out
    assert f"[fit] {last} is unreadable (" in out and "resuming from epoch=1-step=8.ckpt instead" in out
    assert torch.load(last, weights_only=True)["global_step"] == 12


def test_a_corrupt_last_checkpoint_alone_is_one_clear_error(tmp_path, capsys):
    fit(tmp_path, "run", 1)
    last = checkpoints("run") / "last.ckpt"
    for other in checkpoints("run").glob("epoch=*.ckpt"):
        other.unlink()
    last.write_bytes(b"PK\x03\x04 cut short")
    with pytest.raises(SystemExit) as stop:
        fit(tmp_path, "run", 2)
    message = str(stop.value)
    assert message.startswith(f"hipkit fit: {last}: unreadable checkpoint (") and "delete it to restart" in message
    assert len(message.splitlines()) <= 2 and last.is_file()


@pytest.mark.slow
def test_the_hip_recipe_resumed_at_an_epoch_boundary_ends_as_the_uninterrupted_run(tmp_path):
    """hip_full shrunk (validation every epoch, dropout, the PD's random window pivots, shuffled windows): 3 epochs
    in one go and 1 + 2 resumed give the same weights and test metrics (about 100 s on 2 busy cores)."""
    from shrink import tiny_args

    recipe = Path(__file__).resolve().parents[1] / "recipes" / "hip_full.yaml"
    args = tiny_args(tmp_path)
    args[args.index("--trainer.max_steps") + 1] = "-1"
    for run, epochs in (("whole", 3), ("resumed", 1), ("resumed", 3)):
        main(["fit", "--config", str(recipe), *args, "--trainer.limit_val_batches", "1", "--run_name", run,
              "--trainer.max_epochs", str(epochs)])
    whole, resumed = result("whole"), result("resumed")
    assert resumed[0] == whole[0] and same_weights(resumed[1], whole[1])


def test_a_killed_stage_resumes_to_the_uninterrupted_stage(tmp_path, monkeypatch):
    """The toy's stages train on shuffled data, so a stage resumed without its generators would end elsewhere."""
    recipe = json.loads(json.dumps(RECIPE))
    recipe["stages"]["encoder"]["max_epochs"] = 4  # 4 steps per epoch: step 9 is in the third epoch
    path = tmp_path / "toy.yaml"
    path.write_text(yaml.safe_dump(recipe))

    def encoder_weights(runs: Path) -> dict:
        (folder,) = (runs / ".stages").glob("encoder-*")
        return torch.load(folder / "weights.pt", weights_only=True)

    monkeypatch.setenv("HIPKIT_RUNS", str(tmp_path / "whole"))
    main(["fit", "--config", str(path)])
    monkeypatch.setenv("HIPKIT_RUNS", str(tmp_path / "killed"))
    monkeypatch.setenv("TOY_FAIL_AT_STEP", "9")  # the fgd stage's 8 steps end before it: the encoder is killed
    with pytest.raises((KeyboardInterrupt, SystemExit)):
        main(["fit", "--config", str(path)])
    assert not list((tmp_path / "killed" / ".stages").glob("encoder-*/stage.json"))
    main(["fit", "--config", str(path)])
    assert same_weights(encoder_weights(tmp_path / "killed"), encoder_weights(tmp_path / "whole"))
