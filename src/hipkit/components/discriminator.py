"""Clip discriminator of BEAT's CaMN (``ConvDiscriminator``, BEAT's ``models/camn.py``), shared by the baselines' GANs.

pose (B, T, 141) [⊕ condition (B, T, C)] -> Conv1d(k3, no padding) D->16 -> BN -> LeakyReLU -> 16->8 -> BN ->
LeakyReLU -> 8->8 (T -> T-6) -> bidirectional RNN (8 -> hidden, 4 layers, dropout 0.3; directions summed) ->
Linear(hidden -> 1) per frame -> Linear(T-6 -> 1) over time -> sigmoid -> (B,) probability of "real".

Fidelity notes: the official ``forward`` passes an undefined ``decoder_hidden`` to the LSTM (adversarial training
crashes if enabled); here the RNN starts from zeros. The last conv has no BN/activation (Yoon's layout, which BEAT
copies; BEAT's config gives only the widths). Yoon et al. (Trimodal) use a GRU (``rnn="gru"``) and
``LeakyReLU(True)`` (slope 1.0); BEAT's slope is 0.1. ``condition_dim`` > 0 concatenates per-frame conditions
(audio features for Habibie et al.'s audio-conditioned discriminator). The time Linear fixes the clip length
(``frames``, 34 = training windows): the discriminator only sees training clips.
"""
from __future__ import annotations

from typing import Literal

import torch
from torch import nn

from hipkit.components.base import Component
from hipkit.data.skeleton import POSE_DIM


class ConvDiscriminator(Component):
    """``forward(pose, condition=None)`` (B, frames, 141) [, (B, frames, C)] -> (B,) in (0, 1)."""

    def __init__(self, pose_dim: int = POSE_DIM, condition_dim: int = 0, frames: int = 34, hidden: int = 64,
                 layers: int = 4, rnn: Literal["lstm", "gru"] = "lstm", slope: float = 0.1,
                 dropout: float = 0.3) -> None:
        super().__init__()
        if rnn not in ("lstm", "gru") or frames < 7:
            raise ValueError(f"ConvDiscriminator needs rnn 'lstm' or 'gru' and frames >= 7, got {rnn!r}, {frames}")
        self.pose_dim, self.condition_dim, self.frames = pose_dim, condition_dim, frames
        self.convs = nn.Sequential(
            nn.Conv1d(pose_dim + condition_dim, 16, 3), nn.BatchNorm1d(16), nn.LeakyReLU(slope),
            nn.Conv1d(16, 8, 3), nn.BatchNorm1d(8), nn.LeakyReLU(slope), nn.Conv1d(8, 8, 3),
        )
        rnn_class = nn.LSTM if rnn == "lstm" else nn.GRU
        self.rnn = rnn_class(8, hidden, layers, batch_first=True, bidirectional=True, dropout=dropout)
        self.frame_score = nn.Linear(hidden, 1)
        self.time_score = nn.Linear(frames - 6, 1)

    def forward(self, pose: torch.Tensor, condition: torch.Tensor | None = None) -> torch.Tensor:
        if pose.ndim != 3 or pose.shape[1:] != (self.frames, self.pose_dim):
            raise ValueError(f"ConvDiscriminator expects pose (B, {self.frames}, {self.pose_dim}), "
                             f"got {tuple(pose.shape)}")
        if self.condition_dim:
            if condition is None or condition.shape[:2] != pose.shape[:2] or condition.shape[-1] != self.condition_dim:
                got = None if condition is None else tuple(condition.shape)
                raise ValueError(f"ConvDiscriminator needs a condition (B, {self.frames}, {self.condition_dim}), "
                                 f"got {got}")
            pose = torch.cat([pose, condition], dim=-1)
        x = self.convs(pose.transpose(1, 2)).transpose(1, 2)
        both, _ = self.rnn(x)
        forward, backward = both.chunk(2, dim=-1)
        scores = self.frame_score(forward + backward)[..., 0]  # (B, frames - 6)
        return torch.sigmoid(self.time_score(scores))[:, 0]
