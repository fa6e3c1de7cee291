"""A MaskGIT-style bidirectional transformer over product-quantised motion codes (ProbTalk's predictor; Liu et al.,
CVPR 2024, after MaskGIT, Chang et al., CVPR 2022; feifeifeiliu/probtalk ``nets/inpainting/PTransformer.py``).

Tokens: codes (B, T', G) of a G-group product quantiser, flattened time-major to N = T' G tokens; id K (``codes``)
is [MASK]. Embedding (K + 1 ids, shared by the groups, as the release) + sinusoidal time position + sinusoidal group
position (the release's ``PE`` and ``product_PE``) + the speaker's embedding; ``layers`` transformer decoder layers
(self-attention over all tokens, no causal mask; cross-attention to the condition (B, T', H) projected to the width
+ the time positions); head Linear -> ReLU -> Linear K (the release's ``output_conv``) -> logits (B, T', G, K).

Training (``loss``): MaskGIT's cosine schedule: per clip r ~ U[0, 1), ``mask_count`` = max(1, ceil(cos(pi r / 2) N))
tokens chosen uniformly are replaced by [MASK]; cross-entropy on the masked tokens.
Decoding (``decode``, the release's ``sample_good``): start all-[MASK]; at iteration t = 1..T sample every token
from softmax(logits / temperature), keep the known ones, and re-mask ``decoding_counts``[t - 1] =
clamp(floor(N cos(pi t / 2T)), 0, unknown - 1) of the newly sampled tokens, those of lowest confidence
log p(token) + ``choice_temperature`` (1 - t / T) Gumbel noise (known tokens: +inf); the last iteration re-masks
none. Release: T = 8 (``maskgit_T``), choice temperature 4.5, temperature 1.

Fidelity notes (the release's training differs): its mask is one ratio per batch, floor((1 - e) N) tokens *kept*
with e = min(max(epoch / 99, 0.5), 1) (a linear, epoch-driven curriculum), and its cross-entropy covers every
token; hipkit trains as MaskGIT does (per-clip cosine ratio, loss on the masked tokens), the "MaskGIT-inspired"
predictor of the paper, whose training schedule was not read (guess). The release conditions layers on the speaker
through stylisation blocks (``DeepSupervisionLayer``); here the speaker embedding is added to the tokens (guess).
The paper's "2D positional encoding" of the PQ codes is the sum of the time and group positions, as the release.
Guessed: the feed-forward width 4 x width and dropout 0.1 (PyTorch's decoder-layer defaults at width 512).
"""
from __future__ import annotations

import math

import torch
from torch import nn
from torch.nn import functional as F

from hipkit.components.positional import sequence_positions


def mask_count(ratio: torch.Tensor, tokens: int) -> torch.Tensor:
    """MaskGIT's training schedule: r in [0, 1) (B,) -> tokens to mask (B,) = max(1, ceil(cos(pi r / 2) tokens))."""
    return torch.ceil(torch.cos(math.pi / 2 * ratio) * tokens).long().clamp(1, tokens)


def decoding_counts(tokens: int, iterations: int) -> list[int]:
    """Tokens left masked after each decoding iteration: floor(N cos(pi t / 2T)), at most the unknown - 1 (each
    iteration fills at least one), at least 0; the last is 0."""
    counts, unknown = [], tokens
    for t in range(1, iterations + 1):
        unknown = max(0, min(unknown - 1, math.floor(tokens * math.cos(math.pi / 2 * t / iterations))))
        counts.append(unknown)
    return counts


class MaskedCodeTransformer(nn.Module):
    """Bidirectional transformer: codes with [MASK] (B, T', G), condition (B, T', H), speaker (B,) -> (B, T', G, K)."""

    def __init__(self, codes: int, groups: int, condition_dim: int, width: int = 512, layers: int = 6,
                 heads: int = 8, speakers: int = 30, dropout: float = 0.1) -> None:
        super().__init__()
        if width % heads or width % 2:
            raise ValueError(f"MaskedCodeTransformer: width must be even and divisible by heads, got width={width}, "
                             f"heads={heads}")
        self.codes, self.groups, self.mask_id, self.width = codes, groups, codes, width
        self.token = nn.Embedding(codes + 1, width)
        self.speaker = nn.Embedding(speakers, width)
        self.condition = nn.Linear(condition_dim, width)
        layer = nn.TransformerDecoderLayer(width, heads, 4 * width, dropout, batch_first=True)
        self.decoder = nn.TransformerDecoder(layer, layers)
        self.head = nn.Sequential(nn.Linear(width, width), nn.ReLU(), nn.Linear(width, codes))

    def forward(self, tokens: torch.Tensor, condition: torch.Tensor, speaker: torch.Tensor) -> torch.Tensor:
        b, steps, groups = tokens.shape
        if groups != self.groups or condition.shape[:2] != (b, steps):
            raise ValueError(f"MaskedCodeTransformer: tokens must be (B, T', {self.groups}) and condition (B, T', H) "
                             f"with the same B, T'; got {tuple(tokens.shape)} and {tuple(condition.shape)}")
        time = sequence_positions(steps, self.width, tokens.device)  # (T', W)
        group = sequence_positions(groups, self.width, tokens.device)  # (G, W)
        x = self.token(tokens) + (time[:, None] + group[None]) + self.speaker(speaker)[:, None, None]
        memory = self.condition(condition) + time
        h = self.decoder(x.reshape(b, steps * groups, self.width), memory)
        return self.head(h).reshape(b, steps, groups, self.codes)

    def loss(self, codes: torch.Tensor, condition: torch.Tensor, speaker: torch.Tensor) -> torch.Tensor:
        """Cross-entropy on the tokens masked by the cosine schedule (torch's global RNG); codes (B, T', G)."""
        b, n = codes.shape[0], codes[0].numel()
        count = mask_count(torch.rand(b, device=codes.device), n)  # (B,)
        rank = torch.rand(b, n, device=codes.device).argsort(dim=1).argsort(dim=1)  # a random permutation
        masked = (rank < count[:, None]).reshape(codes.shape)
        logits = self(codes.masked_fill(masked, self.mask_id), condition, speaker)
        return F.cross_entropy(logits[masked], codes[masked])

    @torch.no_grad()
    def decode(self, condition: torch.Tensor, speaker: torch.Tensor, iterations: int = 8, temperature: float = 1.0,
               choice_temperature: float = 4.5) -> torch.Tensor:
        """Iterative decoding (module docstring) from all-[MASK]: condition (B, T', H) -> codes (B, T', G)."""
        b, steps = condition.shape[:2]
        n = steps * self.groups
        tokens = torch.full((b, n), self.mask_id, dtype=torch.long, device=condition.device)
        for t, count in enumerate(decoding_counts(n, iterations), start=1):
            logits = self(tokens.reshape(b, steps, self.groups), condition, speaker).reshape(b, n, self.codes)
            unknown = tokens == self.mask_id
            sampled = torch.distributions.Categorical(logits=logits / temperature).sample()
            sampled = torch.where(unknown, sampled, tokens)
            log_p = torch.log_softmax(logits, dim=-1).gather(-1, sampled[..., None])[..., 0]
            gumbel = -torch.log(-torch.log(torch.rand_like(log_p).clamp_min(1e-20)).clamp_min(1e-20))
            confidence = torch.where(unknown, log_p + choice_temperature * (1 - t / iterations) * gumbel, math.inf)
            remask = torch.zeros_like(unknown)
            remask.scatter_(1, confidence.argsort(dim=1)[:, :count], True)
            tokens = sampled.masked_fill(remask, self.mask_id)
        return tokens.reshape(b, steps, self.groups)
