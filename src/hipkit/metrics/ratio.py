"""``SumRatio``: the torchmetrics base of the per-file metrics: value = Σ numerator / Σ denominator over files."""
from __future__ import annotations

import torch
from torchmetrics import Metric


class SumRatio(Metric):
    """Σ ``numerator`` / Σ ``denominator`` over every ``update`` (float64 scalar states, summed across processes).

    A subclass sets ``higher_is_better``, adds to ``self.numerator`` / ``self.denominator`` in ``update`` (e.g. a
    file's score times its weight / the weight) and may reword ``nothing_scored``, the error ``compute`` raises
    while the denominator is 0.
    """

    is_differentiable = False
    full_state_update = False
    nothing_scored = "called before any update"

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.add_state("numerator", torch.zeros((), dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("denominator", torch.zeros((), dtype=torch.float64), dist_reduce_fx="sum")

    def compute(self) -> torch.Tensor:
        if self.denominator == 0:
            raise ValueError(f"{type(self).__name__}.compute: {self.nothing_scored}")
        return self.numerator / self.denominator
