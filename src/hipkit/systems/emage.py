"""EMAGE: "Towards Unified Holistic Co-Speech Gesture Generation via Expressive Masked Audio Gesture Modeling" (Liu
et al., CVPR 2024), as a hipkit system after its official release (PantoMatrix/PantoMatrix ``scripts/EMAGE_2024``:
``configs/emage.yaml``, ``configs/cnn_vqvae_*_30.yaml``, ``models/emage.py``, ``models/motion_representation.py``,
``emage_trainer.py``, ``utils/other_tools.py``), on the ``beat2`` layout (``Beat2DataModule``).

Stages (``hipkit.components.emage_parts``): ``face_vq`` (jaw + FLAME face), ``upper_vq``, ``hands_vq``,
``lower_vq`` (legs + translation) and ``global_motion``, trained alone first and frozen here. The system trains the
MAGE transformer (``hipkit.components.mage_transformer``) on their codes, three passes per training step as
``emage_trainer.py`` ``_g_training``:

1. full generation: every frame masked but the first ``pre_frames`` (4), words used;
2. masked gesture modelling: a random mask (B, T, D) of Bernoulli(r) per element, r = 0.05 + 0.95 epoch /
   ``mask_epochs`` (the release: epoch / epochs, 400 epochs), no word hints;
3. masked audio gesture modelling: the same mask, with word hints.

Loss: per pass, ``latent_weight`` (the release's lf = lu = lh = ll = 3) x MSE of each part's latent to its VQ code
vectors + cross-entropy of its code logits, the code terms weighted (face 0 = ``face_code_weight``, the others 1) in
pass 1 and all 1 in passes 2 and 3. Adam at lr 5e-4 (``lr_base``), betas (0.5, 0.999) (``utils/config.py``
``opt_betas``), gradient norm clipped at 0.99 (``grad_norm``), batch 64, 400 epochs in the release.

Inference (``_g_test``), deterministic (``stochastic = False``): windows of ``pose_length`` (64) frames that overlap
by ``pre_frames``; the first window's seed frames are the batch's pose (all frames masked when the batch has none),
each later window's are the previous window's decoded pose. Codes: argmax of the logits for upper / hands / lower,
the nearest code of the predicted latent for the face (the release's cf = 0 branch; argmax when
``face_code_weight`` > 0); each later window drops its ``pre_frames`` seed codes. The codes of the whole clip go
through the frozen decoders (``EmageParts.decode``): pose (B, T, 333), face (B, T, F), translation from
``global_motion`` integrated from the batch's first frame (0, the mean, without a pose).
In evaluation ``forward`` also returns pass 1's losses (on the whole clip).

Official size (``configs/emage.yaml``): hidden 768, 4 heads, ff 1536, audio_f = motion_f 256, word_dims 300,
vocabulary 11195, 25 speakers, 64-frame windows. Parameters: hipkit 128,716,949 in the transformer at audio_dim 42
(word embeddings 2 x 3.36 M, word-hint decoder 56.7 M, face decoder 28.4 M, part decoders 3 x 7.09 M, self-encoder
4.73 M: the release's module sizes) + 11,455,400 in the five stages. The release's ``MAGE_Transformer`` built from
``models/emage.py`` holds 146,318,233, of which 11,817,984 are its two template layers (``transformer_de_layer``,
``transformer_en_layer``, registered but only copied) and 2 x 3,327,360 its ``WavEncoder``s (hipkit's audio TCNs:
2 x 634,112); used: 134,500,249; its five stages hold 14,175,402. CPU size (``recipes/emage.yaml``): 2,459,085
trainable (vocabulary 512) + 503,080 in the stages.

Fidelity notes (not the release):
- Audio: the DataModule's per-frame features (hipkit's librosa features by default), not onset + amplitude of the
  16 kHz waveform; words: the DataModule's vocabulary (fastText-initialised); speakers: the data's speaker ids.
- Pose: the layout's normalised 333-d vector as the transformer's motion input (no foot contacts); the seed frames of
  later windows are the decoded normalised pose, with the translation of ``global_motion`` (the release rebuilds
  them from the lower VQ's translation velocity).
- Clips are not cropped to a multiple of 8 frames, and the last window may be shorter than ``pose_length`` (the
  release drops the remainder); generation needs T > ``pre_frames``.
- No learning-rate schedule (the release's step policy decays at ``decay_epochs`` 9999, after its 400 epochs).
- The release's geodesic / velocity pose losses are created by its trainer but not used in ``_g_training``; none here.
"""
from __future__ import annotations

from typing import Literal

import torch
from lightning.pytorch.cli import OptimizerCallable
from torch.nn import functional as F

from hipkit.components.emage_parts import EmageParts
from hipkit.components.face import audio_features
from hipkit.components.global_motion import GlobalMotion
from hipkit.components.mage_transformer import MAGETransformer
from hipkit.components.vqvae import VQVAE1D
from hipkit.systems.base import FGDEncoder
from hipkit.systems.baseline import Batch, BaselineSystem

PASSES = ("full", "self", "word")


def mask_ratio(epoch: int, epochs: int) -> float:
    """The release's masked-gesture ratio: 0.05 + 0.95 min(epoch / epochs, 1)."""
    return 0.05 + 0.95 * min(epoch / epochs, 1.0)


def seed_mask(shape: torch.Size, pre_frames: int, device: torch.device) -> torch.Tensor:
    """(B, T, D) bool: True (masked) on every frame from ``pre_frames`` on."""
    mask = torch.ones(shape, dtype=torch.bool, device=device)
    mask[:, :pre_frames] = False
    return mask


class PartCodeTrainer(BaselineSystem):
    """EMAGE's trainer (``emage_trainer.py``: the three passes, the losses, the windowed inference; module docstring)
    around a network over the codes of the five frozen part stages: EMAGE's MAGE transformer, or MambaTalk's scans
    (``hipkit.systems.mambatalk``). Subclasses build the network and save their own hyperparameters.

    Args:
        parts: the five stages (``EmageParts``).
        network: ``(audio (B, T, A), words (B, T), speaker (B,), pose (B, T, D), mask (B, T, D)[, use_word])`` ->
            {"latent": {part: (B, T, C)}, "logits": {part: (B, T, codes)}}.
        audio_dim: audio feature width of the DataModule.
        pose_length: the window (and the positional period) of training and inference (64).
        pre_frames: seed frames of full generation (4).
        mask_epochs: epochs over which the mask ratio grows from 0.05 to 1 (the release's ``epochs``).
        latent_weight: weight of each part's latent MSE (3).
        face_code_weight: weight of the face cross-entropy in the full-generation pass (0); 0 also decodes the face
            from its latent's nearest code.
    """

    stochastic = False  # argmax / nearest codes: the same output every call

    def __init__(self, parts: EmageParts, network: torch.nn.Module, audio_dim: int, pose_length: int,
                 pre_frames: int, mask_epochs: int, latent_weight: float, face_code_weight: float,
                 gradient_clip: float | None, optimizer: OptimizerCallable, fgd: FGDEncoder | None,
                 metrics_mode: Literal["official", "corrected"]) -> None:
        super().__init__(gradient_clip=gradient_clip, optimizer=optimizer, fgd=fgd, metrics_mode=metrics_mode,
                         layout=parts.layout.name)
        if not 0 <= pre_frames < pose_length or mask_epochs < 1:
            raise ValueError(f"{type(self).__name__} needs 0 <= pre_frames < pose_length and mask_epochs >= 1, got "
                             f"pre_frames={pre_frames}, pose_length={pose_length}, mask_epochs={mask_epochs}")
        self.parts, self.network = parts, network
        self.audio_dim, self.pose_length, self.pre_frames = audio_dim, pose_length, pre_frames
        self.mask_epochs = mask_epochs
        self.latent_weight, self.face_code_weight = latent_weight, face_code_weight
        self.freeze_stages()

    def stages(self) -> dict[str, torch.nn.Module]:
        """The FGD autoencoder and the five part stages: trained alone first, frozen here."""
        parts = {f"{part}_vq": vq for part, vq in self.parts.vqs.items()}
        return {**super().stages(), **parts, "global_motion": self.parts.global_motion}

    def codes(self, out: dict[str, dict[str, torch.Tensor]]) -> dict[str, torch.Tensor]:
        """A transformer output -> {part: codes (B, T)}: argmax of the logits; the face's nearest code of its latent
        unless ``face_code_weight`` > 0."""
        codes = {p: logits.argmax(dim=-1) for p, logits in out["logits"].items()}
        if not self.face_code_weight:
            codes["face"] = self.parts.vqs["face"].quantizer.nearest(out["latent"]["face"])
        return codes

    def generate(self, audio: torch.Tensor, words: torch.Tensor, speaker: torch.Tensor,
                 pose: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor]:
        """Windowed full generation (module docstring): -> pose (B, T, D), face (B, T, F)."""
        (b, frames), length, seed_frames = audio.shape[:2], self.pose_length, self.pre_frames
        if frames <= seed_frames:
            raise ValueError(f"EMAGE generates clips longer than pre_frames={seed_frames}, got {frames} frames")
        root = self.parts.global_motion.root
        motion = pose if pose is not None else audio.new_zeros(b, frames, self.layout.dim)
        seed = motion[:, :seed_frames] if pose is not None else None
        pieces: dict[str, list[torch.Tensor]] = {p: [] for p in self.parts.vqs}
        begin = 0
        while True:
            end = min(begin + length, frames)
            window = motion[:, begin:end].clone()
            mask = torch.ones_like(window, dtype=torch.bool)
            if seed is not None:
                window[:, :seed_frames], mask[:, :seed_frames] = seed, False
            codes = self.codes(self.network(audio[:, begin:end], words[:, begin:end], speaker, window, mask))
            for part, c in codes.items():
                pieces[part].append(c[:, 0 if begin == 0 else seed_frames:])
            if end == frames:
                break
            seed = self.parts.decode(codes, window[:, 0, root])[0][:, -seed_frames:]
            begin = end - seed_frames
        start = pose[:, 0, root] if pose is not None else audio.new_zeros(b, len(root))
        return self.parts.decode({p: torch.cat(c, dim=1) for p, c in pieces.items()}, start)

    def forward(self, batch: Batch) -> dict:
        """-> with a pose in the batch {"targets": {part: (codes, vectors)}, "full"[, "self", "word"]: transformer
        outputs}; outside training also the generated "pose" (B, T, D) and "face" (B, T, F)."""
        audio, words, speaker = audio_features(batch, self.audio_dim), batch["word"], batch["speaker"]
        out: dict = {}
        if "pose" in batch:
            pose = batch["pose"]
            out["targets"] = self.parts.targets(batch)
            out["full"] = self.network(audio, words, speaker, pose, seed_mask(pose.shape, self.pre_frames, pose.device))
            if self.training:
                mask = torch.rand(pose.shape, device=pose.device) < mask_ratio(self.current_epoch, self.mask_epochs)
                out["self"] = self.network(audio, words, speaker, pose, mask, use_word=False)
                out["word"] = self.network(audio, words, speaker, pose, mask, use_word=True)
        if not self.training:
            out["pose"], out["face"] = self.generate(audio, words, speaker, batch.get("pose"))
        return out

    def losses(self, batch: Batch, out: dict, stage: str = "train") -> dict[str, torch.Tensor]:
        """``latent_<pass>``, ``code_<pass>`` for each pass run, and ``loss`` their sum (class docstring)."""
        terms = {}
        for name in (p for p in PASSES if p in out):
            latent = code = 0.0
            for part, (codes, vectors) in out["targets"].items():
                latent = latent + F.mse_loss(out[name]["latent"][part], vectors)
                weight = self.face_code_weight if name == "full" and part == "face" else 1.0
                if weight:
                    code = code + weight * F.cross_entropy(out[name]["logits"][part].flatten(0, 1), codes.flatten())
            terms[f"latent_{name}"] = self.latent_weight * latent
            terms[f"code_{name}"] = torch.as_tensor(code, device=batch["pose"].device)
        terms["loss"] = sum(terms.values())
        return terms


class EMAGE(PartCodeTrainer):
    """EMAGE's MAGE transformer over five frozen part stages; ``predict_step`` -> {"pose", "face"}.

    Args:
        face_vq, upper_vq, hands_vq, lower_vq, global_motion: the stages (``hipkit.components.emage_parts``).
        audio_dim: audio feature width of the DataModule.
        vocab_size: word vocabulary of the DataModule.
        speakers: speaker embeddings (the release: 25).
        hidden, heads, audio_f, motion_f, word_dim, face_layers, word_layers, self_layers, part_layers,
            motion_layers: ``MAGETransformer``'s sizes (module docstring: the official ones are its defaults).
        pose_length, pre_frames, mask_epochs, latent_weight, face_code_weight: as ``PartCodeTrainer``'s.
    """

    def __init__(
        self,
        face_vq: VQVAE1D,
        upper_vq: VQVAE1D,
        hands_vq: VQVAE1D,
        lower_vq: VQVAE1D,
        global_motion: GlobalMotion,
        audio_dim: int,
        vocab_size: int,
        speakers: int = 25,
        hidden: int = 768,
        heads: int = 4,
        audio_f: int = 256,
        motion_f: int = 256,
        word_dim: int = 300,
        face_layers: int = 4,
        word_layers: int = 8,
        self_layers: int = 1,
        part_layers: int = 1,
        motion_layers: int = 3,
        pose_length: int = 64,
        pre_frames: int = 4,
        mask_epochs: int = 400,
        latent_weight: float = 3.0,
        face_code_weight: float = 0.0,
        gradient_clip: float | None = 0.99,
        optimizer: OptimizerCallable = torch.optim.Adam,
        fgd: FGDEncoder | None = None,
        metrics_mode: Literal["official", "corrected"] = "official",
    ) -> None:
        parts = EmageParts(face_vq, upper_vq, hands_vq, lower_vq, global_motion)
        network = MAGETransformer(parts.layout.dim, audio_dim, vocab_size, speakers, parts.code_dim, parts.codes,
                                  hidden, heads, audio_f, motion_f, word_dim, face_layers, word_layers, self_layers,
                                  part_layers, motion_layers, pose_length)
        super().__init__(parts, network, audio_dim, pose_length, pre_frames, mask_epochs, latent_weight,
                         face_code_weight, gradient_clip, optimizer, fgd, metrics_mode)
        self.save_hyperparameters(ignore=["face_vq", "upper_vq", "hands_vq", "lower_vq", "global_motion", "fgd",
                                          "optimizer"])
