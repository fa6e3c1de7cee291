"""MambaTalk: "MambaTalk: Efficient Holistic Gesture Synthesis with Selective State Space Models" (Xu et al., 2024),
as a hipkit system after its official release (kkakkkka/MambaTalk: ``configs/mambatalk.yaml``, ``models/mambatalk.py``,
``models/mamba_block.py``, ``mambatalk_trainer.py``), on the ``beat2`` layout (``Beat2DataModule``).

MambaTalk keeps EMAGE's stages, training and inference (its trainer is EMAGE's ``_g_training`` / ``_g_test``) and
replaces the MAGE transformer by global and local Mamba scans (``hipkit.components.mambatalk_net``). So this system
is ``hipkit.systems.emage.PartCodeTrainer``, EMAGE's trainer (read that module's docstring: the five frozen part
stages ``face_vq, upper_vq, hands_vq, lower_vq, global_motion``; three passes per step: full generation with 4 seed
frames, masked gestures without and with words, mask ratio 0.05 -> 1 over ``mask_epochs``; latent MSE x
``latent_weight`` + code cross-entropy, the face's off in the full pass; deterministic windowed inference from
argmax codes, the face's nearest code) with ``MambaTalkNet`` as its network.

Release settings (``configs/mambatalk.yaml``, ``utils/config.py``): hidden 768, audio_f 512, motion_f 256, 256 codes,
pose_length 64, pre_frames 4, batch 64, Adam lr 5e-4 (``lr_base``) betas (0.5, 0.999), gradient norm 0.99, 200
epochs (so ``mask_epochs`` 200), ll = lf = lu = lh = 3, cl = cu = ch = 1, cf = 0; the part VQs are EMAGE's
(``cnn_vqvae_*_30.yaml``, its ``pretrained/`` weights). Parameters at that size (vocabulary 11195, audio_dim 42):
``MambaTalkNet`` 136,748,181 (the release's 3.55 M unused ``face_q_self_attn`` not built; hipkit's audio TCNs for
its ``WavEncoder``s) + 11,455,400 in the stages.

Fidelity notes: those of EMAGE here and of ``MambaTalkNet``; the scans run the PyTorch selective scan on CPU
(``mamba_ssm``'s kernels when installed, on CUDA). Guessed: nothing beyond EMAGE's; the release's test-time
evaluation settings (``test_period`` 10 from epoch 70) are not modelled.
"""
from __future__ import annotations

from typing import Literal

import torch
from lightning.pytorch.cli import OptimizerCallable

from hipkit.components.emage_parts import EmageParts
from hipkit.components.global_motion import GlobalMotion
from hipkit.components.mambatalk_net import MambaTalkNet
from hipkit.components.vqvae import VQVAE1D
from hipkit.systems.base import FGDEncoder
from hipkit.systems.emage import PartCodeTrainer


class MambaTalk(PartCodeTrainer):
    """EMAGE's system with MambaTalk's network; ``predict_step`` -> {"pose", "face"}.

    Args:
        face_vq, upper_vq, hands_vq, lower_vq, global_motion: the stages (``hipkit.components.emage_parts``).
        audio_dim, vocab_size: the DataModule's audio feature width and word vocabulary.
        speakers, hidden, heads, audio_f, motion_f, word_dim, face_layers, word_layers, motion_layers, part_heads:
            ``MambaTalkNet``'s sizes (its defaults are the official ones).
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
        audio_f: int = 512,
        motion_f: int = 256,
        word_dim: int = 300,
        face_layers: int = 4,
        word_layers: int = 8,
        motion_layers: int = 3,
        part_heads: int = 8,
        pose_length: int = 64,
        pre_frames: int = 4,
        mask_epochs: int = 200,
        latent_weight: float = 3.0,
        face_code_weight: float = 0.0,
        gradient_clip: float | None = 0.99,
        optimizer: OptimizerCallable = torch.optim.Adam,
        fgd: FGDEncoder | None = None,
        metrics_mode: Literal["official", "corrected"] = "official",
    ) -> None:
        parts = EmageParts(face_vq, upper_vq, hands_vq, lower_vq, global_motion)
        network = MambaTalkNet(parts.layout.dim, audio_dim, vocab_size, speakers, parts.code_dim, parts.codes,
                               hidden, heads, audio_f, motion_f, word_dim, face_layers, word_layers, motion_layers,
                               part_heads, pose_length)
        super().__init__(parts, network, audio_dim, pose_length, pre_frames, mask_epochs, latent_weight,
                         face_code_weight, gradient_clip, optimizer, fgd, metrics_mode)
        self.save_hyperparameters(ignore=["face_vq", "upper_vq", "hands_vq", "lower_vq", "global_motion", "fgd",
                                          "optimizer"])
