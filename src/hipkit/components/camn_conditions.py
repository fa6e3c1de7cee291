"""CaMN's face, speaker and emotion encoders (BEAT ECCV'22, ``models/camn.py``), each -> per-frame features.

- ``FaceEncoder``: blendshapes (B, T, F) -> four ``ResidualBlock1d`` (F->16 k7, 16->16 k3, 16->16 k3 identity
  shortcut, 16->out_dim k3), stride 1 -> (B, T, out_dim = 32).
- ``SpeakerEncoder``: speaker (B,) -> Embedding(speakers, 8) -> Linear(8, 8) -> LeakyReLU(0.1), repeated over T.
- ``EmotionEncoder``: emotion (B, T) -> Embedding(8, 8) -> Linear(8, 8) -> 4 x [Conv1d k9 p4 -> BN ->
  LeakyReLU(0.3)], channels 8 -> 8 -> 16 -> 16 -> 8 -> (B, T, 8).
"""
from __future__ import annotations

import torch
from torch import nn

from hipkit.components.base import Component
from hipkit.components.waveform_encoder import ResidualBlock1d


class FaceEncoder(Component):
    """(B, T, face_dim) normalised blendshapes -> (B, T, out_dim)."""

    def __init__(self, face_dim: int = 51, hidden: int = 16, out_dim: int = 32) -> None:
        super().__init__()
        self.face_dim, self.out_dim = face_dim, out_dim
        self.blocks = nn.Sequential(
            ResidualBlock1d(face_dim, hidden, 7, 1, 3, True), ResidualBlock1d(hidden, hidden, 3, 1, 1, True),
            ResidualBlock1d(hidden, hidden, 3, 1, 1, False), ResidualBlock1d(hidden, out_dim, 3, 1, 1, True),
        )

    def forward(self, face: torch.Tensor) -> torch.Tensor:
        if face.ndim != 3 or face.shape[-1] != self.face_dim:
            raise ValueError(f"FaceEncoder expects batch['face'] (B, T, {self.face_dim}), got {tuple(face.shape)}")
        return self.blocks(face.transpose(1, 2)).transpose(1, 2)


class SpeakerEncoder(Component):
    """speaker (B,) int64 -> (B, frames, dim)."""

    def __init__(self, speakers: int = 30, dim: int = 8) -> None:
        super().__init__()
        self.dim = dim
        self.net = nn.Sequential(nn.Embedding(speakers, dim), nn.Linear(dim, dim), nn.LeakyReLU(0.1))

    def forward(self, speaker: torch.Tensor, frames: int) -> torch.Tensor:
        if speaker.ndim != 1:
            raise ValueError(f"SpeakerEncoder expects batch['speaker'] (B,), got {tuple(speaker.shape)}")
        return self.net(speaker)[:, None].expand(-1, frames, -1)


class EmotionEncoder(Component):
    """emotion (B, T) int64 -> (B, T, dim)."""

    def __init__(self, emotions: int = 8, dim: int = 8) -> None:
        super().__init__()
        self.dim = dim
        self.embed = nn.Sequential(nn.Embedding(emotions, dim), nn.Linear(dim, dim))
        widths = [dim, 8, 16, 16, dim]
        self.convs = nn.Sequential(*[
            layer for a, b in zip(widths[:-1], widths[1:])
            for layer in (nn.Conv1d(a, b, 9, padding=4), nn.BatchNorm1d(b), nn.LeakyReLU(0.3))
        ])

    def forward(self, emotion: torch.Tensor) -> torch.Tensor:
        if emotion.ndim != 2:
            raise ValueError(f"EmotionEncoder expects batch['emotion'] (B, T), got {tuple(emotion.shape)}")
        return self.convs(self.embed(emotion).transpose(1, 2)).transpose(1, 2)
