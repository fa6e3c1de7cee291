"""Cascaded gesture generator (HIP §III-D, eq. 10): body = 2 TCN layers + FC -> the layout's body channels; hands =
4 TCN layers + FC -> its hand channels, conditioned on the body output. ``PoseLayout.merge`` recombines them
(``hipkit.data.layout``; BEAT: body 27 + hands 114 -> (B, T, 141); BEAT2: 153 + 180 -> (B, T, 333)).

Fidelity note: "conditioned on the body" is realised as concatenating the body pose (B, T, body) to h^fus at the
hand decoder's input (CaMN's cascade). TCN widths are not given in the paper.
"""
from __future__ import annotations

import torch
from torch import nn

from hipkit.components.base import Component
from hipkit.components.tcn import TCN
from hipkit.data.layout import pose_layout


class PoseDecoder(Component):
    """TCN + FC: (B, T, in_dim [+ condition_dim]) -> (B, T, out_dim)."""

    def __init__(self, in_dim: int, hidden: int, layers: int, out_dim: int, condition_dim: int = 0,
                 dropout: float = 0.1) -> None:
        super().__init__()
        self.in_dim, self.condition_dim = in_dim, condition_dim
        self.tcn = TCN(in_dim + condition_dim, hidden, layers, dropout=dropout)
        self.head = nn.Linear(hidden, out_dim)

    def forward(self, features: torch.Tensor, condition: torch.Tensor | None = None) -> torch.Tensor:
        if features.shape[-1] != self.in_dim:
            raise ValueError(f"{type(self).__name__} expects features (B, T, {self.in_dim}), "
                             f"got {tuple(features.shape)}")
        if self.condition_dim:
            if condition is None or condition.shape[-1] != self.condition_dim:
                raise ValueError(f"{type(self).__name__} needs a condition (B, T, {self.condition_dim})")
            features = torch.cat([features, condition], dim=-1)
        return self.head(self.tcn(features))


class BodyDecoder(PoseDecoder):
    """h^fus (B, T, in_dim) -> body (B, T, layout.body_dim) (BEAT: 27)."""

    def __init__(self, in_dim: int, hidden: int = 128, layers: int = 2, dropout: float = 0.1,
                 layout: str = "beat") -> None:
        dims = pose_layout(layout)
        super().__init__(in_dim, hidden, layers, dims.body_dim, dropout=dropout)
        self.layout = dims


class HandDecoder(PoseDecoder):
    """h^fus (B, T, in_dim), body (B, T, layout.body_dim) -> hands (B, T, layout.hands_dim) (BEAT: 27 -> 114)."""

    def __init__(self, in_dim: int, hidden: int = 128, layers: int = 4, dropout: float = 0.1,
                 layout: str = "beat") -> None:
        dims = pose_layout(layout)
        super().__init__(in_dim, hidden, layers, dims.hands_dim, condition_dim=dims.body_dim,
                         dropout=dropout)
        self.layout = dims
