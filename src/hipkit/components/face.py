"""Face animation generator (HIP §III-C, eqs. 7-8): speech + transcript + emotion + speaker -> ARKit blendshapes.

audio_features (B, T, D_a) ⊕ conditions (B, T, word_dim + 16) -> two FC layers -> BiLSTM -> 3 TCN layers
-> features h^m (B, T, hidden) -> FC -> blendshapes (B, T, F) (normalised, like batch ``face``).

Fidelity notes:

- h^v is whatever the DataModule's audio encoder gives (the paper: frozen wav2vec 2.0 ASR content features ⊕
  wav2vec 2.0 emotion features; a librosa encoder is a stand-in).
- The two fusion FC layers use LeakyReLU(0.1) (CaMN's fusion MLPs); the BiLSTM's two directions are summed (CaMN)
  so that h^m keeps width ``hidden``. Widths are not given in the paper.
- F defaults to 51 (BEAT v1's blendshape files); the paper says 52.
- Loss (eq. 8): mse_weight * MSE + velocity_weight * L1 of the first differences; the paper gives no weights
  (default 1, 1).
- ``features`` (the TCN output, before the final FC) is what the gesture stage is guided by (h^m).
"""
from __future__ import annotations

from pathlib import Path

import torch
from lightning.pytorch.cli import OptimizerCallable
from torch import nn

from hipkit.components.base import Component
from hipkit.components.conditions import ConditionEncoder
from hipkit.components.tcn import TCN


def audio_features(batch: dict[str, torch.Tensor], dim: int) -> torch.Tensor:
    """batch['audio_features'] checked to be (B, T, dim)."""
    if "audio_features" not in batch:
        raise KeyError(f"batch['audio_features'] is missing; batch has {sorted(batch)}")
    audio = batch["audio_features"]
    if audio.ndim != 3 or audio.shape[-1] != dim:
        raise ValueError(f"batch['audio_features'] must be (B, T, {dim}), got {tuple(audio.shape)}")
    return audio


class FaceGenerator(Component):
    """Speech-driven face decoder D^m; ``forward`` (B, T, F) blendshapes, ``features`` (B, T, hidden)."""

    def __init__(
        self,
        audio_dim: int,
        vocab_size: int,
        face_dim: int = 51,
        word_dim: int = 300,
        fasttext_path: Path | None = None,
        speakers: int = 30,
        emotions: int = 8,
        fusion_dim: int = 128,
        hidden: int = 64,
        tcn_layers: int = 3,
        dropout: float = 0.1,
        mse_weight: float = 1.0,
        velocity_weight: float = 1.0,
        optimizer: OptimizerCallable = torch.optim.Adam,
    ) -> None:
        super().__init__()
        self.save_hyperparameters(ignore=["optimizer"])  # keeps checkpoints weights_only-loadable
        self.audio_dim, self.hidden, self.face_dim = audio_dim, hidden, face_dim
        self.mse_weight, self.velocity_weight, self.optimizer = mse_weight, velocity_weight, optimizer
        self.conditions = ConditionEncoder(vocab_size, word_dim, speakers, emotions, fasttext_path=fasttext_path)
        self.fuse = nn.Sequential(
            nn.Linear(audio_dim + self.conditions.dim, fusion_dim), nn.LeakyReLU(0.1),
            nn.Linear(fusion_dim, fusion_dim), nn.LeakyReLU(0.1),
        )
        self.lstm = nn.LSTM(fusion_dim, hidden, batch_first=True, bidirectional=True)
        self.tcn = TCN(hidden, hidden, tcn_layers, dropout=dropout)
        self.head = nn.Linear(hidden, face_dim)

    def features(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """Face features h^m (B, T, hidden)."""
        x = torch.cat([audio_features(batch, self.audio_dim), self.conditions(batch)], dim=-1)
        both, _ = self.lstm(self.fuse(x))
        forward, backward = both.chunk(2, dim=-1)
        return self.tcn(forward + backward)

    def forward(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """Blendshapes (B, T, F), normalised."""
        return self.head(self.features(batch))

    def loss(self, prediction: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """Eq. 8: mse_weight * MSE + velocity_weight * L1 of the first differences."""
        if target.shape != prediction.shape:
            raise ValueError(f"batch['face'] must be {tuple(prediction.shape)}, got {tuple(target.shape)}")
        error = prediction - target
        return self.mse_weight * error.pow(2).mean() + self.velocity_weight * error.diff(dim=1).abs().mean()

    def _step(self, batch: dict[str, torch.Tensor], stage: str) -> torch.Tensor:
        loss = self.loss(self(batch), batch["face"])
        self.log(f"{stage}/loss", loss, prog_bar=True, batch_size=batch["face"].shape[0], sync_dist=stage != "train")
        return loss

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        return self._step(batch, "train")

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        return self._step(batch, "val")

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return self.optimizer(self.parameters())
