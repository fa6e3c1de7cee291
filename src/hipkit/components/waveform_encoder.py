"""BEAT's raw-waveform audio encoder (CaMN ``WavEncoder``, BEAT's ``models/camn.py``) and its residual 1-D block.

waveform (B, S) -> six ``ResidualBlock1d`` (total stride 1080) -> (B, T', out_dim), T' = 34 for BEAT's 36266-sample
window of 34 frames. ``match_frames`` then repeats the last frame (or crops) to the pose length T, as BEAT does.

| block | channels (BEAT: c = 32) | kernel | stride | padding | shortcut conv |
|---|---|---|---|---|---|
| 1 | 1 -> c | 15 | 5 | 1600 | yes |
| 2 | c -> c | 15 | 6 | 0 | yes |
| 3 | c -> c | 15 | 1 | 7 | no |
| 4 | c -> 2c | 15 | 6 | 0 | yes |
| 5 | 2c -> 2c | 15 | 1 | 7 | no |
| 6 | 2c -> out_dim | 15 | 6 | 0 | yes |

Cost: this encoder dominates CaMN's CPU step (its backward over the 7891-sample first stage: ~20 s at batch 64 with
c = 32 on 2 loaded cores); ``channels`` < 32 is hipkit's CPU knob, not BEAT's.
Fidelity note: 16000 / 15 = 1066.7 samples per pose frame but the stride is 1080, so on a whole file (test, B = 1)
the encoder yields ~1.2 % fewer frames than the pose and the last ones are repeated (BEAT's behaviour, kept).
"""
from __future__ import annotations

import torch
from torch import nn

from hipkit.components.base import Component

# (in, out) as multiples of ``channels`` (BEAT: 32; 0 = the waveform's one channel), stride, padding, shortcut conv
_WAV_BLOCKS = ((0, 1, 5, 1600, True), (1, 1, 6, 0, True), (1, 1, 1, 7, False), (1, 2, 6, 0, True), (2, 2, 1, 7, False))


class ResidualBlock1d(nn.Module):
    """BEAT ``BasicBlock``: conv(k, s, p) -> BN -> LeakyReLU -> conv(k, 1, k // 2) -> BN, + shortcut, LeakyReLU.

    (B, C_in, L) -> (B, C_out, L'); the shortcut is conv(k, s, p) -> BN when ``downsample`` and the identity
    otherwise (then C_in must equal C_out and the stride keep the length).
    """

    def __init__(self, in_dim: int, out_dim: int, kernel: int, stride: int, padding: int, downsample: bool,
                 slope: float = 0.01) -> None:
        super().__init__()
        if not downsample and (in_dim != out_dim or stride != 1):
            raise ValueError(f"a block without downsample keeps its shape; got {in_dim}->{out_dim}, stride {stride}")
        self.body = nn.Sequential(
            nn.Conv1d(in_dim, out_dim, kernel, stride, padding), nn.BatchNorm1d(out_dim), nn.LeakyReLU(slope),
            nn.Conv1d(out_dim, out_dim, kernel, 1, kernel // 2), nn.BatchNorm1d(out_dim),
        )
        self.shortcut = (nn.Sequential(nn.Conv1d(in_dim, out_dim, kernel, stride, padding), nn.BatchNorm1d(out_dim))
                         if downsample else nn.Identity())
        self.activation = nn.LeakyReLU(slope)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.activation(self.body(x) + self.shortcut(x))


def match_frames(features: torch.Tensor, frames: int) -> torch.Tensor:
    """(B, T', D) -> (B, frames, D): crop, or repeat the last frame (BEAT's rule when lengths differ)."""
    if features.shape[1] >= frames:
        return features[:, :frames]
    tail = features[:, -1:].expand(-1, frames - features.shape[1], -1)
    return torch.cat([features, tail], dim=1)


class WaveformEncoder(Component):
    """CaMN's ``WavEncoder``: raw waveform (B, S) -> per-frame features (B, T', out_dim); stride 1080.

    The waveform is first normalised, (x - mean) / std, with the corpus statistics (BEAT feeds normalised audio);
    they start at 0 / 1 and a system sets them from its DataModule (``set_statistics``); they are saved with it.
    """

    STRIDE = 1080

    def __init__(self, out_dim: int = 128, channels: int = 32) -> None:
        super().__init__()
        self.out_dim = out_dim
        blocks = [ResidualBlock1d(max(a * channels, 1), b * channels, 15, s, p, ds) for a, b, s, p, ds in _WAV_BLOCKS]
        self.blocks = nn.Sequential(*blocks, ResidualBlock1d(2 * channels, out_dim, 15, 6, 0, True))
        self.register_buffer("mean", torch.zeros(()))
        self.register_buffer("std", torch.ones(()))

    def set_statistics(self, mean: float, std: float) -> None:
        if not std > 0:
            raise ValueError(f"WaveformEncoder: audio std must be > 0, got {std}")
        self.mean.fill_(mean)
        self.std.fill_(std)

    def forward(self, waveform: torch.Tensor, frames: int | None = None) -> torch.Tensor:
        """waveform (B, S) -> (B, T', out_dim), or (B, frames, out_dim) through ``match_frames``."""
        if waveform.ndim != 2:
            raise ValueError(f"WaveformEncoder expects batch['audio'] (B, S), got {tuple(waveform.shape)}")
        features = self.blocks(((waveform - self.mean) / self.std)[:, None]).transpose(1, 2)
        return features if frames is None else match_frames(features, frames)
