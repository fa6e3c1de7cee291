"""SRGR, semantic-relevant gesture recall (BEAT v1, ``utils/metric.py`` ``SRGR``)."""
from __future__ import annotations

import torch

from hipkit.metrics.modes import check_mode
from hipkit.metrics.ratio import SumRatio


def srgr_hits(
    pred: torch.Tensor,
    target: torch.Tensor,
    semantic: torch.Tensor | None,
    threshold: float = 4.0,
    normaliser: float = 0.165,
    joints: int = 47,
    mode: str = "official",
) -> torch.Tensor:
    """Semantic-weighted joint hits of one sequence, summed: a scalar; divide by T·joints for the file's rate.

    pred, target (T, 3·joints) de-normalised Euler angles in degrees; semantic (T,) scores in [0, 1].
    A joint hits when its error is below ``threshold``: ``official`` = L1 over the 3 Euler angles (BEAT code),
    ``corrected`` = L2 norm of the triplet (the paper's ‖·‖₂ form). A hit weighs ``semantic[t] / normaliser``
    (0.165 = BEAT's "pre-calculated average" score, so rates can exceed 1); ``semantic=None`` gives the
    unweighted PCK (weight 1, no normaliser).
    """
    check_mode(mode)
    if pred.shape != target.shape or pred.ndim != 2 or pred.shape[1] != 3 * joints:
        raise ValueError(
            f"SRGR expects pred and target of shape (T, {3 * joints}) ({joints} joints x 3), "
            f"got {tuple(pred.shape)} and {tuple(target.shape)}"
        )
    diff = (pred - target).double().view(pred.shape[0], joints, 3)
    error = diff.abs().sum(-1) if mode == "official" else diff.norm(dim=-1)
    hits = (error < threshold).double()
    if semantic is None:
        return hits.sum()
    if semantic.shape != (pred.shape[0],):
        raise ValueError(f"semantic must have shape ({pred.shape[0]},) to match the poses, got {tuple(semantic.shape)}")
    return (hits * semantic.double()[:, None]).sum() / normaliser


class SRGR(SumRatio):
    """SRGR over files, weighted by frame count: Σ weighted hits / (Σ T · joints).

    ``update(pred, target, semantic)``: pred, target (B, T, 141) de-normalised degrees, semantic (B, T) or None;
    each batch row is one whole file (test batches are B = 1).
    Equals the official ``SRGR.avg()`` (per-file rate · T summed, divided by Σ T).
    """

    higher_is_better = True

    def __init__(
        self, threshold: float = 4.0, normaliser: float = 0.165, joints: int = 47, mode: str = "official", **kwargs
    ) -> None:
        super().__init__(**kwargs)
        check_mode(mode)
        self.threshold, self.normaliser, self.joints, self.mode = threshold, normaliser, joints, mode

    def update(self, pred: torch.Tensor, target: torch.Tensor, semantic: torch.Tensor | None = None) -> None:
        if pred.ndim != 3:
            raise ValueError(f"SRGR.update expects (B, T, {3 * self.joints}) poses, got {tuple(pred.shape)}")
        for b in range(pred.shape[0]):
            sem = None if semantic is None else semantic[b]
            self.numerator += srgr_hits(
                pred[b], target[b], sem, self.threshold, self.normaliser, self.joints, self.mode
            )
            self.denominator += pred.shape[1] * self.joints  # joint-frames
