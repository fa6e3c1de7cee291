"""Sinusoidal positional encoding of sequence positions (Vaswani et al. 2017), as DiffSHEG's ``pe_sinu``, ProbTalk's
``PE`` and (over one period) EMAGE's ``PeriodicPositionalEncoding``: position t, channel pair i ->
sin(t / 10000^(2i / dim)), cos(t / 10000^(2i / dim)), interleaved."""
from __future__ import annotations

import math

import torch


def sequence_positions(frames: int, dim: int, device: torch.device) -> torch.Tensor:
    """Positions 0 .. frames - 1 -> (frames, dim) float32 on ``device``: sin at even channels, cos at odd ones."""
    position = torch.arange(frames, device=device, dtype=torch.float32)[:, None]
    div = torch.exp(torch.arange(0, dim, 2, device=device).float() * (-math.log(10000.0) / dim))
    pe = torch.zeros(frames, dim, device=device)
    pe[:, 0::2], pe[:, 1::2] = torch.sin(position * div), torch.cos(position * div)[:, : dim // 2]
    return pe
