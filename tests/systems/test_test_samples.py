"""A sampling system tested over K seeded samples per file: reproducible, mean/std of the per-sample evaluations,
SampleDiversity, every sample's per-file states; K = 1 as before; a deterministic system refuses K > 1."""
import pytest
import torch
from test_file_states import FACE_NAMES, NAMES, STATS, Scorer, prediction, run_test, track
from torch.utils.data import DataLoader

from hipkit.data.windows import WholeFiles
from hipkit.systems.base import sample_seed
from hipkit.systems.evaluation import GestureEvaluation

K = 3


class Sampler(Scorer):
    """Scorer's distortion plus noise from torch's global RNG on every call."""

    stochastic = True

    def test_step(self, batch: dict, batch_idx: int) -> dict:
        return self.predict_step(batch)

    def predict_step(self, batch: dict, batch_idx: int = 0) -> dict:
        out = prediction(batch)
        return {**out, "pose": out["pose"] + torch.randn_like(out["pose"])}


def loader() -> DataLoader:
    return DataLoader(WholeFiles([track(n, i) for i, n in enumerate(NAMES)]), batch_size=1)


def run_samples(samples: int, cls: type = Sampler):
    model = cls()
    model.test_samples, model.test_seed = samples, 7
    return model, run_test(model, loader())


@pytest.fixture(scope="module")
def sampled():
    return run_samples(K)


def hand_samples(model: Sampler) -> list[list[dict]]:
    """[k][file] outputs generated with the documented seeds."""
    outputs = []
    for k in range(K):
        row = []
        for index, batch in enumerate(loader()):
            torch.manual_seed(sample_seed(7, index, k))
            row.append(model.predict_step(batch))
        outputs.append(row)
    return outputs


def test_logged_mean_std_and_sample_diversity_follow_from_the_seeded_samples(sampled):
    model, logged = sampled
    outputs, files = hand_samples(model), list(loader())
    assert not torch.allclose(outputs[0][0]["pose"], outputs[1][0]["pose"])  # samples differ across k
    per_sample = []
    for row in outputs:
        evaluation = GestureEvaluation(STATS, FACE_NAMES, model.encoder)
        for out, batch in zip(row, files):
            evaluation.update(out, batch)
        per_sample.append(evaluation.compute())
    for name in per_sample[0]:
        values = torch.tensor([v[name] for v in per_sample], dtype=torch.float64)
        assert logged[f"test/{name}"] == pytest.approx(float(values.mean()), rel=1e-5, abs=1e-6), name
        assert logged[f"test/{name}_std"] == pytest.approx(float(values.std()), rel=1e-4, abs=1e-6), name
    spread, frames = 0.0, 0
    for i in range(len(files)):
        x = torch.stack([STATS.denormalize_pose(outputs[k][i]["pose"].double()) for k in range(K)])  # (K, 1, T, 141)
        spread += float((x - x.mean(0)).abs().sum()) / K
        frames += x.shape[2]
    assert logged["test/SampleDiversity"] == pytest.approx(spread / frames, rel=1e-6)
    # the per-file states hold every sample: all files give the logged means, one file the mean of its samples
    states = model.test_file_states
    assert len(states.samples) == K - 1 and all(set(s) == set(states.files) for s in states.samples)
    for key, value in states.values().items():
        assert value == pytest.approx(logged[key], rel=1e-6), key
    last = list(states.files)[-1]
    alone = []
    for k in range(K):
        evaluation = GestureEvaluation(STATS, FACE_NAMES, model.encoder)
        evaluation.update(outputs[k][-1], files[-1])
        alone.append(evaluation.compute()["SRGR"])
    assert states.value("test/SRGR", [last]) == pytest.approx(sum(alone) / K, rel=1e-12)
    assert set(model.evaluations) == {"test"}  # the sample evaluations are gone after the test


def test_seeded_samples_reproduce_across_two_tests(sampled):
    assert run_samples(K)[1] == sampled[1]


def test_one_sample_is_the_single_unseeded_pass_of_before():
    model, logged = run_samples(1)
    assert not any(key.endswith("_std") for key in logged) and "test/SampleDiversity" not in logged
    plain, plain_logged = run_samples(1, Scorer)
    assert set(logged) == set(plain_logged)
    first, second = Sampler(), Sampler()  # (Scorer seeds the RNG when built)
    torch.manual_seed(0)
    logged_first = run_test(first, loader())  # not seeded by the system: the global RNG's state decides
    torch.manual_seed(1)
    assert run_test(second, loader()) != logged_first


def test_a_deterministic_system_refuses_several_samples():
    with pytest.raises(ValueError, match=r"test_samples=2, but Scorer is deterministic \(stochastic = False\)"):
        run_samples(2, Scorer)
    with pytest.raises(ValueError, match="test_samples must be an integer >= 1, got 0"):
        run_samples(0)


def test_the_cli_refuses_several_samples_of_a_deterministic_system_before_training(tmp_path):
    from pathlib import Path

    from shrink import tiny_args

    from hipkit.lightning_cli import HipkitCLI

    recipe = Path(__file__).resolve().parents[2] / "recipes" / "hip_full.yaml"
    with pytest.raises(ValueError, match="test_samples=2, but HIP is deterministic"):
        HipkitCLI(args=["fit", "--config", str(recipe), *tiny_args(tmp_path), "--test_samples", "2"])


@pytest.mark.slow
def test_a2g_fit_tests_two_samples_and_generate_writes_seeded_samples(tmp_path):
    import json
    import os
    from pathlib import Path

    import numpy as np
    import soundfile as sf
    from shrink import tiny_args

    from hipkit.generate import generate
    from hipkit.lightning_cli import HipkitCLI

    recipe = Path(__file__).resolve().parents[2] / "recipes" / "a2g.yaml"
    HipkitCLI(args=["fit", "--config", str(recipe), *tiny_args(tmp_path, steps=1), "--trainer.limit_val_batches",
                    "1", "--trainer.limit_test_batches", "2", "--test_samples", "2",
                    "--model.init_args.audio_widths", "[8, 8]", "--model.init_args.motion_widths", "[8, 8]",
                    "--model.init_args.decoder_widths", "[8, 8]"])
    run = Path(os.environ["HIPKIT_RUNS"]) / "a2g"
    metrics = json.loads((run / "test_metrics.json").read_text())
    assert {"test/FGD", "test/FGD_std", "test/Diversity_std", "test/SampleDiversity"} <= set(metrics)
    assert metrics["test/SampleDiversity"] > 0 and "test_samples: 2" in (run / "config.yaml").read_text()
    speech = tmp_path / "speech.wav"
    sf.write(speech, 0.3 * np.sin(2 * np.pi * 180 * np.arange(2 * 16000) / 16000), 16000)
    ckpt = run / "checkpoints" / "last.ckpt"
    first = generate(ckpt, speech, tmp_path / "a", video=False, seed=3, num_samples=2)
    again = generate(ckpt, speech, tmp_path / "b", video=False, seed=3, num_samples=2)
    assert {first["npz_sample0"].name, first["npz_sample1"].name} == {"speech_sample0.npz", "speech_sample1.npz"}
    poses = [[np.load(paths[f"npz_sample{k}"])["pose141"] for k in range(2)] for paths in (first, again)]
    assert not np.allclose(poses[0][0], poses[0][1])
    np.testing.assert_array_equal(poses[0][0], poses[1][0])
    np.testing.assert_array_equal(poses[0][1], poses[1][1])
