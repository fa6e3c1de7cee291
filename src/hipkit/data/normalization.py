"""Dataset normalisation statistics: BEAT's official pooled stats and a corrected train-only variant.

``official`` (docs/FORMATS.md §5.3): per speaker, mean/std over **all** frames of every file of that speaker (train,
val and test), then pooled over speakers with weights w_i = speaker audio minutes:
``mu = sum w_i mu_i / sum w_i``, ``sigma^2 = sum w_i (sigma_i^2 + (mu_i - mu)^2) / sum w_i``; no epsilon.
Population std (``np.std``, ddof 0) as BEAT. Pose (141), face (per dim) and audio (one scalar over samples).

Fidelity note: BEAT computes these moments over the 120 fps motion frames (and 60 fps face frames); hipkit
computes them over the 15 fps frames it caches (every 8th motion row, every 4th face row), so the numbers differ
slightly from BEAT's released ``bvh_mean.npy``/``bvh_std.npy``.

``corrected``: train files only, every frame weighted equally, std clamped to >= 1e-8 (constant channels would
otherwise give inf/NaN). ``NormStats.zero_std_channels`` lets callers refuse official stats that would divide by 0.

``feature_stats``: per-column mean/std of the per-frame audio features over the train files (BEAT feeds raw audio
and has no such statistics; hipkit standardises its hand-crafted features, whose raw columns span about +-500, so
that no network sees saturating inputs).
"""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Literal

import numpy as np
import torch

from hipkit.atomic import atomic_path

NormMode = Literal["official", "corrected"]
STD_FLOOR = 1e-8
AUDIO_SAMPLES_PER_MINUTE = 16000 * 60


@dataclass
class Moments:
    """Running population moments of rows: ``count`` rows, ``mean`` (D,), ``m2`` (D,) = sum of squared deviations."""

    count: int
    mean: np.ndarray
    m2: np.ndarray

    @classmethod
    def of(cls, rows: np.ndarray) -> Moments:
        rows = np.asarray(rows, dtype=np.float64).reshape(len(rows), -1)
        mean = rows.mean(axis=0)
        return cls(len(rows), mean, ((rows - mean) ** 2).sum(axis=0))

    def merge(self, other: Moments) -> Moments:
        """Moments of the concatenated rows (Chan et al. parallel update)."""
        count = self.count + other.count
        delta = other.mean - self.mean
        mean = self.mean + delta * other.count / count
        return Moments(count, mean, self.m2 + other.m2 + delta**2 * self.count * other.count / count)

    @property
    def var(self) -> np.ndarray:
        return self.m2 / self.count


def pooled(moments: list[Moments], weights: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """BEAT's weighted pooling of per-speaker moments -> (mean (D,), std (D,))."""
    w = np.asarray(weights, dtype=np.float64)[:, None]
    means = np.stack([m.mean for m in moments])
    mean = (w * means).sum(0) / w.sum()
    var = (w * (np.stack([m.var for m in moments]) + (means - mean) ** 2)).sum(0) / w.sum()
    return mean, np.sqrt(var)


@dataclass
class NormStats:
    """Pose (141,), face (F,) mean/std as float32 tensors; audio mean/std scalars; how they were computed."""

    pose_mean: torch.Tensor
    pose_std: torch.Tensor
    face_mean: torch.Tensor
    face_std: torch.Tensor
    audio_mean: float
    audio_std: float
    mode: str

    def normalize_pose(self, pose: torch.Tensor) -> torch.Tensor:
        """(..., D) raw pose (BEAT: 141 degrees) -> (x - mean) / std."""
        return (pose - self.pose_mean.to(pose)) / self.pose_std.to(pose)

    def denormalize_pose(self, pose: torch.Tensor) -> torch.Tensor:
        """Inverse of ``normalize_pose``: x * std + mean."""
        return pose * self.pose_std.to(pose) + self.pose_mean.to(pose)

    def normalize_face(self, face: torch.Tensor) -> torch.Tensor:
        return (face - self.face_mean.to(face)) / self.face_std.to(face)

    def denormalize_face(self, face: torch.Tensor) -> torch.Tensor:
        return face * self.face_std.to(face) + self.face_mean.to(face)

    def zero_std_channels(self) -> dict[str, list[int]]:
        """{"pose"/"face": indices with std == 0} (empty when every channel varies)."""
        found = {"pose": torch.nonzero(self.pose_std == 0).flatten().tolist(),
                 "face": torch.nonzero(self.face_std == 0).flatten().tolist()}
        return {k: v for k, v in found.items() if v}

    def save(self, path: Path) -> None:
        """Write an ``.npz`` atomically (temp file in the same folder, then ``os.replace``)."""
        path = Path(path)
        arrays = {k: getattr(self, k).numpy() for k in ("pose_mean", "pose_std", "face_mean", "face_std")}
        with atomic_path(path) as temp, open(temp, "wb") as handle:
            np.savez(handle, **arrays, audio=np.array([self.audio_mean, self.audio_std]), mode=np.array(self.mode))

    @classmethod
    def load(cls, path: Path) -> NormStats:
        try:
            with np.load(path, allow_pickle=False) as data:
                tensors = {k: torch.from_numpy(data[k].astype(np.float32))
                           for k in ("pose_mean", "pose_std", "face_mean", "face_std")}
                audio, mode = data["audio"], str(data["mode"])
        except (OSError, KeyError, ValueError) as error:
            raise ValueError(f"{path}: not a hipkit NormStats file ({error})") from None
        return cls(**tensors, audio_mean=float(audio[0]), audio_std=float(audio[1]), mode=mode)


@dataclass
class StatsInput:
    """One file's raw arrays for statistics: pose (N, 141), face (N, F), audio (S,) at 16 kHz."""

    speaker: int
    split: str
    pose: np.ndarray
    face: np.ndarray
    audio: np.ndarray


def _to_stats(pose: tuple, face: tuple, audio: tuple, mode: str, floor: float) -> NormStats:
    """(mean, std) pairs -> NormStats, std raised to ``floor`` (0 = unchanged)."""
    def tensor(values: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(values.astype(np.float32))

    return NormStats(tensor(pose[0]), tensor(np.maximum(pose[1], floor)), tensor(face[0]),
                     tensor(np.maximum(face[1], floor)), float(audio[0][0]), float(max(audio[1][0], floor)), mode)


def feature_stats(rows: Iterable[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Per-column mean and population std (>= 1e-8) of the concatenated (N_i, D) row blocks, float32 (D,) each."""
    moments = None
    for block in rows:
        new = Moments.of(block)
        moments = new if moments is None else moments.merge(new)
    if moments is None:
        raise ValueError("no train files to compute audio feature statistics from")
    return moments.mean.astype(np.float32), np.maximum(np.sqrt(moments.var), STD_FLOOR).astype(np.float32)


def compute_norm_stats(files: Iterable[StatsInput], mode: NormMode) -> NormStats:
    """``official``: per-speaker moments over all splits, pooled by audio minutes; ``corrected``: train only."""
    if mode not in ("official", "corrected"):
        raise ValueError(f"norm mode must be 'official' or 'corrected', got {mode!r}")
    per_speaker: dict[int, list[Moments | None]] = defaultdict(lambda: [None, None, None])
    minutes: dict[int, float] = defaultdict(float)
    for item in files:
        if mode == "corrected" and item.split != "train":
            continue
        key = item.speaker if mode == "official" else 0
        slots = per_speaker[key]
        for k, rows in enumerate((item.pose, item.face, item.audio.reshape(-1, 1))):
            new = Moments.of(rows)
            slots[k] = new if slots[k] is None else slots[k].merge(new)
        minutes[key] += len(item.audio) / AUDIO_SAMPLES_PER_MINUTE
    if not per_speaker:
        raise ValueError(f"no {'train ' if mode == 'corrected' else ''}files to compute normalisation statistics from")
    keys = sorted(per_speaker)
    weights = [minutes[k] for k in keys]
    parts = [pooled([per_speaker[k][i] for k in keys], weights) for i in range(3)]
    return _to_stats(*parts, mode=mode, floor=0.0 if mode == "official" else STD_FLOOR)
