"""EMAGE's masked audio gesture transformer (MAGE; Liu et al., CVPR 2024; PantoMatrix/PantoMatrix
``scripts/EMAGE_2024/models/emage.py`` ``MAGE_Transformer``), on hipkit's per-frame audio features.

Inputs: audio features (B, T, A), words (B, T), speaker (B,), the layout pose (B, T, D) and a mask (B, T, D) (True:
replaced by the learned mask embedding, (1, 1, D) ~ N(0, hidden^-1/2)). Per branch (face, body), as the release:
words -> ``WordHints`` (embedding 300 -> Linear to ``audio_f``), audio -> ``TCN`` to ``audio_f``, fused by the
release's ``at_attn``: Linear(2 audio_f -> 2 audio_f) on [word, audio], softmax over pairs of outputs, fused =
word a_1 + audio a_0. Masked pose -> motion encoder (Conv1d k3 -> ``motion_f``, residual stack of
``motion_layers``) = body hint.

- Face: [fused_face, MLP(body hint)] -> Linear -> memory of a ``face_layers`` transformer decoder whose queries are
  the face speaker embedding + periodic positions -> Linear to the code width C = face latent; MLP -> face logits.
- Body: MLP(body hint) -> Linear to ``hidden`` + speaker -> positions -> self-encoder (``self_layers`` transformer
  encoder layers). With ``use_word``: word hints = a ``word_layers`` decoder (queries: the refined embeddings +
  positions; memory: Linear(fused_body)), added to the refined embeddings.
- Parts: upper / hands / lower = MLP(refined) each; each part's ``part_layers`` decoder reads its own latent +
  speaker + positions as queries and the sum of the other two parts' latents as memory; Linear(decoded + latent) ->
  the part latent (B, T, C); MLP -> logits (B, T, K).

Layers: torch's post-norm transformer layers (ReLU, dropout 0.1, batch first), d ``hidden`` 768, 4 heads, ff 1536
(2 x hidden), the release's layer counts (face 4, word hints 8, self-encoder 1, parts 1 each); MLPs are Linear ->
LeakyReLU 0.2 -> Linear with ``hidden`` inside; periodic positional encoding of period ``period`` (64, the window;
sinusoids of t mod period, dropout 0.1).

Fidelity notes (not the release):
- Audio: the DataModule's per-frame features through a 2-layer ``TCN`` per branch instead of the release's
  ``WavEncoder`` on 16 kHz onset + amplitude (2 channels, strided convs to 30 fps).
- Latent width: the part VQs' code_dim C (the release writes ``vae_codebook_size`` = 256, equal to its code_dim).
- The face branch's Linear reads audio_f + motion_f channels (the release's ``audio_f * 2``, the same at 256 / 256).
- Motion encoder: hipkit's residual stack for ``VQEncoderV6``'s three [Conv k3, LeakyReLU, ResBlock] layers; its
  input is the layout pose (333 on BEAT2) instead of the release's 330 rot6d + 3 translation + 4 foot contacts.
- Kept from the release: the word-hint queries are positions added to the refined embeddings without the speaker
  embedding (``emage.py`` computes ``+ speaker_embedding_body`` and then overwrites it).
"""
from __future__ import annotations

import torch
from torch import nn

from hipkit.audio.text import WordEmbedding
from hipkit.components.positional import sequence_positions
from hipkit.components.tcn import TCN
from hipkit.components.vqvae import residual_stack

PARTS = ("upper", "hands", "lower")


def mlp(in_dim: int, hidden: int, out_dim: int) -> nn.Sequential:
    """Linear -> LeakyReLU 0.2 -> Linear (the release's ``MLP``)."""
    return nn.Sequential(nn.Linear(in_dim, hidden), nn.LeakyReLU(0.2), nn.Linear(hidden, out_dim))


def check_inputs(network: nn.Module, audio: torch.Tensor, words: torch.Tensor, speaker: torch.Tensor,
                 motion: torch.Tensor, mask: torch.Tensor) -> tuple[int, int]:
    """(B, T) of a part-code network's inputs; ValueError naming ``network`` unless motion and mask are
    (B, T, ``network.pose_dim``), audio (B, T, A), words (B, T) and speaker (B,)."""
    b, t = motion.shape[:2]
    if motion.shape[-1] != network.pose_dim or mask.shape != motion.shape or audio.shape[:2] != (b, t) \
            or words.shape != (b, t) or speaker.shape != (b,):
        raise ValueError(f"{type(network).__name__}: motion and mask must be (B, T, {network.pose_dim}), audio "
                         f"(B, T, A), words (B, T), speaker (B,); got {tuple(motion.shape)}, {tuple(mask.shape)}, "
                         f"{tuple(audio.shape)}, {tuple(words.shape)}, {tuple(speaker.shape)}")
    return b, t


class PeriodicPositions(nn.Module):
    """x (B, T, d) -> dropout(x + PE[t mod period]), sinusoidal PE (the release's ``PeriodicPositionalEncoding``)."""

    def __init__(self, width: int, period: int, dropout: float = 0.1) -> None:
        super().__init__()
        self.register_buffer("pe", sequence_positions(period, width, torch.device("cpu")), persistent=False)
        self.dropout = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        index = torch.arange(x.shape[1], device=x.device) % len(self.pe)
        return self.dropout(x + self.pe[index])


class WordHints(nn.Module):
    """Words (B, T) -> (B, T, width): trainable embedding (fastText-initialised by ``hipkit fit``) -> Linear."""

    def __init__(self, vocab_size: int, word_dim: int, width: int) -> None:
        super().__init__()
        self.words = WordEmbedding(vocab_size, word_dim)
        self.project = nn.Linear(word_dim, width)

    def forward(self, words: torch.Tensor) -> torch.Tensor:
        return self.project(self.words(words))


class AudioWordFusion(nn.Module):
    """One branch's audio (B, T, A) and words (B, T) -> fused (B, T, width) (the release's ``at_attn``)."""

    def __init__(self, audio_dim: int, vocab_size: int, word_dim: int, width: int) -> None:
        super().__init__()
        self.words = WordHints(vocab_size, word_dim, width)
        self.audio = TCN(audio_dim, width, 2)
        self.attention = nn.Linear(2 * width, 2 * width)

    def forward(self, audio: torch.Tensor, words: torch.Tensor) -> torch.Tensor:
        word, sound = self.words(words), self.audio(audio)
        alpha = self.attention(torch.cat([word, sound], dim=-1)).unflatten(-1, (-1, 2)).softmax(dim=-1)
        return word * alpha[..., 1] + sound * alpha[..., 0]


class MAGETransformer(nn.Module):
    """Masked gestures + audio + words + speaker -> per-part latents (B, T, C) and code logits (B, T, K)."""

    def __init__(self, pose_dim: int, audio_dim: int, vocab_size: int, speakers: int = 25, code_dim: int = 256,
                 codes: int = 256, hidden: int = 768, heads: int = 4, audio_f: int = 256, motion_f: int = 256,
                 word_dim: int = 300, face_layers: int = 4, word_layers: int = 8, self_layers: int = 1,
                 part_layers: int = 1, motion_layers: int = 3, period: int = 64) -> None:
        super().__init__()
        self.pose_dim, self.audio_dim, self.speakers = pose_dim, audio_dim, speakers

        def decoder(layers: int) -> nn.TransformerDecoder:
            layer = nn.TransformerDecoderLayer(hidden, heads, 2 * hidden, batch_first=True)
            return nn.TransformerDecoder(layer, layers)

        self.fusion_face = AudioWordFusion(audio_dim, vocab_size, word_dim, audio_f)
        self.fusion_body = AudioWordFusion(audio_dim, vocab_size, word_dim, audio_f)
        self.mask_embedding = nn.Parameter(torch.randn(1, 1, pose_dim) * hidden ** -0.5)
        self.motion_encoder = nn.Sequential(nn.Conv1d(pose_dim, motion_f, 3, padding=1), nn.LeakyReLU(0.2),
                                            residual_stack(motion_f, motion_layers))
        self.positions = PeriodicPositions(hidden, period)
        self.speaker_face, self.speaker_body = nn.Embedding(speakers, hidden), nn.Embedding(speakers, hidden)
        self.body_hints_face, self.body_hints_body = mlp(motion_f, hidden, motion_f), mlp(motion_f, hidden, motion_f)
        self.feature_to_face = nn.Linear(audio_f + motion_f, hidden)
        self.face_decoder, self.face_to_latent = decoder(face_layers), nn.Linear(hidden, code_dim)
        self.feature_to_motion = nn.Linear(motion_f, hidden)
        encoder_layer = nn.TransformerEncoderLayer(hidden, heads, 2 * hidden, batch_first=True)
        self.self_encoder = nn.TransformerEncoder(encoder_layer, self_layers)
        self.audio_to_motion, self.word_hints = nn.Linear(audio_f, hidden), decoder(word_layers)
        self.to_part = nn.ModuleDict({p: mlp(hidden, hidden, hidden) for p in PARTS})
        self.part_decoders = nn.ModuleDict({p: decoder(part_layers) for p in PARTS})
        self.part_down = nn.ModuleDict({p: nn.Linear(hidden, code_dim) for p in PARTS})
        self.classifiers = nn.ModuleDict({p: mlp(code_dim, hidden, codes) for p in ("face", *PARTS)})

    def forward(self, audio: torch.Tensor, words: torch.Tensor, speaker: torch.Tensor, motion: torch.Tensor,
                mask: torch.Tensor, use_word: bool = True) -> dict[str, dict[str, torch.Tensor]]:
        """-> {"latent": {part: (B, T, C)}, "logits": {part: (B, T, K)}} for parts face, upper, hands, lower."""
        b, t = check_inputs(self, audio, words, speaker, motion, mask)
        masked = torch.where(mask, self.mask_embedding.expand_as(motion), motion)
        body_hint = self.motion_encoder(masked.transpose(1, 2)).transpose(1, 2)  # (B, T, motion_f)
        speaker_face = self.speaker_face(speaker)[:, None].expand(-1, t, -1)
        speaker_body = self.speaker_body(speaker)[:, None]

        face_memory = self.feature_to_face(torch.cat([self.fusion_face(audio, words),
                                                      self.body_hints_face(body_hint)], dim=-1))
        face_latent = self.face_to_latent(self.face_decoder(self.positions(speaker_face), face_memory))

        motion_embedding = self.positions(self.feature_to_motion(self.body_hints_body(body_hint)) + speaker_body)
        refined = self.self_encoder(motion_embedding)
        if use_word:
            memory = self.audio_to_motion(self.fusion_body(audio, words))
            refined = refined + self.word_hints(self.positions(refined), memory)

        parts = {p: self.to_part[p](refined) for p in PARTS}
        latents = {"face": face_latent}
        for p in PARTS:
            others = sum(parts[q] for q in PARTS if q != p)
            decoded = self.part_decoders[p](self.positions(parts[p] + speaker_body), others)
            latents[p] = self.part_down[p](decoded + parts[p])
        return {"latent": latents, "logits": {p: self.classifiers[p](z) for p, z in latents.items()}}
