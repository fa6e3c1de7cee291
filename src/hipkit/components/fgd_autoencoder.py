"""BEAT v1's FGD motion autoencoder (``HalfEmbeddingNet``: ``PoseEncoderConv`` + ``PoseDecoderConv``).

The encoder maps a normalised 34-frame window (B, 34, 141) to a 300-d feature (``fc_mu``'s output, no sampling);
FGD is the Fréchet distance of those features. Module names mirror the official ones (``net.0.0`` = first conv)
so that the released ``ae_300.bin`` maps onto it by renaming the top-level prefix only (see ``load_official``).

Fidelity notes:
- Quirk Q1: the official fully connected layers use ``nn.LeakyReLU(True)``, i.e. negative_slope = 1.0 (identity).
  ``fc_slope=1.0`` (default) keeps that, as ``ae_300.bin`` was trained so; ``fc_slope=0.2`` is the evident intent
  and is only meaningful for a retrained autoencoder.
- Quirk Q2: the official loss is L1 (mean over T and C) **summed over the batch** + 0.1 × the same for the MSE of
  first time differences (``loss_reduction="batch_sum"``); ``"mean"`` averages over the batch (only rescales the lr).
- ``fc_logvar`` is kept (unused, ``variational_encoding=False``) so the official state dict loads strictly.
"""
from __future__ import annotations

import os

from pathlib import Path

import torch
from torch import nn

from hipkit.components.base import Component

WINDOW, POSE_DIM, FEATURES = 34, 141, 300


def _conv_bn_lrelu(c_in: int, c_out: int, downsample: bool = False) -> nn.Sequential:
    kernel, stride = (4, 2) if downsample else (3, 1)
    return nn.Sequential(nn.Conv1d(c_in, c_out, kernel, stride), nn.BatchNorm1d(c_out), nn.LeakyReLU(0.2))


class PoseEncoderConv(nn.Module):
    """(B, 34, D) normalised poses -> (B, F) features; conv time lengths 34 -> 32 -> 30 -> 14 -> 12."""

    def __init__(self, pose_dim: int = POSE_DIM, features: int = FEATURES, fc_slope: float = 1.0) -> None:
        super().__init__()
        f = features
        self.net = nn.Sequential(
            _conv_bn_lrelu(pose_dim, f), _conv_bn_lrelu(f, 2 * f), _conv_bn_lrelu(2 * f, 2 * f, downsample=True),
            nn.Conv1d(2 * f, f, 3),
        )
        self.out_net = nn.Sequential(
            nn.Linear(12 * f, 4 * f), nn.BatchNorm1d(4 * f), nn.LeakyReLU(fc_slope),
            nn.Linear(4 * f, 2 * f), nn.BatchNorm1d(2 * f), nn.LeakyReLU(fc_slope),
            nn.Linear(2 * f, f),
        )
        self.fc_mu = nn.Linear(f, f)
        self.fc_logvar = nn.Linear(f, f)

    def forward(self, poses: torch.Tensor) -> torch.Tensor:
        if poses.ndim != 3 or poses.shape[1] != WINDOW:
            raise ValueError(f"PoseEncoderConv expects (B, {WINDOW}, D) windows, got {tuple(poses.shape)}")
        out = self.net(poses.transpose(1, 2)).flatten(1)
        return self.fc_mu(self.out_net(out))


class PoseDecoderConv(nn.Module):
    """(B, F) features -> (B, 34, D) poses (training only)."""

    def __init__(self, pose_dim: int = POSE_DIM, features: int = FEATURES, fc_slope: float = 1.0) -> None:
        super().__init__()
        f, self.seed_channels = features, features // 8
        self.pre_net = nn.Sequential(
            nn.Linear(f, 2 * f), nn.BatchNorm1d(2 * f), nn.LeakyReLU(fc_slope), nn.Linear(2 * f, self.seed_channels * WINDOW)
        )
        self.net = nn.Sequential(
            nn.ConvTranspose1d(self.seed_channels, f, 3), nn.BatchNorm1d(f), nn.LeakyReLU(0.2),
            nn.ConvTranspose1d(f, f, 3), nn.BatchNorm1d(f), nn.LeakyReLU(0.2),
            nn.Conv1d(f, 2 * f, 3), nn.Conv1d(2 * f, pose_dim, 3),
        )

    def forward(self, feat: torch.Tensor) -> torch.Tensor:
        seed = self.pre_net(feat).view(feat.shape[0], self.seed_channels, WINDOW)
        return self.net(seed).transpose(1, 2)


class FGDAutoencoder(Component):
    """BEAT v1 FGD autoencoder: ``encode`` (B, 34, 141) -> (B, 300); trained alone on normalised train windows."""

    def __init__(
        self,
        pose_dim: int = POSE_DIM,
        features: int = FEATURES,
        fc_slope: float = 1.0,
        loss_reduction: str = "batch_sum",
        velocity_weight: float = 0.1,
        lr: float = 2.4e-4,
        official_weights: Path | None = None,
    ) -> None:
        super().__init__()
        if loss_reduction not in ("batch_sum", "mean"):
            raise ValueError(f"loss_reduction must be 'batch_sum' or 'mean', got {loss_reduction!r}")
        # plain attributes, not hparams: nested in a system under LightningCLI, hparams hold the system's config
        self.loss_reduction, self.velocity_weight, self.lr = loss_reduction, velocity_weight, lr
        self.num_features = features
        self.encoder = PoseEncoderConv(pose_dim, features, fc_slope)
        self.decoder = PoseDecoderConv(pose_dim, features, fc_slope)
        self.official_weights = official_weights  # e.g. BEAT's ae_300.bin: then it is not trained as a stage
        if official_weights is not None:
            self.load_official(official_weights)

    def encode(self, pose: torch.Tensor) -> torch.Tensor:
        """pose (B, 34, 141) normalised -> features (B, 300)."""
        return self.encoder(pose)

    def forward(self, pose: torch.Tensor) -> torch.Tensor:
        """pose (B, 34, 141) -> reconstruction (B, 34, 141)."""
        return self.decoder(self.encoder(pose))

    def reconstruction_loss(self, rec: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """L1 + velocity_weight · MSE of first differences; each a per-sample mean over (T, C), then summed or
        averaged over the batch (``loss_reduction``)."""
        l1 = (rec - target).abs().mean(dim=(1, 2))
        vel = ((rec.diff(dim=1) - target.diff(dim=1)) ** 2).mean(dim=(1, 2))
        per_sample = l1 + self.velocity_weight * vel
        return per_sample.sum() if self.loss_reduction == "batch_sum" else per_sample.mean()

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        pose = batch["pose"]
        loss = self.reconstruction_loss(self(pose), pose)
        self.log("train/ae_loss", loss, prog_bar=True, batch_size=pose.shape[0])
        return loss

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        pose = batch["pose"]
        self.log("val/ae_loss", self.reconstruction_loss(self(pose), pose), batch_size=pose.shape[0], sync_dist=True)

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return torch.optim.Adam(self.parameters(), lr=self.lr, betas=(0.5, 0.999))

    def load_official(self, path: str | os.PathLike) -> None:
        """Load the released ``ae_300.bin`` (HalfEmbeddingNet) strictly.

        PantoMatrix saves ``{"model_state": state_dict, "epoch": ..., "opt_state": ...}`` and strips a
        ``module.`` (DataParallel) prefix when loading; a bare state dict is accepted too. Keys ``pose_encoder.*``
        map to ``encoder.*``, ``decoder.*`` stay; the rest of each key follows the official module nesting. The
        released file itself was not available here: the mapping is tested on a state dict built in that layout.
        """
        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
        state = checkpoint.get("model_state", checkpoint) if isinstance(checkpoint, dict) else None
        if not isinstance(state, dict):
            raise ValueError(f"{path}: expected a state dict or a dict with 'model_state', got {type(checkpoint)}")
        self.load_state_dict(official_to_hipkit_keys(state), strict=True)


def official_to_hipkit_keys(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Rename HalfEmbeddingNet keys (``[module.]pose_encoder.net.0.0.weight``) to ``encoder.net.0.0.weight``."""
    renamed = {}
    for key, value in state.items():
        key = key.removeprefix("module.")
        if key.startswith("pose_encoder."):
            key = "encoder." + key.removeprefix("pose_encoder.")
        elif not key.startswith("decoder."):
            raise KeyError(f"unexpected key {key!r} in the official FGD autoencoder state dict")
        renamed[key] = value
    return renamed
