"""The default audio encoder: MFCC (or log-mel) content features plus pitch / energy / onset prosody.

Analysis (16 kHz): one STFT (``n_fft`` 512 = 32 ms, Hann, hop 160 = 10 ms, centred frames) feeds the mel
spectrogram, the MFCCs (and their deltas), the RMS energy and the onset strength; pitch is ``librosa.yin`` on the
wave decimated to 8 kHz (``scipy.signal.resample_poly``, its anti-alias filter; 65-500 Hz is far below 4 kHz), frame
512 = 64 ms, hop 160 = 20 ms. At 8 kHz yin costs 0.044 s per minute of audio against 0.135 s at 16 kHz with the same
frame and hop durations (2 cores); pyin is ~10x slower still and its voicing is not needed.
Each grid is mapped to the pose frames ``t / fps`` by a box mean of one pose period
(``hipkit.audio.resample``), because 16000 / 15 is not an integer hop.

Output columns, in order: content (``n_mfcc * (1 + deltas)`` MFCC then delta then delta-delta, or ``n_mels``
log-mel in dB), then with ``prosody`` 3 columns: log f0 (ln Hz), log RMS energy (ln), onset strength.

Fidelity notes: BEAT/CaMN feed raw audio (or a 128-mel spectrogram) to a learned encoder, and HIP does not name
its audio features; this hand-crafted set is hipkit's default. Values are not normalised (the DataModule's
statistics are). dB values use a fixed reference (``ref=1``, no ``top_db`` clipping) so a frame's features do not
depend on the loudest frame of its window. yin makes no voicing decision: unvoiced frames carry its raw estimate
(silence gives fmax); silence is valid input and all features stay finite.
"""
from __future__ import annotations

from typing import Literal

import librosa
import numpy as np
from scipy import signal

from hipkit.audio.base import AudioEncoder
from hipkit.audio.resample import resample_to_pose_frames

N_FFT = 512
HOP = 160
PITCH_RATE = 8000
PITCH_FRAME = 512
PITCH_HOP = 160
PROSODY_DIM = 3
_TINY = 1e-10


def check_wave(wave: np.ndarray, n_frames: int, fps: float, sample_rate: int) -> np.ndarray:
    """Validate a mono waveform for ``n_frames`` pose frames; returns it as contiguous float32.

    The audio must reach the last frame time ``(n_frames - 1) / fps``; frames near the end may extend past it.
    """
    wave = np.asarray(wave)
    if wave.ndim != 1 or not np.issubdtype(wave.dtype, np.floating):
        raise ValueError(f"audio must be a 1-D float waveform in [-1, 1], got shape {wave.shape} dtype {wave.dtype}")
    if wave.size == 0:
        raise ValueError("audio is empty (0 samples)")
    if not np.isfinite(wave).all():
        raise ValueError(f"audio contains {np.count_nonzero(~np.isfinite(wave))} NaN or infinite samples")
    if n_frames < 1:
        raise ValueError(f"n_frames must be >= 1, got {n_frames}")
    needed = int(np.ceil((n_frames - 1) * sample_rate / fps))
    if wave.size < needed:
        raise ValueError(
            f"audio of {wave.size} samples ({wave.size / sample_rate:.3f} s) is too short for {n_frames} frames "
            f"at {fps} fps (needs >= {needed} samples); crop the motion to the audio"
        )
    return np.ascontiguousarray(wave, dtype=np.float32)


class LibrosaFeatures(AudioEncoder):
    """Hand-crafted per-frame speech features; ``(S,)`` 16 kHz -> ``(n_frames, dim)``.

    Args:
        fps: pose frame rate.
        content: ``"mfcc"`` (``n_mfcc`` coefficients with ``deltas`` orders of deltas) or ``"logmel"``.
        n_mfcc: MFCC count (content ``"mfcc"``).
        deltas: 0, 1 or 2 orders of MFCC deltas (9-frame window, i.e. 90 ms).
        n_mels: mel bands (the MFCC basis, or the log-mel features themselves).
        prosody: append log f0, log energy and onset strength.
    """

    def __init__(
        self,
        fps: float = 15.0,
        content: Literal["mfcc", "logmel"] = "mfcc",
        n_mfcc: int = 13,
        deltas: int = 2,
        n_mels: int = 64,
        prosody: bool = True,
    ) -> None:
        super().__init__(fps=fps)
        if content not in ("mfcc", "logmel"):
            raise ValueError(f"content must be 'mfcc' or 'logmel', got {content!r}")
        if deltas not in (0, 1, 2):
            raise ValueError(f"deltas must be 0, 1 or 2, got {deltas}")
        if not 1 <= n_mfcc <= n_mels:
            raise ValueError(f"need 1 <= n_mfcc <= n_mels, got n_mfcc={n_mfcc}, n_mels={n_mels}")
        self.content, self.n_mfcc, self.deltas, self.n_mels, self.prosody = content, n_mfcc, deltas, n_mels, prosody

    @property
    def dim(self) -> int:
        content = self.n_mfcc * (1 + self.deltas) if self.content == "mfcc" else self.n_mels
        return content + (PROSODY_DIM if self.prosody else 0)

    def settings(self) -> dict:
        return super().settings() | {
            "content": self.content, "n_mfcc": self.n_mfcc, "deltas": self.deltas, "n_mels": self.n_mels,
            "prosody": self.prosody, "n_fft": N_FFT, "hop": HOP, "pitch_rate": PITCH_RATE,
            "pitch_frame": PITCH_FRAME, "pitch_hop": PITCH_HOP,
        }

    def encode(self, wave: np.ndarray, n_frames: int) -> np.ndarray:
        """wave (S,) float32 16 kHz -> (n_frames, dim) float32; frame t is centred at t / fps."""
        wave = check_wave(wave, n_frames, self.fps, self.sample_rate)
        sr = self.sample_rate
        if wave.size < N_FFT:  # zero-pad clips shorter than one FFT window (frames past the end are unused)
            wave = np.pad(wave, (0, N_FFT - wave.size))
        magnitude = np.abs(librosa.stft(y=wave, n_fft=N_FFT, hop_length=HOP, center=True))  # (257, K)
        mel = librosa.feature.melspectrogram(S=magnitude**2, sr=sr, n_fft=N_FFT, n_mels=self.n_mels)
        log_mel = librosa.power_to_db(mel, ref=1.0, amin=_TINY, top_db=None)  # (n_mels, K)
        if self.content == "mfcc":
            mfcc = librosa.feature.mfcc(S=log_mel, sr=sr, n_mfcc=self.n_mfcc)
            orders = [librosa.feature.delta(mfcc, order=k, mode="nearest") for k in range(1, self.deltas + 1)]
            columns = [np.concatenate([mfcc, *orders], axis=0)]
        else:
            columns = [log_mel]
        if self.prosody:
            energy = np.log(librosa.feature.rms(S=magnitude, frame_length=N_FFT) + _TINY)  # (1, K)
            onset = librosa.onset.onset_strength(S=log_mel, sr=sr)[None]  # (1, K)
            columns += [energy, onset]
        fine = np.concatenate(columns, axis=0).T  # (K, D - 1 or D), frame k centred at k * HOP
        out = resample_to_pose_frames(fine, 0.0, HOP / sr, n_frames, self.fps)
        if self.prosody:
            decimated = signal.resample_poly(wave, PITCH_RATE, sr).astype(np.float32)
            if decimated.size < PITCH_FRAME:
                decimated = np.pad(decimated, (0, PITCH_FRAME - decimated.size))
            f0 = librosa.yin(y=decimated, fmin=65.0, fmax=500.0, sr=PITCH_RATE, frame_length=PITCH_FRAME,
                             hop_length=PITCH_HOP)
            pitch = resample_to_pose_frames(np.log(f0)[:, None], 0.0, PITCH_HOP / PITCH_RATE, n_frames, self.fps)
            out = np.concatenate([out[:, : -2], pitch, out[:, -2:]], axis=1)
        return out
