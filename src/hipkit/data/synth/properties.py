"""Model-free measures of what an embedded corpus' motion owes to its speech (the oracles of the corpus tests and of
``benchmarks/bench_corpus.py``). Each works on one take's files: BVH at 120 fps, 16 kHz WAV, TextGrid.

- ``speech_pause_speed_ratio``: mean rotation speed of the dominant arm (Arm, ForeArm, Hand channels, deg/s) inside
  words over that in the pauses; about 1 when the arms move as much in pauses as while speaking.
- ``energy_correlation``: Pearson correlation of that arm speed with the audio's RMS energy, both smoothed by a
  Gaussian of 1 s (3 s trimmed at each end against edge effects); ``audio`` may be another take's.
- ``phase_oracle``: a ridge regression from windowed audio features (librosa onset strength and RMS at 15 fps,
  +-1 s of context around a 33-frame window) to the dominant forearm's flexion velocity over that window, trained
  on some takes and applied to others; the window's phase parameters (the PD's FFT definitions: amplitude A and
  power-weighted frequency F over the non-DC bins, phase S of the dominant bin at the window centre) of the real and
  the predicted windows are compared: correlation of A, correlation of F, and the amplitude-weighted phase
  concordance mean(A cos 2 pi (S_pred - S)) / mean(A) with S_pred read at the real window's dominant bin (1:
  locked, 0: unrelated). Run once with each take's own audio and once with another take's.
- ``choice_share``: the share of the dominant arm's rotation variance that the speech does not determine: the mean
  over frames of the variance across motion redraws of one speech timeline, over the variance of all frames;
  ``redraw_phase_concordance``: the phase concordance (as above) between two such redraws, the ceiling of any
  predictor of S from the speech.
"""
from __future__ import annotations

import re
from pathlib import Path

import librosa
import numpy as np
import soundfile

from hipkit.data.bvh import read_bvh
from hipkit.data.skeleton import JOINT_INDEX, ROTATION_COLUMN

FPS = 120
POSE_FPS = 15
WINDOW = 33  # frames at 15 fps, the PD's window
CONTEXT = 15  # audio frames on each side of a window
ARM_PARTS = ("Arm", "ForeArm", "Hand")


def arm_columns(side: str) -> np.ndarray:
    """(9,) BVH channel columns of the rotations of ``side``'s Arm, ForeArm and Hand."""
    return np.concatenate([ROTATION_COLUMN[JOINT_INDEX[side + part]] + np.arange(3) for part in ARM_PARTS])


def read_words(path: Path) -> list[tuple[float, float, str]]:
    """(start, end, word) of every interval of a hipkit-written TextGrid's word tier ("" for pauses)."""
    intervals = re.findall(r'xmin = ([\d.]+) \n\s+xmax = ([\d.]+) \n\s+text = "(.*)"', path.read_text())
    return [(float(a), float(b), word) for a, b, word in intervals]


def arm_speed(motion: np.ndarray, side: str) -> np.ndarray:
    """(F - 1,) rotation speed in deg/s of ``side``'s arm from (F, 228) channel rows at 120 fps."""
    return np.linalg.norm(np.diff(motion[:, arm_columns(side)], axis=0), axis=1) * FPS


def speech_pause_speed_ratio(speed: np.ndarray, words: list[tuple[float, float, str]]) -> float:
    """Mean of ``speed`` (F - 1,) inside words over its mean in pauses."""
    t = (np.arange(len(speed)) + 0.5) / FPS
    inside = np.zeros(len(speed), bool)
    for start, end, word in words:
        if word:
            inside |= (t >= start) & (t < end)
    return float(speed[inside].mean() / speed[~inside].mean())


def _smooth(x: np.ndarray, seconds: float, rate: float) -> np.ndarray:
    offsets = np.arange(-3 * seconds, 3 * seconds, 1 / rate)
    kernel = np.exp(-0.5 * (offsets / seconds) ** 2)
    return np.convolve(x, kernel / kernel.sum(), mode="same")


def rms_energy(audio: np.ndarray, rate: int, frames: int, fps: float) -> np.ndarray:
    """(frames,) RMS of ``audio`` over each frame of ``fps``, zero past the audio's end."""
    hop = int(round(rate / fps))
    energy = np.sqrt(np.convolve(audio**2, np.ones(hop) / hop, mode="same")[::hop])[:frames]
    return np.pad(energy, (0, frames - len(energy)))


def energy_correlation(speed: np.ndarray, audio: np.ndarray, rate: int, smoothing: float = 1.0) -> float:
    """Correlation of the smoothed arm ``speed`` (120 fps) with the smoothed RMS energy of ``audio``."""
    energy = rms_energy(audio, rate, len(speed), FPS)
    trim = slice(int(3 * smoothing * FPS), -int(3 * smoothing * FPS))
    return float(np.corrcoef(_smooth(speed, smoothing, FPS)[trim], _smooth(energy, smoothing, FPS)[trim])[0, 1])


def audio_features(audio: np.ndarray, rate: int, frames: int) -> np.ndarray:
    """(frames, 2) onset strength and RMS at 15 fps, each standardised over the take."""
    hop = rate // POSE_FPS
    onset = librosa.onset.onset_strength(y=audio, sr=rate, hop_length=hop // 4)[::4]
    rms = librosa.feature.rms(y=audio, hop_length=hop)[0]
    columns = [np.pad(x, (0, max(0, frames - len(x))))[:frames] for x in (onset, rms)]
    features = np.stack(columns, axis=1)
    return (features - features.mean(0)) / (features.std(0) + 1e-9)


def forearm_velocity(motion: np.ndarray, side: str) -> np.ndarray:
    """(F / 8,) flexion velocity (deg per 15 fps frame) of ``side``'s forearm, every 8th row of 120 fps motion."""
    return np.gradient(motion[::FPS // POSE_FPS, ROTATION_COLUMN[JOINT_INDEX[side + "ForeArm"]] + 2])


def _windows(x: np.ndarray) -> np.ndarray:
    return np.stack([x[c:c + WINDOW] for c in range(len(x) - WINDOW + 1)])


def _contexts(features: np.ndarray) -> np.ndarray:
    padded = np.pad(features, ((CONTEXT, CONTEXT), (0, 0)))
    return np.stack([padded[c:c + WINDOW + 2 * CONTEXT].reshape(-1) for c in range(len(features) - WINDOW + 1)])


def phase_parameters(windows: np.ndarray, bins: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    """(A, F in Hz, S in cycles, dominant bin) of (N, 33) windows; S is read at ``bins`` (N,) when given."""
    q = np.fft.rfft(windows - windows.mean(1, keepdims=True), axis=1)[:, 1:]
    power = np.abs(q) ** 2
    j = np.arange(1, q.shape[1] + 1)
    bins = np.argmax(power, axis=1) if bins is None else bins
    centre = np.exp(2j * np.pi * (bins + 1) * (WINDOW // 2) / WINDOW)
    phase = np.angle(q[np.arange(len(q)), bins] * centre) / (2 * np.pi)
    amplitude = 2 * np.sqrt(power.sum(1)) / WINDOW
    frequency = (j * power).sum(1) / np.maximum(power.sum(1), 1e-12) * POSE_FPS / WINDOW
    return amplitude, frequency, phase, bins


def phase_oracle(train: list[tuple[np.ndarray, np.ndarray]], test: list[tuple[np.ndarray, np.ndarray]],
                 ridge: float = 0.1) -> dict[str, float]:
    """Fit on ``train`` (velocity (T,), audio features (T, 2)) pairs, score on ``test`` pairs:
    {"A": corr, "F": corr, "S": phase concordance}."""
    x = np.concatenate([_contexts(f) for _, f in train])
    y = np.concatenate([_windows(v) for v, _ in train])
    mean, std, y_mean = x.mean(0), x.std(0) + 1e-9, y.mean(0)
    xn = (x - mean) / std
    weights = np.linalg.solve(xn.T @ xn + ridge * len(x) * np.eye(x.shape[1]), xn.T @ (y - y_mean))
    real = np.concatenate([_windows(v) for v, _ in test])
    predicted = np.concatenate([((_contexts(f) - mean) / std) @ weights + y_mean for _, f in test])
    amplitude, frequency, phase, bins = phase_parameters(real)
    amplitude_p, frequency_p, phase_p, _ = phase_parameters(predicted, bins)
    return {"A": float(np.corrcoef(amplitude, amplitude_p)[0, 1]),
            "F": float(np.corrcoef(frequency, frequency_p)[0, 1]),
            "S": float((amplitude * np.cos(2 * np.pi * (phase_p - phase))).sum() / amplitude.sum())}


def choice_share(redraws: np.ndarray, side: str) -> float:
    """Share of the arm's rotation variance left free by the speech, from (D, F, 228) redraws of one take."""
    arm = redraws[:, :, arm_columns(side)]
    return float(arm.var(axis=0).mean() / arm.reshape(-1, arm.shape[-1]).var(axis=0).mean())


def redraw_phase_concordance(redraws: np.ndarray, side: str) -> float:
    """Phase concordance of the forearm windows of the first two of (D, F, 228) redraws of one take's speech."""
    first, second = (_windows(forearm_velocity(rows, side)) for rows in redraws[:2])
    amplitude, _, phase, bins = phase_parameters(first)
    return float((amplitude * np.cos(2 * np.pi * (phase_parameters(second, bins)[2] - phase))).sum() / amplitude.sum())


def read_take(base: Path) -> tuple[np.ndarray, np.ndarray, int, list[tuple[float, float, str]]]:
    """(motion (F, 228), audio, sample rate, words) of the take ``base`` (a path without suffix)."""
    audio, rate = soundfile.read(base.with_suffix(".wav"))
    return read_bvh(base.with_suffix(".bvh")).motion, audio, rate, read_words(base.with_suffix(".TextGrid"))
