"""Per-file metric states of a test: recorded in the test loop, recombined into the logged metrics, saved, loaded."""
import json
import os
from pathlib import Path

import lightning as L
import numpy as np
import pytest
import torch
from torch import nn
from torch.utils.data import DataLoader, IterableDataset

from hipkit.data.normalization import NormStats
from hipkit.data.windows import Track, WholeFiles
from hipkit.systems import file_states
from hipkit.systems.base import System
from hipkit.systems.evaluation import GestureEvaluation
from hipkit.systems.file_states import FileStates

FACE_NAMES = ["jawOpen", "mouthClose", "browInnerUp"]
STATS = NormStats(torch.zeros(141), torch.full((141,), 10.0), torch.zeros(3), torch.ones(3), 0.0, 1.0, "official")
NAMES = ["2_scott_0_1_1", "2_scott_0_2_2", "4_lawrence_0_3_3"]
SECONDS, FPS, SR = 12, 15, 16000  # BeatAlign starts at 10 s


class Encoder(nn.Module):
    """A fixed random projection of 34-frame windows to 4 features."""

    num_features = 4

    def __init__(self) -> None:
        super().__init__()
        self.proj = nn.Linear(34 * 141, 4)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.proj(x.flatten(1))


def track(name: str, seed: int) -> Track:
    rng = np.random.default_rng(seed)
    frames = SECONDS * FPS
    pose = np.cumsum(rng.normal(0, 0.3, (frames, 141)), axis=0).astype(np.float32)
    clicks = np.zeros(SECONDS * SR, np.float32)
    clicks[rng.integers(0, len(clicks), 40)] = 1.0
    return Track(name, {"pose": pose, "face": rng.normal(size=(frames, 3)).astype(np.float32),
                        "semantic": rng.random(frames).astype(np.float32)},
                 clicks + rng.normal(0, 0.01, len(clicks)).astype(np.float32), 0)


def prediction(batch: dict) -> dict:
    return {"pose": batch["pose"] + 0.5 * torch.sin(3 * batch["pose"]), "face": 0.8 * batch["face"]}


class Scorer(System):
    """Predicts a fixed distortion of the ground truth; its test evaluation is the shared GestureEvaluation."""

    def __init__(self) -> None:
        super().__init__()
        torch.manual_seed(0)
        self.encoder = Encoder()

    def setup(self, stage: str) -> None:
        self.evaluations = nn.ModuleDict({"test": GestureEvaluation(STATS, FACE_NAMES, self.encoder)})

    def test_step(self, batch: dict, batch_idx: int) -> dict:
        return prediction(batch)


def run_test(model: L.LightningModule, loader: DataLoader) -> dict[str, float]:
    trainer = L.Trainer(accelerator="cpu", logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False)
    return trainer.test(model, loader, verbose=False)[0]


def evaluate(model: Scorer, loader: DataLoader, picks: list[int]) -> dict[str, float]:
    """A fresh evaluation updated with the loader's files ``picks`` (repeats allowed), in that order."""
    evaluation = GestureEvaluation(STATS, FACE_NAMES, model.encoder)
    files = list(loader)
    for i in picks:
        evaluation.update(prediction(files[i]), files[i])
    return {f"test/{name}": value for name, value in evaluation.compute().items()}


@pytest.fixture(scope="module")
def tested():
    model, loader = Scorer(), DataLoader(WholeFiles([track(n, i) for i, n in enumerate(NAMES)]), batch_size=1)
    return model, loader, run_test(model, loader)


def test_all_files_recombine_exactly_into_the_logged_metrics(tested):
    model, _, logged = tested
    states = model.test_file_states
    assert list(states.files) == NAMES
    assert set(states.metrics) == {"test/FGD", "test/SRGR", "test/Diversity", "test/BeatAlign", "test/LAD", "test/FAD",
                                   "test/SpeechMotionCorr", "test/SpeechMotionLag"}
    assert states.metrics["test/FGD"] == {"kind": "fgd", "mode": "official"}
    assert states.metrics["test/SRGR"] == {"kind": "ratio"}
    assert states.metrics["test/SpeechMotionLag"] == {"kind": "speech_motion", "output": "SpeechMotionLag", "fps": 15.0}
    assert set(states.files[NAMES[0]]["test/SpeechMotionCorr"]) == {"products", "pairs"}
    recombined = states.values()
    for key, value in recombined.items():  # logged values went through float32 (LightningModule.log)
        assert torch.tensor(value, dtype=torch.float32).item() == logged[key], key
    assert set(states.metrics) <= set(logged)


def test_a_resample_is_the_metric_of_the_resampled_files(tested):
    model, loader, logged = tested
    states = model.test_file_states
    resample = [NAMES[0], NAMES[0], NAMES[2]]
    direct = evaluate(model, loader, [0, 0, 2])
    for key in states.metrics:
        assert states.value(key, resample) == pytest.approx(direct[key], rel=1e-12, abs=1e-15), key
    assert states.value("test/FGD", resample) != pytest.approx(logged["test/FGD"], rel=1e-3)
    assert states.value("test/SRGR", [NAMES[1]]) == pytest.approx(evaluate(model, loader, [1])["test/SRGR"])


def test_saved_file_loads_with_weights_only_and_round_trips(tested, tmp_path):
    states = tested[0].test_file_states
    file_states.write(tmp_path, states)
    raw = torch.load(tmp_path / file_states.FILE_NAME, weights_only=True)
    assert raw["format"] == 2 and list(raw["files"]) == NAMES and raw["samples"] == []
    assert raw["files"][NAMES[1]]["test/FGD"]["fake_outer"].shape == (4, 4)
    assert raw["files"][NAMES[1]]["test/FGD"]["fake_outer"].dtype == torch.float64
    loaded = FileStates.load(tmp_path / file_states.FILE_NAME)
    assert loaded.values() == states.values()
    torch.save({key: value for key, value in raw.items() if key != "samples"} | {"format": 1},
               tmp_path / file_states.FILE_NAME)  # format 1 (before several samples per file) still loads
    assert FileStates.load(tmp_path / file_states.FILE_NAME).values() == states.values()
    file_states.write(tmp_path, None)  # a later test without per-file states leaves no stale file
    assert not (tmp_path / file_states.FILE_NAME).exists()


def test_unusable_files_are_reported_with_the_path(tmp_path):
    path = tmp_path / file_states.FILE_NAME
    torch.save({"format": 0}, path)
    with pytest.raises(ValueError, match=f"{path}: expected a dict with format 1 or 2, got 0"):
        FileStates.load(path)
    one = {"test/x": {"numerator": torch.ones(()), "denominator": torch.ones(())}}
    torch.save({"format": 2, "metrics": {"test/x": {"kind": "ratio"}}, "files": {"a": one, "b": one},
                "samples": [{"a": one}]}, path)
    with pytest.raises(ValueError, match=r"samples\[0\]: expected the files of 'files' \(2\)"):
        FileStates.load(path)
    torch.save({"format": 1, "metrics": {"test/x": {"kind": "ratio"}}, "files": {"a": {"test/y": {}}}}, path)
    with pytest.raises(ValueError, match=r"files.a.test/y: expected tensors of a metric listed in metrics"):
        FileStates.load(path)
    path.write_text("not a torch file")
    with pytest.raises(ValueError, match="cannot read per-file states"):
        FileStates.load(path)


class Stream(IterableDataset):
    def __iter__(self):
        yield from range(3)


def test_files_are_named_by_the_dataset_and_batches_of_several_files_keep_none():
    tracks = WholeFiles([track(n, i) for i, n in enumerate(NAMES)])
    assert file_states.batch_files(DataLoader(tracks, batch_size=1)) == list(enumerate(NAMES))
    assert file_states.batch_files(DataLoader(tracks, batch_size=2)) is None
    torch.manual_seed(0)  # two passes of a shuffled order differ (p = 1/10! otherwise): names would not match
    assert file_states.batch_files(DataLoader(list(range(10)), batch_size=1, shuffle=True)) is None
    assert file_states.batch_files(DataLoader([{"x": 1}, {"x": 2}], batch_size=None)) == [(0, "item0"), (1, "item1")]
    assert file_states.batch_files(DataLoader(Stream(), batch_size=1)) is None
    assert file_states.batch_files([DataLoader(tracks, batch_size=1)] * 2) is None  # several test loaders


def test_a_test_in_batches_of_two_files_keeps_no_states_and_the_same_metrics(tested):
    model, loader, logged = tested
    pairs = Scorer()
    pairs.encoder.load_state_dict(model.encoder.state_dict())
    paired = run_test(pairs, DataLoader(loader.dataset, batch_size=2))  # equal lengths: files stack to B = 2
    assert pairs.test_file_states is None
    assert paired == pytest.approx(logged, rel=1e-6)


@pytest.mark.slow
def test_fit_writes_the_states_next_to_test_metrics(tmp_path):
    from shrink import tiny_args

    from hipkit.lightning_cli import HipkitCLI

    recipe = Path(__file__).resolve().parents[2] / "recipes" / "hip_full.yaml"
    HipkitCLI(args=["fit", "--config", str(recipe), *tiny_args(tmp_path), "--trainer.limit_val_batches", "1"])
    folder = Path(os.environ["HIPKIT_RUNS"]) / "hip_full"
    logged = json.loads((folder / "test_metrics.json").read_text())
    states = FileStates.load(folder / file_states.FILE_NAME)
    assert len(states.files) >= 2 and {"test/FGD", "test/SRGR", "test/BeatAlign", "test/LAD"} <= set(states.metrics)
    for key, value in states.values().items():
        assert torch.tensor(value, dtype=torch.float32).item() == logged[key], key


@pytest.mark.slow
def test_ddp_gathers_every_file_once(tmp_path):
    """Two CPU processes score two files each; rank 0 saves all four, and they give the synced metrics."""
    import subprocess
    import sys

    from shrink import tiny_args

    recipe = Path(__file__).resolve().parents[2] / "recipes" / "hip_full.yaml"
    env = {**os.environ, "WANDB_MODE": "disabled", "HIPKIT_RUNS": str(tmp_path / "runs")}
    done = subprocess.run([sys.executable, "-m", "hipkit", "fit", "--config", str(recipe), *tiny_args(tmp_path),
                           "--trainer.limit_val_batches", "1", "--run_name", "ddp", "--trainer.strategy", "ddp",
                           "--trainer.devices", "2", "--trainer.accelerator", "cpu"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    folder = tmp_path / "runs" / "ddp"
    logged = json.loads((folder / "test_metrics.json").read_text())
    states = FileStates.load(folder / file_states.FILE_NAME)
    assert len(states.files) == 4  # the tiny corpus' test split, each file once
    for key, value in states.values().items():  # the ranks' sums were added in another order
        assert value == pytest.approx(logged[key], rel=1e-5), key
