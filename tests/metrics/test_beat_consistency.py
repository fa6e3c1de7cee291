import numpy as np
import pytest
import torch

from hipkit.metrics import beat_consistency
from hipkit.metrics.beat_consistency import BeatConsistency, beat_consistency_score, normalised_joint_speed

FPS, SR = 30, 16000


def designed_speed(frames: int, minimum: float, head_value: float) -> np.ndarray:
    """(T, 55) speeds: constant 1 (no minima) except joint 3 = minimum + 0.1·distance to frames {80, 105};
    frames 20 and 45 (where the official code wrongly checks the threshold) are set to ``head_value``."""
    speed = np.ones((frames, 55))
    t = np.arange(frames)
    speed[:, 3] = minimum + 0.1 * np.minimum(np.abs(t - 80), np.abs(t - 105))
    speed[[20, 45], 3] = head_value
    return speed


@pytest.fixture
def patched(monkeypatch):
    calls = []

    def install(speed):
        monkeypatch.setattr(beat_consistency, "normalised_joint_speed", lambda joints, fps, mean: speed)
        monkeypatch.setattr(
            beat_consistency, "consistency_onsets", lambda wave, sr: calls.append(len(wave)) or np.array([20, 45]) / FPS
        )
        return calls

    return install


def score(mode: str, threshold: float = 0.3, frames: int = 300) -> float:
    return beat_consistency_score(
        np.zeros((frames, 55, 3)), np.zeros(frames * SR // FPS), np.ones(55), threshold=threshold, mode=mode
    )


def test_threshold_mask_offset_quirk(patched):
    calls = patched(designed_speed(300, minimum=0.5, head_value=0.1))
    assert score("corrected") == pytest.approx(1 / 13)  # joint 3 aligned exactly, 12 joints without beats
    assert score("official") == 0.0  # mask read 60 frames early (0.1 < 0.3): beats dropped
    assert calls[-1] == int(240 / FPS * SR) - 2 * SR  # audio from 2 s to (T - 60) / 30 s


def test_threshold_value(patched):
    patched(designed_speed(300, minimum=0.2, head_value=0.2))
    assert score("corrected", threshold=0.3) == 0.0
    assert score("corrected", threshold=0.1) == pytest.approx(1 / 13)


def test_weighted_by_trimmed_length_and_merge(patched):
    patched(designed_speed(400, minimum=0.5, head_value=0.5))
    a, b = BeatConsistency(np.ones(55), mode="corrected"), BeatConsistency(np.ones(55), mode="corrected")
    a.update(torch.zeros(1, 400, 55, 3), torch.zeros(1, 400 * SR // FPS))
    patched(np.ones((300, 55)))  # no beats at all -> 0
    b.update(torch.zeros(1, 300, 55, 3), torch.zeros(1, 300 * SR // FPS))
    a.merge_state(b)
    assert a.compute().item() == pytest.approx((1 / 13 * 280 + 0 * 180) / 460)


def test_normalised_speed_hand_values():
    t = np.arange(5, dtype=np.float64)
    joints = np.zeros((5, 2, 3))
    joints[:, 0, 0] = 0.1 * t  # 0.1 m per frame at 30 fps = 3 m/s
    joints[:, 1, 1] = t**2 / 30  # central: 2t/30·30 = 2t; ends one-sided: 1, (16-9)/30·30 = 7
    speed = normalised_joint_speed(joints, FPS, np.array([1.5, 1.0]))
    np.testing.assert_allclose(speed[:, 0], 2.0)
    np.testing.assert_allclose(speed[:, 1], [1.0, 2.0, 4.0, 6.0, 7.0])


def test_bad_input_errors():
    with pytest.raises(ValueError, match=r"mean_speed \(J,\)"):
        beat_consistency_score(np.zeros((300, 55, 3)), np.zeros(160000), np.ones(54))
    with pytest.raises(ValueError, match="more than 134 frames"):
        beat_consistency_score(np.zeros((130, 55, 3)), np.zeros(160000), np.ones(55))
    with pytest.raises(ValueError, match=r"joints \(B, T, J, 3\)"):
        BeatConsistency(np.ones(55)).update(torch.zeros(1, 300, 165), torch.zeros(1, 16000))
