import importlib.util
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch
from scipy.special import erf

from hipkit.data.normalization import NormStats
from hipkit.metrics.speech_motion import SpeechMotionCorrelation, lagged_sums, speech_motion_sums
from hipkit.systems.evaluation import GestureEvaluation

FPS, SR = 15, 16000
RIGHT_ARM_Z = 12  # 141[12:15] = RightArm (Z, X, Y): rotating it swings the right wrist


def clicks_and_bursts(seconds: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """pose (T, 141) degrees, wave (S,): tone clicks at irregular times (0.35-1.2 s apart) in faint noise, and a
    right arm that swings 20 degrees back or forth around each click, so the wrist speed peaks at every onset."""
    rng = np.random.default_rng(seed)
    onsets = np.cumsum(rng.uniform(0.35, 1.2, size=int(seconds)))
    onsets = onsets[onsets < seconds - 0.5]
    wave = rng.normal(scale=1e-3, size=int(seconds * SR))
    click = np.sin(2 * np.pi * 220 * np.arange(1600) / SR) * np.exp(-np.arange(1600) / 400)
    for onset in onsets:
        wave[int(onset * SR) : int(onset * SR) + 1600] += click
    t = np.arange(int(seconds * FPS)) / FPS
    pose = np.zeros((len(t), 141))
    pose[:, RIGHT_ARM_Z] = sum((-1) ** k * 10 * (1 + erf((t - o) / 0.085)) for k, o in enumerate(onsets))
    return pose, wave


def scored(files: list[tuple[np.ndarray, np.ndarray]], **kwargs) -> SpeechMotionCorrelation:
    metric = SpeechMotionCorrelation(**kwargs)
    for pose, wave in files:
        metric.update(torch.from_numpy(pose)[None], torch.from_numpy(wave)[None])
    return metric


@pytest.fixture(scope="module")
def aligned() -> list[tuple[np.ndarray, np.ndarray]]:
    return [clicks_and_bursts(seconds, seed) for seed, seconds in enumerate((30.0, 20.0, 25.0))]


def test_bursts_on_onsets_peak_at_lag_0_with_high_corr(aligned):
    values = scored(aligned).compute()
    assert values["SpeechMotionCorr"] > 0.8
    assert values["SpeechMotionLag"] == 0.0


@pytest.mark.parametrize("frames", [3, -5, 12])
def test_delaying_the_motion_by_d_frames_moves_the_peak_to_plus_d(aligned, frames):
    shifted = [(np.roll(pose, frames, axis=0), wave) for pose, wave in aligned]  # motion[t - d]: late by d
    metric = scored(shifted)
    values = metric.compute()
    assert values["SpeechMotionLag"].item() == pytest.approx(frames / FPS)
    lags, corr = metric.cross_correlation()
    assert corr.max() > 0.8 and values["SpeechMotionCorr"] < 0.5 * corr.max()
    assert lags.tolist() == pytest.approx([k / FPS for k in range(-15, 16)])


def test_random_motion_has_no_correlation(aligned):
    rng = np.random.default_rng(7)
    files = [(np.cumsum(rng.normal(size=pose.shape), axis=0), wave) for pose, wave in aligned * 2]
    assert abs(scored(files).compute()["SpeechMotionCorr"]) < 0.15


def test_pooled_from_sums_weights_files_by_frames(aligned):
    (long_pose, long_wave), (short_pose, short_wave) = aligned[0], aligned[1]
    files = [(long_pose, long_wave), (np.roll(short_pose, 4, axis=0), short_wave)]  # corr ~0.98 and ~0.2
    singles = [scored([f]).compute()["SpeechMotionCorr"].item() for f in files]
    frames = [len(pose) for pose, _ in files]
    pooled = scored(files).compute()["SpeechMotionCorr"].item()
    assert pooled == pytest.approx(np.average(singles, weights=frames))
    assert abs(pooled - np.mean(singles)) > 0.05  # not the mean of per-file values


def test_ddp_style_merge_equals_one_pass(aligned):
    rng = np.random.default_rng(3)
    files = aligned + [(np.cumsum(rng.normal(size=(300, 141)), axis=0), rng.normal(size=20 * SR))]
    one_pass, first, second = scored(files), scored(files[:2]), scored(files[2:])
    for name in ("products", "pairs"):
        torch.testing.assert_close(getattr(first, name) + getattr(second, name), getattr(one_pass, name))
    first.merge_state(second)  # torchmetrics' reduction of the states, as across DDP processes
    for key, value in one_pass.compute().items():
        torch.testing.assert_close(first.compute()[key], value)


def test_lag_sign_convention_of_the_sums():
    audio = np.zeros(40)
    motion = np.zeros(40)
    audio[10], motion[13] = 1.0, 1.0  # motion 3 frames after the audio
    products, pairs = lagged_sums(audio, motion, 5)
    assert products.tolist() == [0.0] * 8 + [1.0] + [0.0] * 2  # lag +3 of -5..5
    assert pairs.tolist() == [40 - abs(k) for k in range(-5, 6)]


def test_static_pose_scores_zero_and_has_no_lag(aligned):
    _, wave = aligned[0]
    values = scored([(np.zeros((450, 141)), wave)]).compute()
    assert values["SpeechMotionCorr"] == 0.0 and math.isnan(values["SpeechMotionLag"])


def test_clear_errors():
    pose, wave = clicks_and_bursts(5.0, 0)
    with pytest.raises(ValueError, match="at least 31 frames"):
        speech_motion_sums(pose[:30], wave)
    with pytest.raises(ValueError, match="do not cover"):
        speech_motion_sums(pose, wave[: 2 * SR])
    with pytest.raises(ValueError, match=r"pose \(B, T, 141\) and audio \(B, S\)"):
        SpeechMotionCorrelation().update(torch.zeros(2, 75, 141), torch.zeros(1, 5 * SR))
    with pytest.raises(ValueError, match="before any update"), pytest.warns(UserWarning, match="before the ``update``"):
        SpeechMotionCorrelation().compute()


def identity_stats() -> NormStats:
    return NormStats(torch.zeros(141), torch.ones(141), torch.zeros(1), torch.ones(1), 0.0, 1.0, "global")


def test_gesture_evaluation_reports_both_values_in_test_only(aligned):
    pose, wave = aligned[0]
    batch = {"pose": torch.from_numpy(pose)[None].float(), "audio": torch.from_numpy(wave)[None].float(),
             "semantic": torch.zeros(1, len(pose))}
    for beat_align in (True, False):
        evaluation = GestureEvaluation(identity_stats(), ["jawOpen"], beat_align=beat_align)
        evaluation.update({"pose": batch["pose"]}, batch)
        values = evaluation.compute()
        assert ({"SpeechMotionCorr", "SpeechMotionLag"} <= set(values)) == beat_align
    assert values.keys() >= {"SRGR", "Diversity"}


def test_bench_quality_shift_sweep(aligned):
    path = Path(__file__).parents[2] / "benchmarks" / "bench_quality.py"
    spec = importlib.util.spec_from_file_location("bench_quality", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    batches = [{"pose": torch.from_numpy(p)[None].float(), "audio": torch.from_numpy(w)[None].float(),
                "semantic": torch.zeros(1, len(p))} for p, w in aligned]
    dm = SimpleNamespace(stats=identity_stats(), face_names=["jawOpen"], pose_fps=FPS, test_dataloader=lambda: batches)
    sweep = bench.shift_sweep(dm, lambda i, batch: {"pose": batch["pose"]}, [-0.6, 0.0, 0.2], "corrected")
    assert set(sweep) == {"BeatAlign", "SpeechMotionCorr", "SpeechMotionLag"}
    corr = sweep["SpeechMotionCorr"]
    assert corr[1] > 0.8 and max(corr[0], corr[2]) < 0.5
    assert sweep["SpeechMotionLag"] == pytest.approx([-0.6, 0.0, 0.2])
