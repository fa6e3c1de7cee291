import math

import numpy as np
import pytest
import torch

from hipkit.metrics import beat_align
from hipkit.metrics.beat_align import BeatAlign, beat_align_score
from hipkit.metrics.onsets import beat_align_onsets, gahr

FPS, SR = 15, 16000


def pose_with_speed_minima(frames: int, minima: list[int], columns: slice = slice(36, 39)) -> np.ndarray:
    """Pose whose forward-difference speed in ``columns`` is 1 + distance to the nearest minimum index."""
    k = np.arange(frames - 1)
    speed = 1.0 + np.abs(k[:, None] - np.array(minima)[None, :]).min(axis=1)
    pose = np.zeros((frames, 141))
    pose[1:, columns.start] = np.cumsum(speed)
    return pose


@pytest.fixture
def fixed_onsets(monkeypatch):
    """Replace audio onset detection by given times; record the waveform slice each call receives."""
    calls = []

    def install(times):
        def fake(wave, sr, mode):
            calls.append((len(wave), mode))
            return np.asarray(times, dtype=np.float64)

        monkeypatch.setattr(beat_align, "beat_align_onsets", fake)
        return calls

    return install


def test_minima_on_onsets_score_one_and_shift_scores_hand_value(fixed_onsets):
    frames = 20 * FPS
    minima = [150 + 15 * j for j in range(1, 9)]  # slice index 15 j -> time j seconds
    pose = pose_with_speed_minima(frames, minima)
    calls = fixed_onsets([float(j) for j in range(1, 9)])
    assert beat_align_score(pose, np.zeros(frames * SR // FPS), t_start=10) == 1.0
    assert calls[-1] == ((frames // FPS - 10) * SR, "official")  # audio sliced from 10 s
    fixed_onsets([j + 1 / FPS for j in range(1, 9)])
    expected = math.exp(-((1 / FPS) ** 2) / (2 * 0.3**2))
    assert beat_align_score(pose, np.zeros(frames * SR // FPS), t_start=10) == pytest.approx(expected)


def test_official_column_quirk_vs_corrected_wrists(fixed_onsets):
    frames = 30 * FPS
    pose = pose_with_speed_minima(frames, [150 + 15 * j for j in range(1, 12)], slice(36, 39))
    fixed_onsets([float(j) for j in range(1, 12)])
    wave = np.zeros(frames * SR // FPS)
    assert beat_align_score(pose, wave, mode="official") == 1.0  # 141[36:39] = RHandR2
    assert beat_align_score(pose, wave, mode="corrected") == 0.0  # wrists never move: no beats
    both = pose + pose_with_speed_minima(frames, [150 + 15 * j for j in range(1, 12)], slice(18, 21))
    assert beat_align_score(both, wave, mode="corrected") == pytest.approx(0.5)  # right wrist 1, left wrist 0


def test_click_track_official_times_are_scaled_by_16000_over_22050():
    wave = np.random.default_rng(0).normal(scale=1e-3, size=20 * SR).astype(np.float32)
    for second in np.arange(1.0, 19.0, 0.5):
        start = int(second * SR)
        wave[start : start + 400] += np.sin(np.arange(400) * 0.3).astype(np.float32)
    official = beat_align_onsets(wave, SR, "official")
    corrected = beat_align_onsets(wave, SR, "corrected")
    assert len(corrected) == 36 and len(official) == len(corrected)  # one onset per click
    np.testing.assert_allclose(official, corrected * SR / 22050)  # same frames, times x 0.726
    lead = np.arange(1.0, 19.0, 0.5) - corrected  # backtracked to the RMS minimum just before each click
    assert (lead > 0).all() and (lead < 0.25).all()


def test_gain_does_not_change_onsets():  # quirk Q6: the official code fed the std-scaled waveform
    rng = np.random.default_rng(1)
    wave = rng.normal(scale=1e-2, size=12 * SR).astype(np.float32)
    for second in np.sort(rng.uniform(0.5, 11.5, 20)):
        start = int(second * SR)
        wave[start : start + 800] += (rng.random() * np.sin(np.arange(800) * 0.2)).astype(np.float32)
    onsets = beat_align_onsets(wave, SR, "official")
    assert len(onsets) > 10
    np.testing.assert_array_equal(beat_align_onsets(wave / 0.0731, SR, "official"), onsets)


def test_gahr_edge_cases():
    assert gahr(np.array([]), np.array([1.0]), 0.3) == 0.0
    assert gahr(np.array([1.0]), np.array([]), 0.3) is None
    assert gahr(np.array([0.0, 5.0]), np.array([0.3, 4.4]), 0.3) == pytest.approx(
        (math.exp(-0.09 / 0.18) + math.exp(-0.36 / 0.18)) / 2
    )


def test_metric_averages_files_unweighted_and_merges(fixed_onsets):
    fixed_onsets([1.0, 2.0])
    short = pose_with_speed_minima(15 * 14, [165, 180])  # times 1, 2 -> 1.0
    long = pose_with_speed_minima(15 * 40, [165 + 1, 180 + 1])  # shifted one frame
    shifted = math.exp(-((1 / FPS) ** 2) / 0.18)
    a, b = BeatAlign(), BeatAlign()
    a.update(torch.from_numpy(short)[None], torch.zeros(1, 14 * SR))
    b.update(torch.from_numpy(long)[None], torch.zeros(1, 40 * SR))
    a.merge_state(b)
    assert a.compute().item() == pytest.approx((1.0 + shifted) / 2)
    weighted = BeatAlign(frame_weighted=True)
    weighted.update(torch.from_numpy(short)[None], torch.zeros(1, 14 * SR))
    weighted.update(torch.from_numpy(long)[None], torch.zeros(1, 40 * SR))
    scored = (14 * 15 - 1 - 150, 40 * 15 - 1 - 150)  # speed frames from 10 s to the end
    assert weighted.compute().item() == pytest.approx((scored[0] + shifted * scored[1]) / sum(scored))


@pytest.mark.filterwarnings("ignore:.*was called before the ``update``.*")
def test_bad_input_errors():
    with pytest.raises(ValueError, match=r"pose \(B, T, D\) and audio \(B, S\)"):
        BeatAlign().update(torch.zeros(1, 100, 141), torch.zeros(2, 1000))
    with pytest.raises(ValueError, match="exceed the pose width"):
        beat_align_score(np.zeros((100, 27)), np.zeros(16000))
    with pytest.raises(ValueError, match="pass a smaller t_start"):
        beat_align_score(np.zeros((100, 141)), np.zeros(100 * SR // FPS))
    with pytest.raises(ValueError, match="mode"):
        BeatAlign(mode="new")
    with pytest.raises(ValueError, match="no file with audio onsets"):
        BeatAlign().compute()
