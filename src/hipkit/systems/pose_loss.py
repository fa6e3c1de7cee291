"""The pose term of a system's reconstruction loss: L1 on every channel, or geodesic on a 6D layout's rotations.

``pose_error(pred, target, layout, kind, mean, std)``: pred, target (B, T, D) in the data's (normalised) units ->
a scalar.

- ``"l1"``: mean |pred - target| over every channel (what HIP and the BEAT baselines train with).
- ``"geodesic"`` (layouts with ``rotation == "rot6d"``, e.g. ``beat2``): the mean over (B, T, J) of the angle in
  radians between each joint's predicted and target rotation (``hipkit.data.rotations.geodesic_distance``, after
  Gram-Schmidt of the 6D values), plus the mean L1 of the channels that are not rotations (the translation). The
  6D values are de-normalised first (``x * std + mean``, the data's pose statistics) when ``mean``/``std`` are given,
  since an angle is only defined on the rotation's own values.
"""
from __future__ import annotations

from typing import Literal

import torch

from hipkit.data.layout import PoseLayout
from hipkit.data.rotations import geodesic_distance, rot6d_to_matrix

PoseLoss = Literal["l1", "geodesic"]


def pose_error(pred: torch.Tensor, target: torch.Tensor, layout: PoseLayout, kind: PoseLoss = "l1",
               mean: torch.Tensor | None = None, std: torch.Tensor | None = None) -> torch.Tensor:
    """Scalar pose error of pred vs target (B, T, D); see the module docstring."""
    if kind == "l1":
        return (pred - target).abs().mean()
    if kind != "geodesic":
        raise ValueError(f"pose loss must be 'l1' or 'geodesic', got {kind!r}")
    if layout.rotation != "rot6d":
        raise ValueError(f"the geodesic pose loss needs a 6D layout; layout {layout.name!r} holds "
                         f"{layout.rotation} rotations (use 'l1')")
    if mean is not None and std is not None:
        pred, target = pred * std.to(pred) + mean.to(pred), target * std.to(target) + mean.to(target)
    rotations = torch.as_tensor(layout.rotation_columns, device=pred.device)
    joints = len(layout.joints)

    def matrices(x: torch.Tensor) -> torch.Tensor:
        return rot6d_to_matrix(x[..., rotations].reshape(*x.shape[:-1], joints, 6))

    error = geodesic_distance(matrices(pred), matrices(target)).mean()
    if len(rotations) < layout.dim:
        rest = torch.arange(len(rotations), layout.dim, device=pred.device)
        error = error + (pred[..., rest] - target[..., rest]).abs().mean()
    return error
