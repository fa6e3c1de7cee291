"""MambaTalk's network (Xu et al. 2024, "MambaTalk: Efficient Holistic Gesture Synthesis with Selective State Space
Models"; kkakkkka/MambaTalk ``models/mambatalk.py`` ``MambaTalk``, ``GlobalScan``, ``LocalScan``): EMAGE's inputs
and outputs (``hipkit.components.mage_transformer``) with Mamba scans (``hipkit.components.mamba``).

Inputs: audio features (B, T, A), words (B, T), speaker (B,), the layout pose (B, T, D), a mask (B, T, D) (True:
replaced by the learned query, initialised to 0 as the release's ``learnable_query``). Per branch (face, body) the
audio and words are fused as EMAGE's (``AudioWordFusion`` to ``audio_f``). Speaker embeddings (face, body) of width
``hidden``, the same at every frame.

- Global scan: masked pose -> motion encoder (Conv1d k3 -> ``motion_f``, residual stack of ``motion_layers``) = body
  features; motion = Linear(MLP(body features)) to ``hidden`` + the body speaker embedding after a one-layer
  transformer encoder over it (``body_q_self_attn``) -> positions -> one-layer encoder = global motion. Global
  features = Linear([audio scan(fused face), motion scan(body features)]) to ``hidden``; audio scan = MambaScan
  (``audio_f``, MLP 2 ``audio_f``, 1 layer), motion scan = MambaScan(``motion_f``, MLP ``hidden``, 1 layer).
- Local scan: word hints = a ``word_layers`` transformer decoder (queries: positions(global motion); memory:
  Linear(fused body) to ``hidden``), added to the global motion; upper / hands / lower = MLP each. Face: MambaScan
  (``hidden``, ``face_layers`` layers) over Linear([positions(face speaker), global features]). Each body part:
  MambaModel (an 8-head encoder layer + 1 Mamba layer) over Linear([positions(part + body speaker), sum of the other
  two parts]); + the part's latent; then Linear to the code width C = part latent (B, T, C); MLP -> logits (B, T, K).

Layers: torch's post-norm transformer layers (ReLU, dropout 0.1, batch first), d ``hidden``, 4 heads, feed forward
``hidden`` (the release's ``dim_feedforward=hidden_size``); MLPs Linear -> LeakyReLU 0.2 -> Linear with ``hidden``
inside; periodic positions of period 64. Official sizes (``configs/mambatalk.yaml``): hidden 768, audio_f 512,
motion_f 256, 256 codes of width 256, word_dims 300, vocabulary 11195, 25 speakers.

Kept from the release: the word-hint queries are positions of the global motion without the speaker embedding
(``LocalScan`` adds it and then overwrites it); ``use_word`` changes nothing (``LocalScan`` ignores it, so the
trainer's masked passes with and without words differ only by dropout).
Fidelity notes (not the release):
- As EMAGE's here: audio through a 2-layer ``TCN`` per branch instead of ``WavEncoder`` on the 16 kHz waveform
  (3 channels face, 2 body); the motion encoder is hipkit's residual stack for ``VQEncoderV6`` (``vae_layer: 3``), on
  the layout pose (333 on BEAT2) instead of 330 rot6d + translation + 4 foot contacts; latents of the VQs' code_dim.
- The release's ``face_q_self_attn`` (an encoder layer over the face speaker embedding whose output is never used)
  is not built: 3,546,624 fewer parameters than the release at the official size.
"""
from __future__ import annotations

import torch
from torch import nn

from hipkit.components.mage_transformer import PARTS, AudioWordFusion, PeriodicPositions, check_inputs, mlp
from hipkit.components.mamba import MambaStack
from hipkit.components.vqvae import residual_stack


def encoder(hidden: int, heads: int) -> nn.TransformerEncoder:
    """One post-norm encoder layer, feed forward ``hidden`` (the release's)."""
    return nn.TransformerEncoder(nn.TransformerEncoderLayer(hidden, heads, hidden, batch_first=True), 1,
                                 enable_nested_tensor=False)


class GlobalScan(nn.Module):
    """Masked pose, body speaker (B, T, hidden), fused face (B, T, audio_f) -> global motion, features (B, T, hidden).
    """

    def __init__(self, pose_dim: int, hidden: int, heads: int, audio_f: int, motion_f: int, motion_layers: int,
                 period: int) -> None:
        super().__init__()
        self.query = nn.Parameter(torch.zeros(1, 1, pose_dim))
        self.motion_encoder = nn.Sequential(nn.Conv1d(pose_dim, motion_f, 3, padding=1), nn.LeakyReLU(0.2),
                                            residual_stack(motion_f, motion_layers))
        self.motion_proj = nn.Sequential(mlp(motion_f, hidden, motion_f), nn.Linear(motion_f, hidden))
        self.speaker_attention, self.self_encoder = encoder(hidden, heads), encoder(hidden, heads)
        self.positions = PeriodicPositions(hidden, period)
        self.audio_scan = MambaStack(audio_f, 1, 2 * audio_f, out_dim=audio_f)
        self.motion_scan = MambaStack(motion_f, 1, hidden, out_dim=motion_f)
        self.out = nn.Linear(audio_f + motion_f, hidden)

    def forward(self, motion, mask, speaker_body, fused_face) -> tuple[torch.Tensor, torch.Tensor]:
        masked = torch.where(mask, self.query.expand_as(motion), motion)
        body = self.motion_encoder(masked.transpose(1, 2)).transpose(1, 2)  # (B, T, motion_f)
        embedding = self.speaker_attention(speaker_body) + self.motion_proj(body)
        global_motion = self.self_encoder(self.positions(embedding))
        features = self.out(torch.cat([self.audio_scan(fused_face), self.motion_scan(body)], dim=-1))
        return global_motion, features


class LocalScan(nn.Module):
    """Global motion and features, speakers (B, T, hidden), fused body (B, T, audio_f) -> part latents and logits."""

    def __init__(self, hidden: int, heads: int, audio_f: int, code_dim: int, codes: int, word_layers: int,
                 face_layers: int, part_heads: int, period: int) -> None:
        super().__init__()
        self.positions = PeriodicPositions(hidden, period)
        layer = nn.TransformerDecoderLayer(hidden, heads, hidden, batch_first=True)
        self.word_hints, self.audio_to_motion = nn.TransformerDecoder(layer, word_layers), nn.Linear(audio_f, hidden)
        self.to_part = nn.ModuleDict({p: mlp(hidden, hidden, hidden) for p in PARTS})
        self.proj = nn.ModuleDict({p: nn.Linear(2 * hidden, hidden) for p in ("face", *PARTS)})
        self.face_scan = MambaStack(hidden, face_layers, hidden, out_dim=hidden)
        self.part_scans = nn.ModuleDict({p: MambaStack(hidden, 1, hidden, attention_heads=part_heads) for p in PARTS})
        self.down = nn.ModuleDict({p: nn.Linear(hidden, code_dim) for p in ("face", *PARTS)})
        self.classifiers = nn.ModuleDict({p: mlp(code_dim, hidden, codes) for p in ("face", *PARTS)})

    def forward(self, global_motion, features, speaker_face, speaker_body, fused_body) -> dict:
        refined = global_motion + self.word_hints(self.positions(global_motion), self.audio_to_motion(fused_body))
        parts = {p: self.to_part[p](refined) for p in PARTS}
        face = self.face_scan(self.proj["face"](torch.cat([self.positions(speaker_face), features], dim=-1)))
        latents = {"face": self.down["face"](face)}
        for p in PARTS:
            others = sum(parts[q] for q in PARTS if q != p)
            query = torch.cat([self.positions(parts[p] + speaker_body), others], dim=-1)
            latents[p] = self.down[p](self.part_scans[p](self.proj[p](query)) + parts[p])
        return {"latent": latents, "logits": {p: self.classifiers[p](z) for p, z in latents.items()}}


class MambaTalkNet(nn.Module):
    """Masked gestures + audio + words + speaker -> per-part latents (B, T, C) and code logits (B, T, K)."""

    def __init__(self, pose_dim: int, audio_dim: int, vocab_size: int, speakers: int = 25, code_dim: int = 256,
                 codes: int = 256, hidden: int = 768, heads: int = 4, audio_f: int = 512, motion_f: int = 256,
                 word_dim: int = 300, face_layers: int = 4, word_layers: int = 8, motion_layers: int = 3,
                 part_heads: int = 8, period: int = 64) -> None:
        super().__init__()
        self.pose_dim = pose_dim
        self.fusion_face = AudioWordFusion(audio_dim, vocab_size, word_dim, audio_f)
        self.fusion_body = AudioWordFusion(audio_dim, vocab_size, word_dim, audio_f)
        self.speaker_face, self.speaker_body = nn.Embedding(speakers, hidden), nn.Embedding(speakers, hidden)
        self.global_scan = GlobalScan(pose_dim, hidden, heads, audio_f, motion_f, motion_layers, period)
        self.local_scan = LocalScan(hidden, heads, audio_f, code_dim, codes, word_layers, face_layers, part_heads,
                                    period)

    def forward(self, audio: torch.Tensor, words: torch.Tensor, speaker: torch.Tensor, motion: torch.Tensor,
                mask: torch.Tensor, use_word: bool = True) -> dict[str, dict[str, torch.Tensor]]:
        """-> {"latent": {part: (B, T, C)}, "logits": {part: (B, T, K)}}; ``use_word`` is ignored (the release's)."""
        _, t = check_inputs(self, audio, words, speaker, motion, mask)
        speaker_face = self.speaker_face(speaker)[:, None].expand(-1, t, -1)
        speaker_body = self.speaker_body(speaker)[:, None].expand(-1, t, -1)
        global_motion, features = self.global_scan(motion, mask, speaker_body, self.fusion_face(audio, words))
        return self.local_scan(global_motion, features, speaker_face, speaker_body, self.fusion_body(audio, words))
