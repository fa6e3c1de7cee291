"""A system whose test metrics are known in advance, for the ablation runner's tests (data: ``toy_system.ToyData``).

``ScoreSystem(level)`` trains one weight for a few steps (so a checkpoint exists) and logs
``test/score = level + seed`` (the seed of ``seed_everything``, read from ``PL_GLOBAL_SEED``) and
``test/other = 2 * level``: a table's values and deltas can be computed by hand. While the file ``fail_if_exists``
exists, training fails in its first step (to test failure reports and reruns).
"""
from __future__ import annotations

import os
from pathlib import Path

import lightning as L
import torch


class ScoreSystem(L.LightningModule):
    def __init__(self, level: float = 1.0, fail_if_exists: str | None = None) -> None:
        super().__init__()
        self.level = level
        self.fail_if_exists = fail_if_exists
        self.weight = torch.nn.Parameter(torch.ones(1))

    def training_step(self, batch: list[torch.Tensor], batch_idx: int) -> torch.Tensor:
        if self.fail_if_exists and Path(self.fail_if_exists).exists():
            raise RuntimeError(f"toy failure: {self.fail_if_exists} exists")
        x, y = batch
        return (x.sum(dim=1, keepdim=True) * self.weight - y).pow(2).mean()

    def test_step(self, batch: list[torch.Tensor], batch_idx: int) -> None:
        self.log("test/score", self.level + int(os.environ.get("PL_GLOBAL_SEED", "0")))
        self.log("test/other", 2 * self.level)

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return torch.optim.SGD(self.parameters(), lr=0.01)
