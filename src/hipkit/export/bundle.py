"""One generated take as a single ``.npz``: ``GestureBundle.save(path)`` / ``GestureBundle.load(path)``.

Arrays in the file (no pickles; ``np.load(allow_pickle=False)`` reads it):
``pose141`` (T, 141) degrees, ``fps`` (), optional ``positions`` (T, J, 3) cm, ``face`` (T, F) with ``face_names``
(F,), ``audio`` (S,) with ``audio_sample_rate`` (), and ``metadata`` (a JSON object as one string).
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hipkit.data.skeleton import POSE_DIM
from hipkit.atomic import atomic_path

_OPTIONAL = ("positions", "face", "face_names", "audio")


@dataclass
class GestureBundle:
    """A generated take: ``pose141`` (T, 141) degrees at ``fps``; face, positions and audio optional."""

    pose141: np.ndarray
    fps: float
    positions: np.ndarray | None = None
    face: np.ndarray | None = None
    face_names: list[str] | None = None
    audio: np.ndarray | None = None
    audio_sample_rate: int = 16000
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.pose141 = np.asarray(self.pose141, dtype=np.float32)
        frames = len(self.pose141)
        problems = []
        if self.pose141.ndim != 2 or self.pose141.shape[1] != POSE_DIM:
            problems.append(f"pose141 must be (T, {POSE_DIM}), got {self.pose141.shape}")
        if not self.fps > 0:
            problems.append(f"fps must be > 0, got {self.fps}")
        if self.positions is not None:
            self.positions = np.asarray(self.positions, dtype=np.float32)
            if self.positions.ndim != 3 or self.positions.shape[0] != frames or self.positions.shape[2] != 3:
                problems.append(f"positions must be ({frames}, J, 3), got {self.positions.shape}")
        if (self.face is None) != (self.face_names is None):
            problems.append("face and face_names must be given together")
        elif self.face is not None:
            self.face = np.asarray(self.face, dtype=np.float32)
            self.face_names = [str(n) for n in self.face_names]
            if self.face.shape != (frames, len(self.face_names)):
                problems.append(f"face must be ({frames}, {len(self.face_names)}) for the names given, "
                                f"got {self.face.shape}")
        if self.audio is not None:
            self.audio = np.asarray(self.audio, dtype=np.float32)
            if self.audio.ndim != 1 or not self.audio_sample_rate > 0:
                problems.append(f"audio must be (S,) with audio_sample_rate > 0, got {self.audio.shape}, "
                                f"{self.audio_sample_rate}")
        if problems:
            raise ValueError("GestureBundle: " + "; ".join(problems))

    def save(self, path: str | os.PathLike) -> None:
        """Write all fields to ``path`` (.npz, uncompressed); atomic."""
        arrays = {"pose141": self.pose141, "fps": np.float64(self.fps),
                  "audio_sample_rate": np.int64(self.audio_sample_rate),
                  "metadata": np.str_(json.dumps(self.metadata))}
        arrays.update({key: np.asarray(getattr(self, key)) for key in _OPTIONAL if getattr(self, key) is not None})
        with atomic_path(path) as temp, open(temp, "wb") as file:
            np.savez(file, **arrays)

    @classmethod
    def load(cls, path: str | os.PathLike) -> GestureBundle:
        """Read a file written by ``save``; a missing array or a foreign file raises ValueError naming ``path``."""
        try:
            with np.load(Path(path), allow_pickle=False) as data:
                arrays = {key: data[key] for key in data.files}
        except (OSError, ValueError) as error:
            raise ValueError(f"{path}: not a readable hipkit gesture .npz ({error})") from None
        missing = [k for k in ("pose141", "fps", "audio_sample_rate", "metadata") if k not in arrays]
        if missing:
            raise ValueError(f"{path}: gesture .npz lacks {missing}; it has {sorted(arrays)}")
        names = arrays.get("face_names")
        try:
            return cls(arrays["pose141"], float(arrays["fps"]), arrays.get("positions"), arrays.get("face"),
                       None if names is None else names.tolist(), arrays.get("audio"),
                       int(arrays["audio_sample_rate"]), json.loads(str(arrays["metadata"])))
        except ValueError as error:
            raise ValueError(f"{path}: {error}") from None
