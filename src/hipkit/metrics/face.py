"""Face metrics: HIP's LAD / FAD on ARKit blendshapes (HIP §IV) and BEAT2 vertex MSE / LVD (EMAGE's)."""
from __future__ import annotations

from collections.abc import Sequence

import torch

from hipkit.metrics.ratio import SumRatio

LIP_PREFIXES = ("jaw", "mouth")
SPACES, REDUCTIONS, LVD_FORMS = ("raw", "normalised"), ("mean", "sum_dims"), ("evt", "e24")


def lip_indices(face_names: Sequence[str], prefixes: Sequence[str] = LIP_PREFIXES) -> list[int]:
    """Indices of the blendshapes whose name starts with one of ``prefixes`` (case-insensitive)."""
    picked = [i for i, name in enumerate(face_names) if name.lower().startswith(tuple(p.lower() for p in prefixes))]
    if not picked:
        raise ValueError(f"no face channel name starts with {tuple(prefixes)}; names are {list(face_names)}")
    return picked


class _SumCount(SumRatio):
    """value = Σ error (numerator) / Σ count (denominator) over files."""

    higher_is_better = False

    @staticmethod
    def _check(pred: torch.Tensor, target: torch.Tensor, what: str) -> None:
        if pred.shape != target.shape or pred.ndim < 3:
            raise ValueError(f"{what}: pred and target must both be (B, T, ...), got {tuple(pred.shape)} and {tuple(target.shape)}")


class FAD(_SumCount):
    """Facial average distance: MSE over the selected blendshapes (all of them by default).

    ``update(pred, target)``: (B, T, F) blendshape weights in raw (file) units. ``space="normalised"`` first applies
    ``(x − mean) / std`` with the given (F,) statistics. ``reduction="mean"``: Σ(ĉ − c)² / (T · dims);
    ``"sum_dims"``: Σ(ĉ − c)² / T. Fidelity: the paper only says "mean squared error"; which space and reduction
    gave its scales (LAD 0.04-0.07, FAD 0.36-0.71) is **uncertain**; report which one was used.
    """

    def __init__(
        self,
        dims: Sequence[int] | None = None,
        space: str = "raw",
        reduction: str = "mean",
        mean: Sequence[float] | torch.Tensor | None = None,
        std: Sequence[float] | torch.Tensor | None = None,
        **kwargs,
    ) -> None:
        super().__init__(**kwargs)
        if space not in SPACES or reduction not in REDUCTIONS:
            raise ValueError(f"space must be one of {SPACES} and reduction one of {REDUCTIONS}, got {space!r}, {reduction!r}")
        if space == "normalised" and (mean is None or std is None):
            raise ValueError("space='normalised' needs the face mean and std (F,)")
        self.dims = None if dims is None else list(dims)
        self.space, self.reduction = space, reduction
        self.norm = None if space == "raw" else (torch.as_tensor(mean).double(), torch.as_tensor(std).double())

    def update(self, pred: torch.Tensor, target: torch.Tensor) -> None:
        self._check(pred, target, type(self).__name__)
        pred, target = pred.double(), target.double()
        if self.norm is not None:
            mean, std = (s.to(pred.device) for s in self.norm)
            pred, target = (pred - mean) / std, (target - mean) / std
        if self.dims is not None:
            if max(self.dims) >= pred.shape[-1]:
                raise ValueError(f"face channel {max(self.dims)} selected but faces have {pred.shape[-1]} channels")
            pred, target = pred[..., self.dims], target[..., self.dims]
        self.numerator += ((pred - target) ** 2).sum()
        frames = pred.shape[0] * pred.shape[1]
        self.denominator += frames * pred.shape[-1] if self.reduction == "mean" else frames


class LAD(FAD):
    """Lip average distance: ``FAD`` restricted to the blendshapes named ``jaw*`` or ``mouth*``.

    With the 52 ARKit names these are 27 channels: jawForward, jawLeft, jawRight, jawOpen, mouthClose, mouthFunnel,
    mouthPucker, mouthLeft, mouthRight, mouthSmileLeft/Right, mouthFrownLeft/Right, mouthDimpleLeft/Right,
    mouthStretchLeft/Right, mouthRollLower/Upper, mouthShrugLower/Upper, mouthPressLeft/Right,
    mouthLowerDownLeft/Right, mouthUpperUpLeft/Right. ``face_names`` = the JSON ``names`` list (DataModule
    ``face_names``); ``prefixes`` makes the set configurable.
    """

    def __init__(self, face_names: Sequence[str], prefixes: Sequence[str] = LIP_PREFIXES, **kwargs) -> None:
        super().__init__(dims=lip_indices(face_names, prefixes), **kwargs)


class FaceVertexMSE(_SumCount):
    """BEAT2 face vertex MSE: Σ(pred − gt)² / Σ(T · C) over files; ``update`` takes (B, T, V, 3) or (B, T, C)
    vertices (SMPL-X with only expression and jaw active). Printed ×10⁻⁸ in EMAGE."""

    def update(self, pred: torch.Tensor, target: torch.Tensor) -> None:
        self._check(pred, target, "FaceVertexMSE")
        self.numerator += ((pred.double() - target.double()) ** 2).sum()
        self.denominator += pred[0].numel() * pred.shape[0]


class LVD(_SumCount):
    """BEAT2 lip/face vertex velocity difference; ``update(pred, target)`` with (B, T, V, 3) or (B, T, C) vertices.

    ``form="evt"`` (emage_evaltools): Σ|Δpred − Δgt| / Σ(T · C), Δ = first time difference (the denominator uses
    T frames, not T − 1: **uncertain**). ``form="e24"`` (EMAGE 2024 code behind the published numbers, quirk Q14):
    per file mean|(pred[1:] − gt[:-1]) − (gt[1:] − gt[:-1])| · T, divided by Σ T. Printed ×10⁻⁵ in EMAGE.
    """

    def __init__(self, form: str = "evt", **kwargs) -> None:
        super().__init__(**kwargs)
        if form not in LVD_FORMS:
            raise ValueError(f"form must be one of {LVD_FORMS}, got {form!r}")
        self.form = form

    def update(self, pred: torch.Tensor, target: torch.Tensor) -> None:
        self._check(pred, target, "LVD")
        pred, target = pred.double().flatten(2), target.double().flatten(2)
        gt_step = target[:, 1:] - target[:, :-1]
        for p, g, g_step in zip(pred, target, gt_step):
            if self.form == "evt":
                self.numerator += ((p[1:] - p[:-1]) - g_step).abs().sum()
                self.denominator += p.numel()
            else:
                self.numerator += ((p[1:] - g[:-1]) - g_step).abs().mean() * p.shape[0]
                self.denominator += p.shape[0]
