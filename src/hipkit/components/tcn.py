"""A temporal convolutional network (TCN) over ``(B, T, C)`` sequences, shared by the face and pose decoders.

The paper names "TCN layers" (face decoder: 3, body: 2, hands: 4) without further detail. One layer here is the
residual block of Bai et al. (2018), the TCN that BEAT's text encoder uses: two dilated Conv1d (kernel k,
dilation 2^i for layer i) with ReLU and dropout, plus a residual path (a 1x1 conv when the width changes).

Fidelity note: BEAT's TCN is causal (right-padded, "chomped") and weight-normalised; here padding is symmetric
(non-causal, length preserved, odd kernels only) and there is no weight norm, because the decoders see the whole
clip at once (as CaMN's bidirectional LSTMs do).
"""
from __future__ import annotations

import torch
from torch import nn


class TemporalBlock(nn.Module):
    """One residual TCN layer: ``(B, C_in, T) -> (B, C_out, T)`` (channel-major inside the TCN)."""

    def __init__(self, in_dim: int, out_dim: int, kernel: int, dilation: int, dropout: float) -> None:
        super().__init__()
        padding = dilation * (kernel - 1) // 2
        self.net = nn.Sequential(
            nn.Conv1d(in_dim, out_dim, kernel, padding=padding, dilation=dilation),
            nn.ReLU(),
            nn.Dropout(dropout),
            nn.Conv1d(out_dim, out_dim, kernel, padding=padding, dilation=dilation),
            nn.ReLU(),
            nn.Dropout(dropout),
        )
        self.residual = nn.Identity() if in_dim == out_dim else nn.Conv1d(in_dim, out_dim, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.relu(self.net(x) + self.residual(x))


class TCN(nn.Module):
    """``layers`` residual blocks of width ``hidden``: ``(B, T, in_dim) -> (B, T, hidden)``."""

    def __init__(self, in_dim: int, hidden: int, layers: int, kernel: int = 3, dropout: float = 0.1) -> None:
        super().__init__()
        if kernel % 2 == 0 or layers < 1:
            raise ValueError(f"TCN needs an odd kernel and layers >= 1, got kernel={kernel}, layers={layers}")
        self.blocks = nn.Sequential(
            *[TemporalBlock(in_dim if i == 0 else hidden, hidden, kernel, 2**i, dropout) for i in range(layers)]
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.blocks(x.transpose(1, 2)).transpose(1, 2)
