"""ProbTalk: "Towards Variable and Coordinated Holistic Co-Speech Motion Generation" (Liu et al., CVPR 2024), as a
hipkit system after the paper and its release (feifeifeiliu/probtalk: ``README.md``, ``config/vq.json``,
``config/transformer.json``, ``nets/inpainting/{predictor,predictornet,PTransformer,refiner,RTransformer}.py``,
``scripts/test_holisticbody.py``).

Holistic motion = [pose, face] (B, T, M), M = D + F (BEAT2: 333 + 100; the release: jaw, body, hands, expression).
Three parts, in the release's order of training:

1. ``pq_vae`` (``PQVAE1D``, a stage trained alone by ``hipkit fit`` and frozen here): motion <-> codes
   (B, T / f, G) of G codebooks (the release: G = 4 x 128 codes of 128 channels, f = 8).
2. The predictor: audio features (B, T, A) -> ``AudioCodeEncoder`` (B, T / f, ``audio_hidden``) (the release's
   ``ConditionEncoder`` of wav2vec features, 256); the motion context [motion x c, c] (B, T, M + 1), c (B, T) the
   context-frame flag, -> ``AudioCodeEncoder`` (B, T / f, ``context_hidden``) (the release's gated-conv motion
   encoder, 512); their concatenation conditions ``MaskedCodeTransformer`` (the release: width 512, 6 layers,
   8 heads, speaker embedding), trained by masked-token cross-entropy (``ce``) on the frozen PQ-VAE's codes.
3. The refiner (``ProbTalkRefiner``, the release's ``RTransformer``): the PQ-VAE's decoded motion, its context
   frames replaced by the context, -> Linear width + positions + speaker -> ``refiner_layers`` transformer decoder
   layers cross-attending to Linear([audio features, one-hot c]) + positions -> Linear 2 width -> ReLU -> Linear M:
   the refined motion. Trained as the release does, on the PQ-VAE's reconstruction of the ground truth plus
   N(0, ``refiner_noise``^2) (0.05), with ground-truth context frames; loss = mean L1 over the non-context frames
   (``refine_rec``) + L1 of the pose's frame differences (``refine_velocity``; the release leaves out the
   expression).

Motion context (training, both parts): with probability ``context_probability`` (the release: 64 of each batch of
128) a clip gets one window of ``context_frames`` (30) consecutive ground-truth frames at a uniform position; the
others none. Sampling (validation, test, predict; torch's global RNG, ``stochastic``): windows of ``window`` frames,
each after the first seeded by the previous one's last ``overlap`` generated frames as its context (the release's
``test_holisticbody.py``: 180-frame slices, 30 frames of overlap); per window: ``MaskedCodeTransformer.decode``
(``iterations`` 8, ``choice_temperature`` 4.5, ``temperature`` 1) -> PQ-VAE decoder -> refiner; context frames
keep the context. Loss = ce + ``refiner_weight`` (refine_rec + refine_velocity). AdamW (0.9, 0.99) lr 1e-4,
gradient norm 5 (the release's).

Fidelity choices (not the release):
- Audio: the DataModule's ``audio_features`` (not wav2vec) for the predictor's encoder and the refiner.
- The predictor and the refiner train in one fit (the release trains them in two runs, README step (b) then
  (c)): their losses share no parameter (the refiner trains on PQ-VAE reconstructions, not on predictions), so only
  the joint gradient clipping and the shared epochs couple them.
- Both condition encoders are hipkit's ``AudioCodeEncoder`` (strided convs + TCN residual stacks, no BatchNorm);
  the refiner's and predictor's speaker stylisation blocks are replaced by an added speaker embedding.
- Windows and overlaps are whole codes (multiples of f): official size ``window`` 176 (the release's VQ
  ``generate_length``), ``overlap`` 32 (for its 30; its later slices lose the overlap, an indexing slip).
- MaskGIT's cosine schedule and masked-token loss, not the release's epoch curriculum (``masked_code_transformer.py``).
Guessed: the refiner's feed-forward width 4 x width and dropout 0.1; ``context_probability`` 0.5 as a probability
(the release's fixed half batch); the refiner's loss averages all non-context channels (the release averages the
face/body/hand/expression parts' L1).
"""
from __future__ import annotations

from typing import Literal

import torch
from lightning.pytorch.cli import OptimizerCallable
from torch import nn
from torch.nn import functional as F

from hipkit.components.code_rate_encoder import AudioCodeEncoder
from hipkit.components.face import audio_features
from hipkit.components.masked_code_transformer import MaskedCodeTransformer
from hipkit.components.positional import sequence_positions
from hipkit.components.pq_vae import PQVAE1D
from hipkit.components.vqvae import code_frames
from hipkit.systems.base import FGDEncoder
from hipkit.systems.baseline import Batch, BaselineSystem


class ProbTalkRefiner(nn.Module):
    """Motion (B, T, M), audio (B, T, A), context flag (B, T), speaker (B,) -> refined motion (B, T, M)."""

    def __init__(self, motion_dim: int, audio_dim: int, width: int = 512, layers: int = 6, heads: int = 8,
                 speakers: int = 30, dropout: float = 0.1) -> None:
        super().__init__()
        self.width = width
        self.motion = nn.Linear(motion_dim, width)
        self.condition = nn.Linear(audio_dim + 2, width)
        self.speaker = nn.Embedding(speakers, width)
        self.decoder = nn.TransformerDecoder(
            nn.TransformerDecoderLayer(width, heads, 4 * width, dropout, batch_first=True), layers)
        self.head = nn.Sequential(nn.Linear(width, 2 * width), nn.ReLU(), nn.Linear(2 * width, motion_dim))

    def forward(self, motion: torch.Tensor, audio: torch.Tensor, context: torch.Tensor,
                speaker: torch.Tensor) -> torch.Tensor:
        positions = sequence_positions(motion.shape[1], self.width, motion.device)
        x = self.motion(motion) + positions + self.speaker(speaker)[:, None]
        flag = F.one_hot(context.long(), 2).to(audio)
        memory = self.condition(torch.cat([audio, flag], dim=-1)) + positions
        return self.head(self.decoder(x, memory))


class ProbTalk(BaselineSystem):
    """PQ-VAE codes predicted by a masked transformer, decoded and refined; ``predict_step`` -> {"pose", "face"}.

    Args:
        pq_vae: the frozen holistic tokeniser (stage): the layout's whole pose with ``face_dim`` face channels.
        audio_dim: audio feature width of the DataModule.
        face_dim: face channels of the data (BEAT2 100 FLAME expressions).
        audio_hidden, context_hidden: widths of the audio and motion-context encoders (the release: 256, 512).
        width, layers, heads: the predictor transformer's (the release: 512, 6, 8).
        refiner_width, refiner_layers: the refiner's (the release: 512, 6; 8 heads).
        speakers: speaker embeddings (batch["speaker"] ids must be below it).
        iterations, temperature, choice_temperature: decoding (the release: 8, 1, 4.5).
        context_frames, context_probability: training motion context (the release: 30 frames, half the clips).
        window, overlap: sampling windows and their seed frames, multiples of f (official size: 176, 32).
        refiner_noise: std of the noise on the refiner's training input (0.05).
        refiner_weight: weight of the refiner's loss.
    """

    stochastic = True  # code sampling and re-masking noise from torch's global RNG

    def __init__(
        self,
        pq_vae: PQVAE1D,
        audio_dim: int,
        face_dim: int = 100,
        audio_hidden: int = 256,
        context_hidden: int = 512,
        width: int = 512,
        layers: int = 6,
        heads: int = 8,
        refiner_width: int = 512,
        refiner_layers: int = 6,
        speakers: int = 30,
        iterations: int = 8,
        temperature: float = 1.0,
        choice_temperature: float = 4.5,
        context_frames: int = 30,
        context_probability: float = 0.5,
        window: int = 176,
        overlap: int = 32,
        refiner_noise: float = 0.05,
        refiner_weight: float = 1.0,
        gradient_clip: float | None = 5.0,
        optimizer: OptimizerCallable = torch.optim.AdamW,
        fgd: FGDEncoder | None = None,
        metrics_mode: Literal["official", "corrected"] = "official",
    ) -> None:
        super().__init__(gradient_clip=gradient_clip, optimizer=optimizer, fgd=fgd, metrics_mode=metrics_mode,
                         layout=pq_vae.layout.name)
        self.save_hyperparameters(ignore=["pq_vae", "fgd", "optimizer"])
        f = pq_vae.downsample
        if pq_vae.dim != self.layout.dim + face_dim or pq_vae.face_dim != face_dim:
            raise ValueError(f"ProbTalk: pq_vae must encode the whole pose of layout {self.layout.name!r} and "
                             f"face_dim={face_dim} face channels (group: null, face_dim: {face_dim}), got "
                             f"{pq_vae.dim} channels with face_dim={pq_vae.face_dim}")
        if window % f or overlap % f or not 0 <= overlap < window:
            raise ValueError(f"ProbTalk: window and overlap must be multiples of the PQ-VAE's down-sampling {f} "
                             f"with 0 <= overlap < window, got window={window}, overlap={overlap}")
        if not temperature > 0 or iterations < 1:
            raise ValueError(f"ProbTalk: temperature must be > 0 and iterations >= 1, got {temperature}, "
                             f"{iterations}")
        self.pq_vae, self.audio_dim, self.face_dim, self.downsample = pq_vae, audio_dim, face_dim, f
        self.speakers, self.iterations, self.temperature = speakers, iterations, temperature
        self.choice_temperature, self.context_frames = choice_temperature, context_frames
        self.context_probability, self.window, self.overlap = context_probability, window, overlap
        self.refiner_noise, self.refiner_weight = refiner_noise, refiner_weight
        motion_dim = pq_vae.dim
        self.audio_encoder = AudioCodeEncoder(audio_dim, audio_hidden, f)
        self.context_encoder = AudioCodeEncoder(motion_dim + 1, context_hidden, f)
        self.predictor = MaskedCodeTransformer(pq_vae.quantizer.codes, pq_vae.quantizer.groups,
                                               audio_hidden + context_hidden, width, layers, heads, speakers)
        self.refiner = ProbTalkRefiner(motion_dim, audio_dim, refiner_width, refiner_layers, heads, speakers)
        self.freeze_stages()

    def stages(self) -> dict[str, nn.Module]:
        """The FGD autoencoder and the PQ-VAE: trained alone first, frozen here."""
        return {**super().stages(), "pq_vae": self.pq_vae}

    def context_mask(self, b: int, frames: int, device: torch.device) -> torch.Tensor:
        """Training context flags (B, T): one window of ``context_frames`` frames in a clip with probability
        ``context_probability`` (none when the clip is shorter)."""
        mask = torch.zeros(b, frames, device=device)
        if frames < self.context_frames or self.context_frames == 0:
            return mask
        start = torch.randint(0, frames - self.context_frames + 1, (b, 1), device=device)
        offset = torch.arange(frames, device=device)[None] - start
        chosen = torch.rand(b, 1, device=device) < self.context_probability
        return ((offset >= 0) & (offset < self.context_frames) & chosen).float()

    def condition(self, audio: torch.Tensor, motion: torch.Tensor, context: torch.Tensor) -> torch.Tensor:
        """Audio (B, T, A), motion (B, T, M), context (B, T), T a multiple of f -> (B, T / f, audio + context)."""
        seen = torch.cat([motion * context[..., None], context[..., None]], dim=-1)
        return torch.cat([self.audio_encoder(audio), self.context_encoder(seen)], dim=-1)

    def generate(self, audio: torch.Tensor, motion: torch.Tensor, context: torch.Tensor,
                 speaker: torch.Tensor) -> torch.Tensor:
        """One window: audio (B, T, A), context motion (B, T, M) where context (B, T) is 1 -> motion (B, T, M)."""
        codes = self.predictor.decode(self.condition(audio, motion, context), speaker, self.iterations,
                                      self.temperature, self.choice_temperature)
        keep = context[..., None]
        coarse = motion * keep + self.pq_vae.decode(codes) * (1 - keep)
        return motion * keep + self.refiner(coarse, audio, context, speaker) * (1 - keep)

    def sample(self, audio: torch.Tensor, speaker: torch.Tensor) -> torch.Tensor:
        """Audio (B, T, A), speaker (B,) -> normalised motion (B, T, M): overlapping windows (class docstring)."""
        b, frames = audio.shape[:2]
        padded = code_frames(frames + self.downsample - 1, self.downsample, "ProbTalk")  # T rounded up to codes
        audio = F.pad(audio.transpose(1, 2), (0, padded - frames), mode="replicate").transpose(1, 2)
        motion = audio.new_zeros(b, padded, self.pq_vae.dim)
        known = audio.new_zeros(b, padded)
        start = 0
        while True:
            stop = min(start + self.window, padded)
            motion[:, start:stop] = self.generate(audio[:, start:stop], motion[:, start:stop],
                                                  known[:, start:stop], speaker)
            known[:, start:stop] = 1
            if stop == padded:
                return motion[:, :frames]
            start = stop - self.overlap

    def forward(self, batch: Batch) -> dict:
        """-> with a pose in the batch ``ce``, ``refine_rec``, ``refine_velocity``; outside training also a sampled
        "pose" (B, T, D) and "face" (B, T, F)."""
        audio, speaker = audio_features(batch, self.audio_dim), batch["speaker"]
        if int(speaker.max()) >= self.speakers:
            raise ValueError(f"ProbTalk: speaker id {int(speaker.max())} >= speakers={self.speakers}: raise speakers")
        out: dict = {}
        if "pose" in batch:
            frames = code_frames(batch["pose"].shape[1], self.downsample, "ProbTalk")
            motion = self.pq_vae.inputs({k: batch[k][:, :frames] for k in ("pose", "face") if k in batch})
            audio_clip = audio[:, :frames]
            context = self.context_mask(motion.shape[0], frames, motion.device)
            with torch.no_grad():
                codes = self.pq_vae.encode(motion)
                reconstruction = self.pq_vae.decode(codes)
            out["ce"] = self.predictor.loss(codes, self.condition(audio_clip, motion, context), speaker)
            keep = context[..., None]
            noisy = reconstruction + self.refiner_noise * torch.randn_like(reconstruction)
            refined = self.refiner(motion * keep + noisy * (1 - keep), audio_clip, context, speaker)
            free = (1 - keep).expand_as(motion)
            out["refine_rec"] = ((refined - motion).abs() * free).sum() / free.sum().clamp_min(1)
            pose_error = (refined - motion)[..., : self.layout.dim]
            out["refine_velocity"] = pose_error.diff(dim=1).abs().mean()
        if not self.training:
            out["pose"], out["face"] = self.sample(audio, speaker).split([self.layout.dim, self.face_dim], dim=-1)
        return out

    def losses(self, batch: Batch, out: dict, stage: str = "train") -> dict[str, torch.Tensor]:
        """``ce``, ``refine_rec``, ``refine_velocity`` and ``loss`` = ce + refiner_weight (rec + velocity)."""
        if "ce" not in out:
            raise ValueError(f"ProbTalk's loss needs batch['pose'] and batch['face']; batch has {sorted(batch)}")
        terms = {k: out[k] for k in ("ce", "refine_rec", "refine_velocity")}
        terms["loss"] = terms["ce"] + self.refiner_weight * (terms["refine_rec"] + terms["refine_velocity"])
        return terms
