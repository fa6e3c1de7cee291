"""EMAGE's FGD motion autoencoder for BEAT2 (``VAESKConv``, released as ``AESKConv_240_100.bin``).

``map2latent(x)``: un-normalised rot6d of the 55 SMPL-X joints (B, T, 330), T a multiple of 16 -> latents
(B, T / 16, 240); EMAGE's FGD pools every latent frame of every whole test file (docs/EMAGE_EVALUATION.md 1-2).

- Encoder ``encoder.layers.<i>.0`` (i = 0..3): ``SkeletonResidual`` layers over SMPL-X's edges
  (``hipkit.components.skeleton_conv``), 6 channels per edge grown by ``[1, 1, 2, 1]``: edges 55 -> 35 -> 20 -> 20,
  channels 330 -> 210 -> 120 -> 240 -> 240; the last layer pools whole chains (none is longer than one edge there).
- Decoder (training only): 2 residual blocks (Conv1d k3 -> LeakyReLU 0.2 -> Conv1d k3, + identity) at 240, then 4 x
  [nearest x2 upsampling -> Conv1d k3 -> LeakyReLU 0.2] to 240, 240, 240, 330, then Conv1d(330, 330, k3).
- ``fc_mu`` / ``fc_logvar`` (Linear 240 -> 240) exist unused (the released model is not variational) so that the
  released state dict loads strictly.
- Trained as a stage (``training_step``, on a DataModule of the ``beat2`` layout, whose batches it de-normalises):
  ``rec_weight`` x the geodesic error of the rotations + ``velocity_weight`` x L1 of their first and
  ``acceleration_weight`` x L1 of their second time differences, on rotation matrices (the release's loss; the
  release's weights are not documented, all 1 here).
"""
from __future__ import annotations

import os
from pathlib import Path

import torch
from torch import nn

from hipkit.components.base import Component
from hipkit.components.skeleton_conv import SkeletonResidual, skeleton_edges
from hipkit.data.layout import BEAT2
from hipkit.data.normalization import NormStats
from hipkit.data.rotations import geodesic_distance, rot6d_to_matrix
from hipkit.data.smplx_layout import NUM_SMPLX_JOINTS, ROT6D_DIM, SMPLX_PARENTS

LATENT, GROWTH, DOWNSAMPLING = 240, (1, 1, 2, 1), 16


class LocalEncoder(nn.Module):
    """(B, T, 330) rot6d -> (B, T / 16, 240)."""

    def __init__(self) -> None:
        super().__init__()
        edges, per_edge, layers = skeleton_edges(SMPLX_PARENTS), 6, []
        for i, grow in enumerate(GROWTH):
            layer = SkeletonResidual(edges, per_edge, per_edge * grow, last_pool=i == len(GROWTH) - 1)
            layers.append(nn.Sequential(layer))
            edges, per_edge = layer.edges_out, per_edge * grow
        self.layers = nn.ModuleList(layers)
        self.edges = edges

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x.transpose(1, 2)
        for layer in self.layers:
            x = layer(x)
        return x.transpose(1, 2)


class _ResBlock(nn.Module):
    def __init__(self, channels: int) -> None:
        super().__init__()
        self.model = nn.Sequential(nn.Conv1d(channels, channels, 3, padding=1), nn.LeakyReLU(0.2),
                                   nn.Conv1d(channels, channels, 3, padding=1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.model(x)


class MotionDecoder(nn.Module):
    """(B, T / 16, 240) -> (B, T, 330)."""

    def __init__(self) -> None:
        super().__init__()
        widths = [LATENT, LATENT, LATENT, LATENT, ROT6D_DIM]
        layers: list[nn.Module] = [_ResBlock(LATENT), _ResBlock(LATENT)]
        for a, b in zip(widths[:-1], widths[1:]):
            layers += [nn.Upsample(scale_factor=2, mode="nearest"), nn.Conv1d(a, b, 3, padding=1), nn.LeakyReLU(0.2)]
        self.main = nn.Sequential(*layers, nn.Conv1d(ROT6D_DIM, ROT6D_DIM, 3, padding=1))

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        return self.main(z.transpose(1, 2)).transpose(1, 2)


class EmageFGDAutoencoder(Component):
    """BEAT2's FGD feature extractor: ``map2latent`` (B, T, 330) -> (B, T / 16, 240); trainable as a stage."""

    def __init__(self, rec_weight: float = 1.0, velocity_weight: float = 1.0, acceleration_weight: float = 1.0,
                 lr: float = 3e-4, official_weights: Path | None = None) -> None:
        super().__init__()
        self.rec_weight, self.velocity_weight = rec_weight, velocity_weight
        self.acceleration_weight = acceleration_weight
        self.lr, self.layout, self.num_features = lr, BEAT2, LATENT
        self.encoder, self.decoder = LocalEncoder(), MotionDecoder()
        self.fc_mu, self.fc_logvar = nn.Linear(LATENT, LATENT), nn.Linear(LATENT, LATENT)
        self.official_weights = official_weights  # e.g. EMAGE's AESKConv_240_100.bin: then it is not trained
        self.stats: NormStats | None = None  # the data's, to de-normalise its poses (set in setup)
        if official_weights is not None:
            self.load_official(official_weights)

    def map2latent(self, rot6d: torch.Tensor) -> torch.Tensor:
        """Un-normalised rot6d (B, T, 330), T a multiple of 16 -> latents (B, T / 16, 240)."""
        if rot6d.ndim != 3 or rot6d.shape[-1] != ROT6D_DIM or rot6d.shape[1] % DOWNSAMPLING:
            raise ValueError(f"EmageFGDAutoencoder expects rot6d (B, T, {ROT6D_DIM}) with T a multiple of "
                             f"{DOWNSAMPLING}, got {tuple(rot6d.shape)}")
        return self.encoder(rot6d)

    def forward(self, rot6d: torch.Tensor) -> torch.Tensor:
        """(B, T, 330) -> reconstruction (B, T, 330)."""
        return self.decoder(self.map2latent(rot6d))

    def reconstruction_loss(self, rec: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """Geodesic + velocity + acceleration terms on rotation matrices (see the module docstring)."""
        rec_m, target_m = (rot6d_to_matrix(x.reshape(*x.shape[:2], NUM_SMPLX_JOINTS, 6)) for x in (rec, target))
        velocity = (rec_m.diff(dim=1) - target_m.diff(dim=1)).abs().mean()
        acceleration = (rec_m.diff(n=2, dim=1) - target_m.diff(n=2, dim=1)).abs().mean()
        return (self.rec_weight * geodesic_distance(rec_m, target_m).mean() + self.velocity_weight * velocity
                + self.acceleration_weight * acceleration)

    def setup(self, stage: str) -> None:
        super().setup(stage)
        datamodule = self.trainer.datamodule if self._trainer is not None else None
        if datamodule is not None and getattr(datamodule, "layout", None) is not BEAT2:
            raise ValueError(f"EmageFGDAutoencoder trains on BEAT2-layout data, not {type(datamodule).__name__}")
        if datamodule is not None:
            self.stats = datamodule.stats

    def _rot6d(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        pose = batch["pose"]
        if self.stats is not None:
            pose = self.stats.denormalize_pose(pose)
        return pose[..., :ROT6D_DIM]

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        rot6d = self._rot6d(batch)
        loss = self.reconstruction_loss(self(rot6d), rot6d)
        self.log("train/ae_loss", loss, prog_bar=True, batch_size=rot6d.shape[0])
        return loss

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        rot6d = self._rot6d(batch)
        self.log("val/ae_loss", self.reconstruction_loss(self(rot6d), rot6d), batch_size=rot6d.shape[0],
                 sync_dist=True)

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return torch.optim.Adam(self.parameters(), lr=self.lr)

    def load_official(self, path: str | os.PathLike) -> None:
        """Load EMAGE's released ``AESKConv_240_100.bin`` strictly: ``{"model_state": state_dict, ...}`` or a bare
        state dict, keys with or without DataParallel's ``module.`` prefix, in the layout of this module
        (docs/EMAGE_EVALUATION.md 1.6; the released file itself was not available here: the loader is tested on a
        state dict written in that layout)."""
        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
        state = checkpoint.get("model_state", checkpoint) if isinstance(checkpoint, dict) else None
        if not isinstance(state, dict):
            raise ValueError(f"{path}: expected a state dict or a dict with 'model_state', got {type(checkpoint)}")
        try:
            self.load_state_dict({key.removeprefix("module."): value for key, value in state.items()}, strict=True)
        except RuntimeError as error:
            raise ValueError(f"{path}: not EMAGE's VAESKConv (vae_layer 4, vae_grow [1, 1, 2, 1], 240-d latents): "
                             f"{str(error)[:600]}") from None
