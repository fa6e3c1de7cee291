"""Audio onsets and motion beats for BeatAlign / BeatConsistency (metrics.md sections 6-7), plus GAHR."""
from __future__ import annotations

import warnings

import librosa
import numpy as np
from scipy.signal import argrelextrema

LIBROSA_DEFAULT_SR = 22050  # what librosa assumes when ``sr`` is not passed
HOP = 512


def beat_align_onsets(wave: np.ndarray, sr: int = 16000, mode: str = "official") -> np.ndarray:
    """BEAT v1 audio beats of ``wave`` (S,) in seconds from its first sample: RMS-backtracked onsets.

    ``official`` reproduces BEAT's code under librosa 0.8.0 numerics with librosa ≥ 0.10: the onset envelope is
    ``onset_strength(sr=sr, fmax=11025.0, pad_mode="reflect")`` (0.8.0's mel fmax and reflect padding), peaks are
    picked with ``onset_detect(onset_envelope=…)`` *without* ``sr`` (windows sized for 22050 Hz), the RMS comes from
    a reflect-padded STFT, and frames become times with the default sr 22050 (quirk Q4: times × 16000/22050 on
    16 kHz audio). ``corrected`` passes ``sr`` to peak picking and ``frames_to_time`` and uses fmax = sr/2.
    """
    if wave.ndim != 1:
        raise ValueError(f"expected a mono waveform (S,), got shape {wave.shape}")
    y = np.asarray(wave, dtype=np.float32)
    official = mode == "official"
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Empty filters detected")  # fmax 11025 > Nyquist of 16 kHz
        envelope = librosa.onset.onset_strength(
            y=y, sr=sr, fmax=11025.0 if official else sr / 2, pad_mode="reflect"
        )
    peak_sr = LIBROSA_DEFAULT_SR if official else sr
    onsets = librosa.onset.onset_detect(onset_envelope=envelope, sr=peak_sr, hop_length=HOP, backtrack=False)
    rms = librosa.feature.rms(S=np.abs(librosa.stft(y=y, hop_length=HOP, pad_mode="reflect")))[0]
    onsets = librosa.onset.onset_backtrack(onsets, rms)
    return librosa.frames_to_time(onsets, sr=peak_sr, hop_length=HOP)


def consistency_onsets(wave: np.ndarray, sr: int = 16000) -> np.ndarray:
    """EMAGE BC audio beats of ``wave`` (S,) in seconds: ``onset_detect(y, sr, hop 512, units='time')`` with the
    installed librosa's defaults (no backtracking, no 0.8.0 emulation)."""
    if wave.ndim != 1:
        raise ValueError(f"expected a mono waveform (S,), got shape {wave.shape}")
    return librosa.onset.onset_detect(y=np.asarray(wave, dtype=np.float32), sr=sr, hop_length=HOP, units="time")


def speed_minima(speed: np.ndarray, order: int) -> np.ndarray:
    """Indices of strict local minima of ``speed`` (N,) with ``order`` neighbours each side (argrelextrema, clip)."""
    return argrelextrema(speed, np.less, order=order)[0]


def gahr(motion_times: np.ndarray, audio_times: np.ndarray, sigma: float) -> float | None:
    """mean over audio beats b of exp(−min_a |a − b|² / (2σ²)); 0 when there are no motion beats, None when there
    are no audio beats (the official code would divide by zero)."""
    if len(audio_times) == 0:
        return None
    if len(motion_times) == 0:
        return 0.0
    distance = np.abs(np.asarray(audio_times)[:, None] - np.asarray(motion_times)[None, :]).min(axis=1)
    return float(np.exp(-(distance**2) / (2 * sigma**2)).mean())
