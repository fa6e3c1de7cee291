"""A condition encoder at the VQ code rate: features (B, T, A) -> (B, T / f, H), the layers of ``VQVAE1D``'s encoder.

TalkSHOW's prior audio encoder (Yi et al., CVPR 2023; yhw-yhw/TalkSHOW ``nets/spg/vqvae_1d.py``, ``AudioEncoder``),
also ProbTalk's audio and motion-context encoders: Conv1d k3 to H / f, LeakyReLU 0.2, then per halving [residual
stack, Conv1d k4 stride 2 doubling the width, LeakyReLU 0.2], residual stack; no BatchNorm (the release has it).
"""
from __future__ import annotations

import torch
from torch import nn

from hipkit.components.vqvae import downsampling_layers, residual_stack


class AudioCodeEncoder(nn.Module):
    """Audio features (B, T, A), T a multiple of f = ``downsample`` -> (B, T / f, H = ``hidden``)."""

    def __init__(self, audio_dim: int, hidden: int, downsample: int, residual_layers: int = 2) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.Conv1d(audio_dim, hidden // downsample, 3, padding=1), nn.LeakyReLU(0.2),
                                 *downsampling_layers(hidden, downsample, residual_layers),
                                 residual_stack(hidden, residual_layers))

    def forward(self, audio: torch.Tensor) -> torch.Tensor:
        return self.net(audio.transpose(1, 2)).transpose(1, 2)
