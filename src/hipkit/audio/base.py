"""Base class of audio encoders: a 16 kHz waveform -> per-frame features at the pose frame rate."""
from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path

import numpy as np


class AudioEncoder(ABC):
    """Turns a mono 16 kHz waveform into ``(n_frames, dim)`` float32 features aligned to pose frames.

    Subclasses are configured from YAML (``class_path: LibrosaFeatures``); ``settings()`` returns every value that
    changes the output, so the data cache can key on it.
    """

    sample_rate = 16000

    def __init__(self, fps: float = 15.0) -> None:
        self.fps = fps

    @property
    @abstractmethod
    def dim(self) -> int:
        """Feature width D."""

    @abstractmethod
    def encode(self, wave: np.ndarray, n_frames: int) -> np.ndarray:
        """wave (S,) float32 at 16 kHz -> features (n_frames, D); frame t covers time t / fps."""

    def frames(self, wave: np.ndarray, n_frames: int, source: Path | str) -> np.ndarray:
        """``encode`` as float32 (n_frames, D), checked: a wrong shape or a non-finite value is a ValueError naming
        ``source`` (the audio file)."""
        features = np.asarray(self.encode(wave, n_frames), dtype=np.float32)
        if features.shape != (n_frames, self.dim) or not np.isfinite(features).all():
            raise ValueError(f"{source}: {type(self).__name__} gave features of shape {features.shape} (expected "
                             f"({n_frames}, {self.dim}), all finite)")
        return features

    def settings(self) -> dict:
        """Everything that changes ``encode``'s output (class name included)."""
        return {"class": type(self).__name__, "fps": self.fps}
