"""A 1-D U-Net over time (Ginosar et al. 2019's translation network, as a compact variant): (B, T, C) -> (B, T, C).

``depth`` down blocks (Conv1d k3 stride 2 -> BN -> LeakyReLU(0.2)) halve T (rounding up), then as many up blocks:
linear upsampling to the matching skip length, concatenation with the skip (pix2pix-style), Conv1d k3 -> BN ->
LeakyReLU(0.2). Any T works (the upsampling matches the skip lengths), so whole test files run in one pass.
Fidelity note: Ginosar et al. describe an audio-to-pose 1-D U-Net; widths, depth and the skip merge are not given
in their paper (uncertain); here every level has the same width.
"""
from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from hipkit.components.base import Component


def _conv_block(in_dim: int, out_dim: int, stride: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv1d(in_dim, out_dim, 3, stride, 1), nn.BatchNorm1d(out_dim), nn.LeakyReLU(0.2))


class UNet1d(Component):
    """(B, T, width) -> (B, T, width) through ``depth`` down/up levels with skip connections."""

    def __init__(self, width: int = 256, depth: int = 4) -> None:
        super().__init__()
        if depth < 1:
            raise ValueError(f"UNet1d needs depth >= 1, got {depth}")
        self.width = width
        self.down = nn.ModuleList(_conv_block(width, width, 2) for _ in range(depth))
        self.up = nn.ModuleList(_conv_block(2 * width, width, 1) for _ in range(depth))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.ndim != 3 or x.shape[-1] != self.width:
            raise ValueError(f"UNet1d expects (B, T, {self.width}), got {tuple(x.shape)}")
        x = x.transpose(1, 2)
        skips = []
        for block in self.down:
            skips.append(x)
            x = block(x)
        for block, skip in zip(self.up, reversed(skips)):
            x = F.interpolate(x, size=skip.shape[-1], mode="linear", align_corners=False)
            x = block(torch.cat([x, skip], dim=1))
        return x.transpose(1, 2)
