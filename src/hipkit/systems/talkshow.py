"""TalkSHOW: "Generating Holistic 3D Human Motion from Speech" (Yi et al., CVPR 2023), as a hipkit system after its
official release (yhw-yhw/TalkSHOW: ``nets/smplx_body_pixel.py``, ``nets/spg/vqvae_1d.py``,
``nets/spg/gated_pixelcnn_v2.py``, ``nets/spg/s2g_face.py``, ``config/*.json``).

Three stages, as in the release:

1. ``body_vq`` and ``hand_vq``: a ``VQVAE1D`` each (``WindowVQVAE1D``) over the layout's body and hand channels
   (BEAT: groups ``body`` 27 / ``hands`` 114; BEAT2: every non-finger channel, groups ``upper, lower, jaw, eyes,
   translation`` 153 / ``hands`` 180), trained alone by ``hipkit fit`` before the system and frozen in it.
2. The prior: an audio encoder (the release's ``AudioEncoder`` of ``vqvae_1d.py``: Conv1d k3 to hidden / f, then
   per halving [residual stack, strided conv k4 doubling the width], residual stack; audio_features (B, T, A) ->
   (B, T / f, hidden), f the VQ down-sampling) and ``CodePrior`` (the cross-conditional gated PixelCNN), trained
   together on the frozen VQs' codes by cross-entropy.
3. The face (``TalkSHOWFace``): audio_features -> Linear -> [., speaker embedding 64] -> Conv1d k3 -> 2 residual
   blocks -> 3 x (Conv1d k3, LeakyReLU) -> Conv1d 1x1 -> face channels (B, T, F) (BEAT: ARKit 51; BEAT2: FLAME 100).

``forward(batch)``: in training the prior's cross-entropy terms (teacher forcing) and the face; in evaluation also a
sample: body and hand codes from ``CodePrior.sample`` at ``temperature`` (the release samples softmax(logits), 1.0)
from torch's global RNG (``stochastic = True``), decoded by the frozen VQ decoders and merged into the layout's pose
vector (B, T, D). Loss: prior cross-entropy (mean over both rows) + ``face_weight`` x MSE of the normalised face.
Adam, gradient norm clipped at 5 (the release's ``max_gradient_norm``).

Fidelity choices (not the release):
- Audio: the DataModule's ``audio_features`` (hipkit's librosa MFCC + prosody by default) for both the prior and the
  face, not the release's MFCC-64 (prior) and wav2vec2-base-960h (face); configure the data's audio encoder for
  either. The face's head has no jaw output: BEAT has no jaw, BEAT2's jaw is a pose joint (in ``body_vq``).
- The face trains in the system's fit, with the prior (the release trains it in a third run): their losses share no
  parameter, so only the joint gradient clipping couples them.
- Layers without BatchNorm / LayerNorm (hipkit's ``VQVAE1D`` has none either); LeakyReLU 0.2 throughout.
- Clips whose length is not a multiple of the down-sampling f: the prior and the VQ stages learn from the first
  floor(T / f) f frames; sampling pads the audio features (last frame repeated) to ceil(T / f) f frames, decodes
  ceil(T / f) codes and keeps the first T frames.
- Speakers: the data's speaker ids (``speakers`` embeddings, 30 on BEAT), not the release's 4 SHOW speakers.
Guessed: the face loss (MSE on the normalised face; the release's face loss terms were not read).
"""
from __future__ import annotations

from typing import Literal

import torch
from lightning.pytorch.cli import OptimizerCallable
from torch import nn
from torch.nn import functional as F

from hipkit.components.code_prior import CodePrior
from hipkit.components.code_rate_encoder import AudioCodeEncoder
from hipkit.components.face import audio_features
from hipkit.components.vqvae import VQVAE1D, code_frames, residual_stack
from hipkit.systems.base import FGDEncoder
from hipkit.systems.baseline import Batch, BaselineSystem


class TalkSHOWFace(nn.Module):
    """TalkSHOW's face generator on hipkit's audio features: (B, T, A), speaker (B,) -> face (B, T, F)."""

    def __init__(self, audio_dim: int, face_dim: int, width: int, speakers: int, speaker_dim: int = 64) -> None:
        super().__init__()
        self.feature_map = nn.Linear(audio_dim, width)  # the release's 768 -> 256 map of wav2vec2 features
        self.speaker = nn.Embedding(speakers, speaker_dim)  # the release's one-hot -> Conv1d 1x1 -> 64
        self.middle = nn.Sequential(nn.Conv1d(width + speaker_dim, width, 3, padding=1), nn.LeakyReLU(0.2),
                                    residual_stack(width, 2))
        convs = [m for _ in range(3) for m in (nn.Conv1d(width, width, 3, padding=1), nn.LeakyReLU(0.2))]
        self.decoder = nn.Sequential(*convs, nn.Conv1d(width, face_dim, 1))

    def forward(self, audio: torch.Tensor, speaker: torch.Tensor) -> torch.Tensor:
        h = self.feature_map(audio).transpose(1, 2)  # (B, W, T)
        s = self.speaker(speaker)[:, :, None].expand(-1, -1, h.shape[-1])
        return self.decoder(self.middle(torch.cat([h, s], dim=1))).transpose(1, 2)


class TalkSHOW(BaselineSystem):
    """TalkSHOW's VQ + gated PixelCNN gestures and audio-driven face; ``predict_step`` -> {"pose", "face"}.

    Args:
        body_vq, hand_vq: the frozen tokenisers of the layout's body (non-finger) and hand channels (stages).
        audio_dim: audio feature width of the DataModule.
        face_dim: face channels of the data (BEAT 51 ARKit blendshapes, BEAT2 100 FLAME expressions).
        audio_hidden: the prior audio encoder's output width (the release: 256).
        prior_layers, prior_width: ``CodePrior`` depth and width (the release: 15, 256).
        audio_dropout: the prior's audio time-step dropout (0.1).
        face_width: the face generator's width (the release: 256).
        speakers: speaker embeddings (batch["speaker"] ids must be below it).
        temperature: softmax temperature of the code sampling (> 0; 1e-6 is greedy).
        face_weight: weight of the face MSE in the loss.
    """

    stochastic = True  # a sample per evaluation call, from torch's global RNG

    def __init__(
        self,
        body_vq: VQVAE1D,
        hand_vq: VQVAE1D,
        audio_dim: int,
        face_dim: int = 51,
        audio_hidden: int = 256,
        prior_layers: int = 15,
        prior_width: int = 256,
        audio_dropout: float = 0.1,
        face_width: int = 256,
        speakers: int = 30,
        temperature: float = 1.0,
        face_weight: float = 1.0,
        gradient_clip: float | None = 5.0,
        optimizer: OptimizerCallable = torch.optim.Adam,
        fgd: FGDEncoder | None = None,
        metrics_mode: Literal["official", "corrected"] = "official",
    ) -> None:
        super().__init__(gradient_clip=gradient_clip, optimizer=optimizer, fgd=fgd, metrics_mode=metrics_mode,
                         layout=body_vq.layout.name)
        self.save_hyperparameters(ignore=["body_vq", "hand_vq", "fgd", "optimizer"])
        body_columns, hand_columns = self.layout.split(torch.arange(self.layout.dim))
        for name, vq, columns in (("body_vq", body_vq, body_columns), ("hand_vq", hand_vq, hand_columns)):
            if vq.layout is not self.layout or not torch.equal(vq.columns.cpu(), columns):
                raise ValueError(f"TalkSHOW: {name} must encode the {'body' if vq is body_vq else 'hand'} channels "
                                 f"of layout {self.layout.name!r} ({len(columns)}; BEAT: group body / hands, BEAT2: "
                                 f"groups [upper, lower, jaw, eyes, translation] / hands), got {vq.dim} channels "
                                 f"of layout {vq.layout.name!r}")
        if (hand_vq.downsample, hand_vq.quantizer.codes) != (body_vq.downsample, body_vq.quantizer.codes):
            raise ValueError("TalkSHOW: body_vq and hand_vq need the same downsample and codes (one code image), got "
                             f"{body_vq.downsample}/{body_vq.quantizer.codes} and "
                             f"{hand_vq.downsample}/{hand_vq.quantizer.codes}")
        if not temperature > 0:
            raise ValueError(f"TalkSHOW: temperature must be > 0 (1e-6 is greedy), got {temperature}")
        self.body_vq, self.hand_vq = body_vq, hand_vq
        self.audio_dim, self.downsample, self.temperature = audio_dim, body_vq.downsample, temperature
        self.face_weight = face_weight
        self.audio_encoder = AudioCodeEncoder(audio_dim, audio_hidden, self.downsample)
        self.prior = CodePrior(body_vq.quantizer.codes, prior_layers, prior_width, audio_hidden, speakers,
                               audio_dropout)
        self.face = TalkSHOWFace(audio_dim, face_dim, face_width, speakers)
        self.freeze_stages()

    def stages(self) -> dict[str, nn.Module]:
        """The FGD autoencoder and the two VQ-VAEs: trained alone first, frozen here."""
        return {**super().stages(), "body_vq": self.body_vq, "hand_vq": self.hand_vq}

    def sample(self, audio: torch.Tensor, speaker: torch.Tensor) -> torch.Tensor:
        """Audio features (B, T, A), speaker (B,) -> a sampled normalised pose (B, T, D) (torch's global RNG)."""
        frames = audio.shape[1]
        steps = -(-frames // self.downsample)
        padded = F.pad(audio.transpose(1, 2), (0, steps * self.downsample - frames), mode="replicate")
        condition = self.audio_encoder(padded.transpose(1, 2))
        body, hand = self.prior.sample(condition, speaker, self.temperature)
        return self.layout.merge(self.body_vq.decode(body)[:, :frames], self.hand_vq.decode(hand)[:, :frames])

    def forward(self, batch: Batch) -> dict:
        """-> {"face": (B, T, F)}; with a pose in the batch the prior's terms ``prior_ce``, ``body_ce``,
        ``hand_ce``; outside training also a sampled "pose" (B, T, D)."""
        audio, speaker = audio_features(batch, self.audio_dim), batch["speaker"]
        out = {"face": self.face(audio, speaker)}
        if "pose" in batch:
            frames = code_frames(batch["pose"].shape[1], self.downsample, "TalkSHOW")
            with torch.no_grad():
                body, hands = self.layout.split(batch["pose"][:, :frames])
                body_codes, hand_codes = self.body_vq.encode(body), self.hand_vq.encode(hands)
            condition = self.audio_encoder(audio[:, :frames])
            out["prior_ce"], terms = self.prior.loss(body_codes, hand_codes, condition, speaker)
            out |= terms
        if not self.training:
            out["pose"] = self.sample(audio, speaker)
        return out

    def losses(self, batch: Batch, out: dict, stage: str = "train") -> dict[str, torch.Tensor]:
        """``prior_ce`` (+ ``body_ce``, ``hand_ce``), ``face`` (MSE) and ``loss`` = prior_ce + face_weight x face."""
        if batch["face"].shape != out["face"].shape:
            raise ValueError(f"batch['face'] must be {tuple(out['face'].shape)}, got {tuple(batch['face'].shape)}: "
                             "set face_dim to the data's face width")
        terms = {k: out[k] for k in ("prior_ce", "body_ce", "hand_ce")}
        terms["face"] = F.mse_loss(out["face"], batch["face"])
        terms["loss"] = terms["prior_ce"] + self.face_weight * terms["face"]
        return terms
