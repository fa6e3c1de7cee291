"""Audio onsets and motion beats for BeatAlign / BeatConsistency (BEAT's and EMAGE's ``alignment``), plus GAHR."""
from __future__ import annotations

import functools
import warnings

import librosa
import numpy as np
from scipy.signal import argrelextrema

LIBROSA_DEFAULT_SR = 22050  # what librosa assumes when ``sr`` is not passed
HOP, N_FFT = 512, 2048


def beat_align_onsets(wave: np.ndarray, sr: int = 16000, mode: str = "official") -> np.ndarray:
    """BEAT v1 audio beats of ``wave`` (S,) in seconds from its first sample: RMS-backtracked onsets.

    ``official`` reproduces BEAT's code under librosa 0.8.0 numerics with librosa ≥ 0.10: the onset envelope is
    what ``onset_strength(sr=sr, fmax=11025.0, pad_mode="reflect")`` computes (0.8.0's mel fmax and reflect
    padding; one reflect-padded STFT is shared with the RMS), peaks are picked with ``onset_detect(onset_envelope=…)``
    *without* ``sr`` (windows sized for 22050 Hz), onsets are backtracked to RMS minima, and frames become times
    with the default sr 22050 (quirk Q4: times × 16000/22050 on 16 kHz audio).
    ``corrected`` passes ``sr`` to peak picking and ``frames_to_time``, uses fmax = sr/2, and drops duplicates
    (two raw onsets backtracked to the same RMS minimum; with sr 16000 the 30 ms ``wait`` is 0 frames, so a click
    often gives two raw onsets). The official mode keeps duplicates, as the official code does.
    """
    if wave.ndim != 1:
        raise ValueError(f"expected a mono waveform (S,), got shape {wave.shape}")
    official = mode == "official"
    magnitude = np.abs(librosa.stft(y=np.asarray(wave, dtype=np.float32), n_fft=N_FFT, hop_length=HOP, pad_mode="reflect"))
    mel_db = librosa.power_to_db(_mel_basis(sr, 11025.0 if official else sr / 2) @ magnitude**2)
    envelope = librosa.onset.onset_strength(S=mel_db, sr=sr, hop_length=HOP)
    peak_sr = LIBROSA_DEFAULT_SR if official else sr
    onsets = librosa.onset.onset_detect(onset_envelope=envelope, sr=peak_sr, hop_length=HOP, backtrack=False)
    onsets = librosa.onset.onset_backtrack(onsets, librosa.feature.rms(S=magnitude, frame_length=N_FFT)[0])
    if not official:
        onsets = np.unique(onsets)
    return librosa.frames_to_time(onsets, sr=peak_sr, hop_length=HOP)


@functools.lru_cache(maxsize=8)
def _mel_basis(sr: int, fmax: float) -> np.ndarray:
    """librosa's default 128-band mel filterbank for n_fft 2048 (fmax above Nyquist leaves empty top bands)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Empty filters detected")
        return librosa.filters.mel(sr=sr, n_fft=N_FFT, fmax=fmax)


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
