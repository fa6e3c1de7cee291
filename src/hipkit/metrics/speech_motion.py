"""SpeechMotionCorr / SpeechMotionLag: a **hipkit measure**, not an official metric of BEAT, HIP or EMAGE, of
whether hand motion follows the speech in time (BeatAlign cannot tell on dense onsets: docs/FIDELITY.md).

Per file, with T pose frames at ``fps``:
- motion m[t]: mean speed of the two wrists (RightHand, LeftHand) from forward kinematics of the 141 angles on
  ``template``'s bones (root rotation and the joints the 141 vector drops at 0, as ``hipkit.export`` writes them),
  central differences;
- audio a[t]: librosa's onset strength of the waveform (hop ``hop`` samples), sampled at the pose frame times t/fps;
- both Gaussian-smoothed with σ = ``smooth`` seconds (the envelope at its own rate, before it is sampled), then
  z-scored over the file (a constant signal, e.g. a static pose or silence, gets z = 0: no timing). The default
  0.1 s is shorter than a syllable (~0.2 s), so syllable-scale timing survives, and removes what 15 fps cannot hold.

Pooled over files, for every lag ℓ in [−L, L] frames (L = round(max_lag · fps)):

    c(ℓ) = Σ_files Σ_t a[t] m[t + ℓ] / Σ_files #pairs(ℓ)       (t over the frames where both exist)

i.e. the frame-weighted mean over files of the normalised cross-correlation; ℓ > 0 means the motion comes *after*
the audio (motion delayed by d frames peaks at ℓ = +d). SpeechMotionCorr = c(0); SpeechMotionLag = argmax_ℓ c(ℓ)
/ fps seconds (1/fps resolution), NaN when no lag correlates positively. The lag is the peak of the *pooled*
cross-correlation rather than a mean of per-file peak lags: the pooled curve averages the noise of every file
before the argmax, and a mean |lag| of per-file peaks is biased away from 0 even for aligned motion (noise picks
peaks on both sides). Read the lag only where the peak correlation is clearly above 0 (random motion has a random
peak).
"""
from __future__ import annotations

import librosa
import numpy as np
import torch
from scipy.ndimage import gaussian_filter1d
from torchmetrics import Metric

from hipkit.data.bvh import BvhMotion, BvhSkeleton
from hipkit.data.kinematics import joint_positions
from hipkit.data.synth.rest_pose import beat_skeleton
from hipkit.export.bvh_export import pose_motion

WRISTS = ("RightHand", "LeftHand")


def wrist_speed(pose: np.ndarray, fps: float, template: BvhSkeleton) -> np.ndarray:
    """pose (T, 141) degrees, each triplet in ``template``'s channel order (BEAT: Z, X, Y) -> (T,) mean RightHand /
    LeftHand speed in template units per second (cm/s for BEAT)."""
    motion = BvhMotion(template, 1.0 / fps, pose_motion(pose, template, where="SpeechMotionCorrelation"), 0)
    positions = joint_positions(motion, WRISTS)  # (T, 2, 3), root at the origin
    return np.linalg.norm(np.gradient(positions, 1.0 / fps, axis=0), axis=-1).mean(axis=1)


def onset_envelope(wave: np.ndarray, frames: int, fps: float, sr: int, hop: int, smooth: float) -> np.ndarray:
    """wave (S,) -> (frames,) librosa onset strength, smoothed (σ = ``smooth`` s) and sampled at t / fps."""
    envelope = librosa.onset.onset_strength(y=np.asarray(wave, dtype=np.float32), sr=sr, hop_length=hop)
    envelope = gaussian_filter1d(envelope.astype(np.float64), smooth * sr / hop, mode="nearest")
    return np.interp(np.arange(frames) / fps, librosa.times_like(envelope, sr=sr, hop_length=hop), envelope)


def zscore(x: np.ndarray) -> np.ndarray:
    """(T,) -> (x − mean) / std; all zeros when x is constant."""
    std = x.std()
    return np.zeros_like(x) if std == 0 else (x - x.mean()) / std


def lagged_sums(audio: np.ndarray, motion: np.ndarray, max_lag: int) -> tuple[np.ndarray, np.ndarray]:
    """audio, motion (T,) -> (Σ_t a[t] m[t + ℓ], #pairs) for ℓ = −max_lag..max_lag, both (2 max_lag + 1,)."""
    T = len(audio)
    products = np.empty(2 * max_lag + 1)
    pairs = np.empty(2 * max_lag + 1)
    for k, lag in enumerate(range(-max_lag, max_lag + 1)):
        a, m = (audio[: T - lag], motion[lag:]) if lag >= 0 else (audio[-lag:], motion[: T + lag])
        products[k], pairs[k] = a @ m, T - abs(lag)
    return products, pairs


def speech_motion_sums(
    pose: np.ndarray,
    wave: np.ndarray,
    fps: float = 15.0,
    sr: int = 16000,
    max_lag: float = 1.0,
    smooth: float = 0.1,
    hop: int = 160,
    template: BvhSkeleton | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """One file's (products, pairs), each (2L + 1,) over lags −L..L frames (module docstring).

    pose (T, 141) de-normalised degrees at ``fps``; wave (S,) at ``sr``, aligned with the pose and covering it.
    """
    lag = round(max_lag * fps)
    if pose.ndim != 2 or wave.ndim != 1:
        raise ValueError(f"SpeechMotionCorrelation expects pose (T, 141) and wave (S,), got {pose.shape} and "
                         f"{wave.shape}")
    if pose.shape[0] < 2 * lag + 1:
        raise ValueError(f"SpeechMotionCorrelation needs at least {2 * lag + 1} frames for lags of ±{max_lag} s "
                         f"at {fps} fps, got {pose.shape[0]}")
    if len(wave) < (pose.shape[0] - 1) / fps * sr:
        raise ValueError(f"SpeechMotionCorrelation: {len(wave) / sr:.2f} s of audio do not cover {pose.shape[0]} "
                         f"frames at {fps} fps")
    motion = gaussian_filter1d(wrist_speed(pose, fps, template or beat_skeleton()), smooth * fps, mode="nearest")
    audio = onset_envelope(wave, pose.shape[0], fps, sr, hop, smooth)
    return lagged_sums(zscore(audio), zscore(motion), lag)


class SpeechMotionCorrelation(Metric):
    """hipkit measure (not an official metric): pooled wrist-speed / onset-strength cross-correlation.

    ``update(pose, audio)``: pose (B, T, 141) de-normalised degrees at ``fps``, audio (B, S) raw waveform at ``sr``
    aligned with the poses, one whole file per batch row. ``compute()`` -> {"SpeechMotionCorr": c(0) (higher =
    more aligned), "SpeechMotionLag": peak lag in seconds (0 = aligned, > 0 = motion late)}; ``cross_correlation()``
    -> (lags (2L + 1,) seconds, c (2L + 1,)). States are per-lag sums (float64), summed across processes.
    """

    is_differentiable = False
    full_state_update = False

    def __init__(self, fps: float = 15.0, sr: int = 16000, max_lag: float = 1.0, smooth: float = 0.1,
                 hop: int = 160, template: BvhSkeleton | None = None, **kwargs) -> None:
        super().__init__(**kwargs)
        if max_lag < 0 or smooth <= 0 or hop < 1:
            raise ValueError(f"SpeechMotionCorrelation: need max_lag >= 0, smooth > 0, hop >= 1; got {max_lag}, "
                             f"{smooth}, {hop}")
        self.fps, self.lag = fps, round(max_lag * fps)
        self.settings = dict(fps=fps, sr=sr, max_lag=max_lag, smooth=smooth, hop=hop,
                             template=template or beat_skeleton())
        self.add_state("products", torch.zeros(2 * self.lag + 1, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("pairs", torch.zeros(2 * self.lag + 1, dtype=torch.float64), dist_reduce_fx="sum")

    def update(self, pose: torch.Tensor, audio: torch.Tensor) -> None:
        if pose.ndim != 3 or audio.ndim != 2 or pose.shape[0] != audio.shape[0]:
            raise ValueError(f"SpeechMotionCorrelation.update expects pose (B, T, 141) and audio (B, S), "
                             f"got {tuple(pose.shape)} and {tuple(audio.shape)}")
        for seq, wave in zip(pose.detach().cpu().double().numpy(), audio.detach().cpu().numpy()):
            products, pairs = speech_motion_sums(seq, wave, **self.settings)
            self.products += torch.from_numpy(products).to(self.products)
            self.pairs += torch.from_numpy(pairs).to(self.pairs)

    def cross_correlation(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(lags (2L + 1,) in seconds, pooled c(ℓ) (2L + 1,))."""
        return cross_correlation(self.products, self.pairs, self.fps)

    def compute(self) -> dict[str, torch.Tensor]:
        return speech_motion_values(self.products, self.pairs, self.fps)


def cross_correlation(products: torch.Tensor, pairs: torch.Tensor, fps: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Summed states (2L + 1,) each -> (lags (2L + 1,) in seconds, pooled c(ℓ) (2L + 1,))."""
    if pairs[0] == 0:
        raise ValueError("SpeechMotionCorrelation: called before any update")
    lag = (len(pairs) - 1) // 2
    return torch.arange(-lag, lag + 1, dtype=torch.float64, device=pairs.device) / fps, products / pairs


def speech_motion_values(products: torch.Tensor, pairs: torch.Tensor, fps: float) -> dict[str, torch.Tensor]:
    """Summed states -> {"SpeechMotionCorr": c(0), "SpeechMotionLag": peak lag in seconds, NaN without a c > 0}."""
    lags, corr = cross_correlation(products, pairs, fps)
    peak = lags[corr.argmax()] if corr.max() > 0 else torch.full_like(lags[0], float("nan"))
    return {"SpeechMotionCorr": corr[(len(corr) - 1) // 2], "SpeechMotionLag": peak}
