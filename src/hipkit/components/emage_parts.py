"""EMAGE's part tokenisers on BEAT2 (Liu et al., CVPR 2024; PantoMatrix/PantoMatrix ``scripts/EMAGE_2024``:
``configs/cnn_vqvae_{face,upper,hands,lower_foot}_30.yaml``, ``emage_trainer.py`` ``_load_data`` / ``_g_test``).

Five stages, each trained alone by ``hipkit fit`` before the system that holds them, then frozen; a system takes
them as the constructor arguments ``face_vq, upper_vq, hands_vq, lower_vq, global_motion`` (``VQVAE1D``,
``GlobalMotion``) and wraps them in ``EmageParts``:

======== ==================================== ======= =====================================================
stage    layout channels (``beat2``)          release official size (``VQVAE1D`` / ``GlobalMotion``)
======== ==================================== ======= =====================================================
face_vq  group jaw (6) + batch["face"] (100)  106     hidden 256, code_dim 256, codes 256, downsample 1,
                                                      residual_layers 2 (``vae_layer: 2``), lr 3e-4
upper_vq group upper (78)                     78      as face_vq
hands_vq group hands (180)                    180     as face_vq
lower_vq groups lower + translation (57)      61      as face_vq with residual_layers 4 (``vae_layer: 4``)
global_motion group lower (54) -> translation 61      hidden 256, residual_layers 6
======== ==================================== ======= =====================================================

``targets(batch)``: each VQ's codes (B, T) and code vectors (B, T, C) (the release's ``map2index`` /
``map2latent``). ``decode(codes, start)``: the frozen decoders' outputs written back into their columns of the
layout's pose (the face's last channels are the face), the eyes left at 0 (the normalised data's mean eye rotation;
the release leaves them at the identity), and the translation replaced by ``global_motion``'s from the decoded legs,
integrated from ``start`` (the release: the ground truth's first frame).

Fidelity notes:
- lower_vq: the release's lower part (``beat_sep_lower.py``, ``emage_trainer.py`` ``_load_data``) is the 54 leg
  channels + the translation (the npz's ``trans``, metres) + 4 foot contacts (feet joints 7, 8, 10, 11 moving less
  than 0.01 m per frame) = 61. BEAT2's layout holds no contacts: lower_vq encodes the legs and the layout's
  normalised translation (57). Its translation channels only shape the lower codes; the output translation is
  global_motion's, as in the release's test (which reads channels 54:57 as a velocity only for its window seeds).
- Losses: ``VQVAE1D``'s (L1 + velocity L1 + commitment, EMA codebook), not the release's trainers' (``ae_trainer``,
  ``aeface_trainer``, ``aelowerfoot_trainer``: geodesic rotation loss, velocity and acceleration L1, contact MSE,
  SMPL-X vertex terms, codebook + commitment loss); Adam's default betas (the release: 0.5, 0.999).
"""
from __future__ import annotations

import torch
from torch import nn

from hipkit.components.global_motion import GlobalMotion
from hipkit.components.vqvae import VQVAE1D

PARTS = {"face": ["jaw"], "upper": ["upper"], "hands": ["hands"], "lower": ["lower", "translation"]}


class EmageParts(nn.Module):
    """The four frozen part VQ-VAEs (``PARTS``) and the global-motion model over the ``beat2`` layout."""

    def __init__(self, face_vq: VQVAE1D, upper_vq: VQVAE1D, hands_vq: VQVAE1D, lower_vq: VQVAE1D,
                 global_motion: GlobalMotion) -> None:
        super().__init__()
        self.vqs = nn.ModuleDict({"face": face_vq, "upper": upper_vq, "hands": hands_vq, "lower": lower_vq})
        self.global_motion, self.layout = global_motion, face_vq.layout
        for part, groups in PARTS.items():
            vq = self.vqs[part]
            columns = torch.cat([torch.from_numpy(vq.layout.groups[g]) for g in groups]).sort().values
            if vq.layout.name != "beat2" or not torch.equal(vq.columns.cpu(), columns):
                raise ValueError(f"{part}_vq must encode groups {groups} of layout 'beat2' ({len(columns)} "
                                 f"channels), got {len(vq.columns)} channels of layout {vq.layout.name!r}")
            if vq.downsample != 1 or (part == "face") != (vq.face_dim > 0):
                raise ValueError(f"{part}_vq needs downsample 1 (EMAGE's frame-rate codes) and "
                                 f"{'face_dim > 0 (the FLAME expressions)' if part == 'face' else 'face_dim 0'}, "
                                 f"got downsample {vq.downsample}, face_dim {vq.face_dim}")
        shapes = {(vq.quantizer.codes, vq.quantizer.code_dim) for vq in self.vqs.values()}
        if len(shapes) != 1:
            raise ValueError(f"the part VQs need the same codes and code_dim (one head size), got {sorted(shapes)}")
        if global_motion.layout is not self.layout:
            raise ValueError(f"global_motion.layout={global_motion.layout.name!r} must be 'beat2'")
        (self.codes, self.code_dim), = shapes
        self.face_dim = face_vq.face_dim

    @torch.no_grad()
    def targets(self, batch: dict[str, torch.Tensor]) -> dict[str, tuple[torch.Tensor, torch.Tensor]]:
        """batch (pose (B, T, 333), face (B, T, F)) -> {part: (codes (B, T), code vectors (B, T, C))}."""
        out = {}
        for part, vq in self.vqs.items():
            codes = vq.encode(vq.inputs(batch))
            out[part] = codes, vq.quantizer.lookup(codes)
        return out

    def decode(self, codes: dict[str, torch.Tensor], start: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """{part: codes (B, T)}, the first frame's translation start (B, 3) -> pose (B, T, 333), face (B, T, F)."""
        first = codes["face"]
        pose = first.new_zeros(*first.shape, self.layout.dim, dtype=start.dtype)
        for part, vq in self.vqs.items():
            decoded = vq.decode(codes[part])
            pose[..., vq.columns] = decoded[..., :len(vq.columns)]
            if part == "face":
                face = decoded[..., len(vq.columns):]
        translation = self.global_motion.translation(pose[..., self.global_motion.legs], start)
        pose[..., self.global_motion.root] = translation
        return pose, face
