"""BEAT's 34-frame / stride-10 windows of a whole test sequence (used by FGD and L1Diversity)."""
from __future__ import annotations

import torch


def beat_windows(seq: torch.Tensor, length: int = 34, stride: int = 10) -> torch.Tensor:
    """Cut ``seq`` (T, D) into ``(T - length) // stride + 1`` overlapping windows ``(N, length, D)``.

    Frames after the last full window are dropped, as in BEAT's ``test.py`` (``num_divs``).
    """
    if seq.ndim != 2:
        raise ValueError(f"beat_windows expects a (T, D) sequence, got shape {tuple(seq.shape)}")
    if seq.shape[0] < length:
        raise ValueError(f"sequence has {seq.shape[0]} frames, fewer than one {length}-frame window")
    return seq.unfold(0, length, stride).transpose(1, 2)
