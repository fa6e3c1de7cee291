"""Product quantisation and the PQ-VAE of ProbTalk (Liu et al., CVPR 2024; feifeifeiliu/probtalk
``nets/spg/vqvae_modules.py`` ``ProductQuantization``, ``nets/inpainting/vqvae_1d_sc.py`` ``VQVAE_SC``).

``ProductQuantizer``: the latent z_e (B, T', C) is cut into G slices of C / G channels (slice g = channels
[g C / G, (g + 1) C / G)), each quantised by its own ``VectorQuantizer`` (its own EMA codebook of K codes) ->
indices (B, T', G). ``PQVAE1D``: ``VQVAE1D`` (encoder, decoder, loss, stage training) with that quantiser, so a
frame of codes is G tokens. The release: C = 512 (``groups`` 4 x ``code_dim`` 128), K = 128 per group
(``config/vq.json``: code_num 128, code_dim 128, groups 4, q_type "pro", share_code false), hidden 1024,
2 residual layers, x8 temporal down-sampling (3 strided stages), EMA decay 0.99, commitment 0.25; 100 epochs,
lr 1e-4, gradient norm 5 (``Train``).

Fidelity notes: the networks are ``VQVAE1D``'s (no BatchNorm; the release's ``EncoderSC``/``DecoderSC`` have it);
the release's ``random_token`` code corruption while training the VQ is not done (its ``r`` defaults to 0);
hipkit's dead-code restart applies in each group. Guessed: the commitment loss of the product is the mean of the
groups' (beta x MSE over the whole latent).
"""
from __future__ import annotations

import torch
from torch import nn

from hipkit.components.vqvae import VQVAE1D, VectorQuantizer


class ProductQuantizer(nn.Module):
    """``groups`` nearest-code quantisers over slices of the latent: z_e (B, T', C) -> e (B, T', C), (B, T', G)."""

    def __init__(self, groups: int, codes: int, code_dim: int, beta: float = 0.25, decay: float = 0.99,
                 epsilon: float = 1e-5, restart_threshold: float = 1.0) -> None:
        super().__init__()
        if groups < 1 or code_dim % groups:
            raise ValueError(f"ProductQuantizer: groups must be >= 1 and divide code_dim (the latent width), got "
                             f"groups={groups}, code_dim={code_dim}")
        self.groups, self.codes, self.code_dim = groups, codes, code_dim
        self.quantizers = nn.ModuleList(VectorQuantizer(codes, code_dim // groups, beta, decay, epsilon,
                                                        restart_threshold) for _ in range(groups))

    def _slices(self, z: torch.Tensor) -> tuple[torch.Tensor, ...]:
        if z.shape[-1] != self.code_dim:
            raise ValueError(f"ProductQuantizer: z_e must be (..., {self.code_dim}), got {tuple(z.shape)}")
        return z.chunk(self.groups, dim=-1)

    def nearest(self, z: torch.Tensor) -> torch.Tensor:
        """(..., C) -> indices (..., G): in each slice the nearest code of its group's codebook."""
        return torch.stack([q.nearest(part) for q, part in zip(self.quantizers, self._slices(z))], dim=-1)

    def lookup(self, indices: torch.Tensor) -> torch.Tensor:
        """Indices (..., G) -> the groups' code vectors concatenated (..., C)."""
        if indices.shape[-1] != self.groups:
            raise ValueError(f"ProductQuantizer: indices must be (..., groups={self.groups}), got "
                             f"{tuple(indices.shape)}")
        return torch.cat([q.lookup(indices[..., g]) for g, q in enumerate(self.quantizers)], dim=-1)

    def forward(self, z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """z_e (B, T', C) -> straight-through quantised (B, T', C), indices (B, T', G), ``commit`` (mean over the
        groups), ``perplexity`` (mean over the groups), ``restarted`` (sum)."""
        outputs = [q(part) for q, part in zip(self.quantizers, self._slices(z))]
        stats = {"commit": torch.stack([o[2]["commit"] for o in outputs]).mean(),
                 "perplexity": torch.stack([o[2]["perplexity"] for o in outputs]).mean(),
                 "restarted": torch.stack([o[2]["restarted"] for o in outputs]).sum()}
        return torch.cat([o[0] for o in outputs], dim=-1), torch.stack([o[1] for o in outputs], dim=-1), stats


class PQVAE1D(VQVAE1D):
    """``VQVAE1D`` with a ``ProductQuantizer`` of ``groups`` codebooks: pose (B, T, D) <-> codes (B, T / f, G).

    ``code_dim`` is the whole latent's width C (each group's codes have C / G channels); the other arguments are
    ``VQVAE1D``'s (``face_dim`` appends batch["face"] to the encoded channels: ProbTalk's holistic motion).
    """

    def __init__(self, layout: str = "beat2", group: str | list[str] | None = None, hidden: int = 128,
                 code_dim: int = 64, codes: int = 128, groups: int = 4, downsample: int = 8,
                 residual_layers: int = 2, beta: float = 0.25, decay: float = 0.99, restart_threshold: float = 1.0,
                 velocity_weight: float = 1.0, lr: float = 1e-4, face_dim: int = 0) -> None:
        super().__init__(layout, group, hidden, code_dim, codes, downsample, residual_layers, beta, decay,
                         restart_threshold, velocity_weight, lr, face_dim=face_dim)
        self.save_hyperparameters()
        self.quantizer = ProductQuantizer(groups, codes, code_dim, beta, decay, restart_threshold=restart_threshold)
