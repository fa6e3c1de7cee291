"""Feature fusion network E_fus (HIP §III-D, eq. 9): one LSTM layer + two FC layers -> h^fus (B, T, out_dim).

Input per frame: audio_features h^v (B, T, D_a) ⊕ face features h^m (B, T, face_dim, optional) ⊕ conditions
(transcript, emotion, speaker; (B, T, word_dim + 16)).

Fidelity notes:

- Eq. 9 conditions h^fus_t on h^fus_{t-1}: the LSTM is unidirectional.
- The paper reuses the face stage's transcript/emotion/speaker embeddings; here the fusion net learns its own
  (same architecture, ``ConditionEncoder``) so that ablation F (no face generator) conditions identically.
- ``face_dim = 0`` is ablation F (no h^m input). Widths are not given in the paper; FC activation LeakyReLU(0.1).
"""
from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from hipkit.components.base import Component
from hipkit.components.conditions import ConditionEncoder
from hipkit.components.face import audio_features


class FusionNet(Component):
    """``forward(batch, face_features)`` -> h^fus (B, T, out_dim)."""

    def __init__(
        self,
        audio_dim: int,
        vocab_size: int,
        face_dim: int = 0,
        word_dim: int = 300,
        fasttext_path: Path | None = None,
        speakers: int = 30,
        emotions: int = 8,
        hidden: int = 128,
        out_dim: int = 128,
    ) -> None:
        super().__init__()
        self.audio_dim, self.face_dim, self.out_dim = audio_dim, face_dim, out_dim
        self.conditions = ConditionEncoder(vocab_size, word_dim, speakers, emotions, fasttext_path=fasttext_path)
        self.lstm = nn.LSTM(audio_dim + face_dim + self.conditions.dim, hidden, batch_first=True)
        self.head = nn.Sequential(nn.Linear(hidden, hidden), nn.LeakyReLU(0.1), nn.Linear(hidden, out_dim))

    def forward(self, batch: dict[str, torch.Tensor], face_features: torch.Tensor | None = None) -> torch.Tensor:
        """batch (audio_features, word, emotion, speaker), face_features (B, T, face_dim) or None -> (B, T, out_dim)."""
        parts = [audio_features(batch, self.audio_dim), self.conditions(batch)]
        if self.face_dim:
            if face_features is None or face_features.shape[-1] != self.face_dim:
                got = None if face_features is None else tuple(face_features.shape)
                raise ValueError(f"FusionNet(face_dim={self.face_dim}) needs face features (B, T, {self.face_dim}), "
                                 f"got {got}")
            parts.append(face_features)
        elif face_features is not None:
            raise ValueError("FusionNet(face_dim=0) got face features; set face_dim to the face generator's hidden")
        fused, _ = self.lstm(torch.cat(parts, dim=-1))
        return self.head(fused)
