"""EMAGE's global-motion model: the root translation from the lower body's rotations (Liu et al., CVPR 2024;
PantoMatrix/PantoMatrix ``scripts/EMAGE_2024``: ``configs/cnn_vqvae_lower_30.yaml`` -> ``VAEConvZero``,
``vae_layer: 4``, ``vae_length: 256``, lr 3e-4; trained by ``aelower_trainer.py``; used at test by
``emage_trainer.py``).

legs (B, T, L) (the layout's ``lower`` group, BEAT2: 9 joints, 54) -> Conv1d k3 to ``hidden`` -> residual stack
(``residual_layers`` TCN blocks, as ``VQVAE1D``'s) -> Conv1d k3 -> (B, T, 3) = [v_x, y, v_z]: the per-frame velocity of
the horizontal translation and the height itself, as the release's channels 54:57. ``translation`` integrates them
from the first frame's translation as the release's ``velocity2position``: p_0 = start, p_t = p_{t-1} + v_{t-1}.

Loss (``aelower_trainer.py``'s translation terms): with target velocities v*_t = p*_{t+1} - p*_t (the last repeated),
L1(v, v*) on x, z + 5 L1 of their first and 5 L1 of their second differences, + L1(p, p*) on x, y, z + 5 L1 of its
first and 5 L1 of its second differences.

Fidelity notes (not the release):
- Units: the layout's normalised translation (``Beat2DataModule``'s per-channel mean / std): velocities are
  normalised per-frame differences (the release's metres per second times 1 / 30 s is folded into them); integrating
  them from the normalised first frame is exactly the normalised integral of the metres.
- Input: the release feeds [legs, zeroed translation, zeroed foot contacts] (61); zero channels add nothing to a
  convolution, so only the 54 leg channels are read. No foot-contact output (BEAT2's layout has no contacts), no
  SMPL-X vertex / foot-skating terms (they need the licence-gated body model during training).
- Layers: hipkit's residual stack (no separate encoder / decoder halves; ``residual_layers`` 6 = the release's 4
  encoder + 2 decoder residual blocks).
"""
from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from hipkit.components.base import Component
from hipkit.components.vqvae import residual_stack
from hipkit.data.layout import pose_layout

HORIZONTAL = [0, 2]  # x, z: integrated from velocities; y (1) is the height itself


def integrate(velocity: torch.Tensor, start: torch.Tensor) -> torch.Tensor:
    """Velocities (B, T, C), start (B, C) -> positions (B, T, C): p_0 = start, p_t = p_{t-1} + v_{t-1}."""
    steps = torch.cumsum(velocity[:, :-1], dim=1)
    return torch.cat([start[:, None], start[:, None] + steps], dim=1)


class GlobalMotion(Component):
    """Lower-body rotations (B, T, L) -> root translation (B, T, 3) of the layout (normalised, as the pose's)."""

    def __init__(self, layout: str = "beat2", hidden: int = 64, residual_layers: int = 2, lr: float = 3e-4) -> None:
        super().__init__()
        self.save_hyperparameters()
        self.layout = pose_layout(layout)
        if not {"lower", "translation"} <= set(self.layout.groups):
            raise ValueError(f"GlobalMotion: layout {layout!r} needs groups 'lower' and 'translation' (BEAT2's), "
                             f"has {', '.join(self.layout.groups)}")
        self.register_buffer("legs", torch.from_numpy(self.layout.groups["lower"]), persistent=False)
        self.register_buffer("root", torch.from_numpy(self.layout.groups["translation"]), persistent=False)
        self.lr = lr
        self.net = nn.Sequential(nn.Conv1d(len(self.legs), hidden, 3, padding=1), nn.LeakyReLU(0.2),
                                 residual_stack(hidden, residual_layers), nn.Conv1d(hidden, 3, 3, padding=1))

    def forward(self, legs: torch.Tensor) -> torch.Tensor:
        """legs (B, T, L) -> [v_x, y, v_z] (B, T, 3)."""
        if legs.ndim != 3 or legs.shape[-1] != len(self.legs):
            raise ValueError(f"GlobalMotion: legs must be (B, T, {len(self.legs)}) (layout group 'lower'), "
                             f"got {tuple(legs.shape)}")
        return self.net(legs.transpose(1, 2)).transpose(1, 2)

    def translation(self, legs: torch.Tensor, start: torch.Tensor) -> torch.Tensor:
        """legs (B, T, L), the first frame's translation start (B, 3) -> translation (B, T, 3)."""
        out = self(legs)
        horizontal = integrate(out[..., HORIZONTAL], start[:, HORIZONTAL])
        return torch.stack([horizontal[..., 0], out[..., 1], horizontal[..., 1]], dim=-1)

    def loss(self, pose: torch.Tensor) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """A layout pose (B, T, D), T >= 3 -> total loss and its terms ``velocity`` and ``position`` (module doc)."""
        if pose.ndim != 3 or pose.shape[-1] != self.layout.dim or pose.shape[1] < 3:
            raise ValueError(f"GlobalMotion: batch['pose'] must be (B, T >= 3, {self.layout.dim}) for layout "
                             f"{self.layout.name!r}, got {tuple(pose.shape)}")
        target = pose[..., self.root]
        target_velocity = target[..., HORIZONTAL].diff(dim=1)
        target_velocity = torch.cat([target_velocity, target_velocity[:, -1:]], dim=1)
        velocity = self(pose[..., self.legs])[..., HORIZONTAL]
        position = self.translation(pose[..., self.legs], target[:, 0])
        terms = {"velocity": l1_with_differences(velocity, target_velocity),
                 "position": l1_with_differences(position, target)}
        return terms["velocity"] + terms["position"], terms

    def _step(self, batch: dict[str, torch.Tensor], stage: str) -> torch.Tensor:
        loss, terms = self.loss(batch["pose"])
        self.log_dict({f"{stage}/global_{k}": v for k, v in terms.items()} | {f"{stage}/loss": loss},
                      batch_size=batch["pose"].shape[0], sync_dist=stage != "train")
        return loss

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        return self._step(batch, "train")

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        return self._step(batch, "val")

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return torch.optim.Adam(self.parameters(), lr=self.lr)


def l1_with_differences(x: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """L1(x, target) + 5 L1 of their first + 5 L1 of their second time differences (over dim 1)."""
    return (F.l1_loss(x, target) + 5 * F.l1_loss(x.diff(dim=1), target.diff(dim=1))
            + 5 * F.l1_loss(x.diff(n=2, dim=1), target.diff(n=2, dim=1)))
