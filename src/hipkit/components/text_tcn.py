"""BEAT's transcript encoder (CaMN ``TextEncoderTCN``, BEAT's ``models/camn.py``): word ids (B, T) -> (B, T, out_dim).

Embedding (vocab x word_dim, trainable; ``hipkit.audio.text.WordEmbedding``) -> dropout 0.1 -> causal TCN
(``levels`` residual blocks of ``hidden`` channels, kernel 2, dilation 2^i, weight-normalised convs, ReLU,
dropout 0.3) -> Linear(hidden -> out_dim). One word id per pose frame.

This is the causal TCN of Bai et al. (2018) that BEAT uses (left context only, the "chomp" realised as left
padding); hipkit's ``components.tcn.TCN`` is the symmetric, non-normalised variant used by HIP's decoders.
Fidelity note: BEAT initialises the embedding from fastText (300-d); here from the DataModule's ``word_vectors``
(``hipkit.components.conditions.init_word_vectors``; BEAT's fastText file, or the embedded corpus' stand-in).
"""
from __future__ import annotations

import torch
from torch import nn
from torch.nn.utils.parametrizations import weight_norm

from hipkit.audio.text import WordEmbedding
from hipkit.components.base import Component


class CausalBlock(nn.Module):
    """Two causal dilated weight-normalised convs with ReLU and dropout + residual: (B, C_in, T) -> (B, C_out, T)."""

    def __init__(self, in_dim: int, out_dim: int, kernel: int, dilation: int, dropout: float) -> None:
        super().__init__()
        pad = (kernel - 1) * dilation
        self.net = nn.Sequential(
            nn.ConstantPad1d((pad, 0), 0.0), weight_norm(nn.Conv1d(in_dim, out_dim, kernel, dilation=dilation)),
            nn.ReLU(), nn.Dropout(dropout),
            nn.ConstantPad1d((pad, 0), 0.0), weight_norm(nn.Conv1d(out_dim, out_dim, kernel, dilation=dilation)),
            nn.ReLU(), nn.Dropout(dropout),
        )
        self.residual = nn.Identity() if in_dim == out_dim else nn.Conv1d(in_dim, out_dim, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.relu(self.net(x) + self.residual(x))


class TextEncoderTCN(Component):
    """Batch ``word`` (B, T) -> (B, T, out_dim); causal: frame t sees words 0..t only."""

    def __init__(self, vocab_size: int, word_dim: int = 300, hidden: int = 256, levels: int = 4, kernel: int = 2,
                 dropout: float = 0.3, embedding_dropout: float = 0.1, out_dim: int = 128) -> None:
        super().__init__()
        self.vocab_size, self.out_dim = vocab_size, out_dim
        self.words = WordEmbedding(vocab_size, word_dim)
        self.embedding_dropout = nn.Dropout(embedding_dropout)
        self.tcn = nn.Sequential(*[CausalBlock(word_dim if i == 0 else hidden, hidden, kernel, 2**i, dropout)
                                   for i in range(levels)])
        self.head = nn.Linear(hidden, out_dim)

    def forward(self, words: torch.Tensor) -> torch.Tensor:
        if words.ndim != 2 or words.dtype != torch.int64:
            raise ValueError(f"TextEncoderTCN expects batch['word'] (B, T) int64, got {tuple(words.shape)} "
                             f"{words.dtype}")
        x = self.embedding_dropout(self.words(words)).transpose(1, 2)
        return self.head(self.tcn(x).transpose(1, 2))
