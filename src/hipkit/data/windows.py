"""BEAT's training windows (docs/FORMATS.md §5.4) and the datasets that serve them.

- Train/val: windows of ``length`` = 34 frames with ``stride`` = 10; a file of N frames gives
  ``floor((N - length) / stride) + 1`` windows (0 when N < length).
- Audio window of frame window starting at frame f: samples ``[floor(f * 16000 / 15), + floor(length / 15 * 16000))``,
  i.e. 36266 samples starting at ``floor(i * 10 * 16000 / 15)`` for window i (integer arithmetic, exact).
- ``check_pose_diff``: a window is static, and dropped from train/val, when mean |pose - mean_t(pose)| < 0.02 on
  raw (un-normalised) degrees.
- Test: each file is one sample holding the whole sequence (``WholeFiles``).

A ``Track`` holds one file's ready arrays (normalised pose/face, word ids); datasets return dicts of tensors whose
collated shapes are the batch contract of docs/ARCHITECTURE.md.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch.utils.data import Dataset

POSE_FPS, AUDIO_RATE = 15, 16000
STATIC_THRESHOLD = 0.02
FRAME_KEYS = ("pose", "positions", "face", "audio_features", "word", "emotion", "semantic")


def window_count(n_frames: int, length: int = 34, stride: int = 10) -> int:
    """floor((N - length) / stride) + 1, or 0 when the file is shorter than one window."""
    return 0 if n_frames < length else (n_frames - length) // stride + 1


def audio_start(frame: int, fps: int = POSE_FPS, rate: int = AUDIO_RATE) -> int:
    """First audio sample of pose frame ``frame``: floor(frame * rate / fps)."""
    return frame * rate // fps


def audio_length(length: int, fps: int = POSE_FPS, rate: int = AUDIO_RATE) -> int:
    """Samples in an audio window of ``length`` pose frames: floor(length / fps * rate) (34 -> 36266)."""
    return length * rate // fps


def check_pose_diff(pose: np.ndarray, threshold: float = STATIC_THRESHOLD) -> bool:
    """True when a raw (T, 141) window is static: mean |pose - mean over time| < threshold (BEAT's filter)."""
    return float(np.abs(pose - pose.mean(axis=0)).mean()) < threshold


def window_starts(raw_pose: np.ndarray, length: int, stride: int, drop_static: bool) -> np.ndarray:
    """(W,) start frames of the kept windows of one file, static windows dropped when ``drop_static``."""
    starts = np.arange(window_count(len(raw_pose), length, stride)) * stride
    if drop_static:
        starts = np.array([s for s in starts if not check_pose_diff(raw_pose[s:s + length])], dtype=np.int64)
    return starts.astype(np.int64)


@dataclass
class Track:
    """One file ready to serve: per-frame arrays of length N (``FRAME_KEYS``) at ``fps``, audio (S,), speaker index."""

    name: str
    frames: dict[str, np.ndarray]
    audio: np.ndarray
    speaker: int
    fps: int = POSE_FPS

    def item(self, start: int, length: int, samples: int | None = None) -> dict[str, torch.Tensor]:
        """Frames [start, start + length) and ``samples`` audio samples (default the window's) as tensors."""
        item = {k: torch.from_numpy(np.ascontiguousarray(v[start:start + length])) for k, v in self.frames.items()}
        first = audio_start(start, self.fps)
        samples = audio_length(length, self.fps) if samples is None else samples
        item["audio"] = torch.from_numpy(np.ascontiguousarray(self.audio[first:first + samples]))
        item["speaker"] = torch.tensor(self.speaker, dtype=torch.int64)
        return item


class Windows(Dataset):
    """Fixed-length windows over tracks: ``index`` (W, 2) rows of (track, start frame)."""

    def __init__(self, tracks: list[Track], index: np.ndarray, length: int) -> None:
        self.tracks, self.index, self.length = tracks, index, length

    @classmethod
    def build(cls, tracks: list[Track], raw_poses: list[np.ndarray], length: int, stride: int,
              drop_static: bool) -> Windows:
        """Windows of every track; ``raw_poses[i]`` (N_i, 141) un-normalised pose used by the static filter."""
        rows = [np.stack([np.full(len(s), i), s], axis=1)
                for i, raw in enumerate(raw_poses) if len(s := window_starts(raw, length, stride, drop_static))]
        return cls(tracks, np.concatenate(rows) if rows else np.zeros((0, 2), dtype=np.int64), length)

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        track, start = self.index[i]
        return self.tracks[track].item(int(start), self.length)


class WholeFiles(Dataset):
    """One sample per track holding the whole sequence (BEAT's test protocol; use batch size 1)."""

    def __init__(self, tracks: list[Track]) -> None:
        self.tracks = tracks

    def __len__(self) -> int:
        return len(self.tracks)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        track = self.tracks[i]
        return track.item(0, len(track.frames["pose"]), len(track.audio))
