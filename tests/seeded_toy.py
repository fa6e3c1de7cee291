"""A toy system whose results depend on the random generators, for the seeding and evaluator tests.

``SeededToySystem`` has two toy stages, ``fgd`` (the FGD evaluator's stage name) and ``encoder``, and optionally
``extra``, a module that is built before them and so changes what they would be initialised with. Its data are
shuffled, so every training (stage or system) depends on the random generators at its start. ``RECIPE`` runs it.
"""
from pathlib import Path

import torch
from toy_system import ToyData, ToyStage
from torch.utils.data import DataLoader

from hipkit.systems.base import System

STAGE = {"class_path": "toy_system.ToyStage", "init_args": {"width": 4}}
QUIET = {"enable_progress_bar": False, "enable_model_summary": False}
RECIPE = {
    "seed_everything": 0,
    "trainer": {"max_epochs": 2, **QUIET},
    "model": {"class_path": "seeded_toy.SeededToySystem", "init_args": {"extra": None, "fgd": STAGE, "encoder": STAGE}},
    "data": {"class_path": "seeded_toy.ShuffledToyData", "init_args": {"width": 4}},
    "stages": {"fgd": {"max_epochs": 2, **QUIET}, "encoder": {"max_epochs": 2, **QUIET}},
}


class ShuffledToyData(ToyData):
    def train_dataloader(self):
        return DataLoader(self.data, batch_size=self.batch_size, shuffle=True)


class SeededToySystem(System):
    """A head on the frozen toy stages ``fgd`` and ``encoder``; ``fgd_weights`` (a state dict file) stands in for
    ``FGDAutoencoder(official_weights=...)``: the ``fgd`` stage is then loaded from it, not trained."""

    def __init__(self, extra: ToyStage | None, fgd: ToyStage, encoder: ToyStage, fgd_weights: Path | None = None,
                 lr: float = 0.05):
        super().__init__()
        self.extra, self.toy_fgd, self.encoder = extra, fgd, encoder
        self.head = torch.nn.Linear(self.encoder.layer.in_features, 1)
        self.lr = lr
        self.freeze_stages()
        if fgd_weights is not None:
            self.toy_fgd.load_state_dict(torch.load(fgd_weights, weights_only=True))
            self.stage_checkpoints["fgd"] = Path(fgd_weights)

    def stages(self):
        return {"fgd": self.toy_fgd, "encoder": self.encoder}

    def forward(self, x):
        return self.head(self.encoder.layer(x) + self.toy_fgd.layer(x))

    def training_step(self, batch, batch_idx):
        x, y = batch
        return (self(x) - y).pow(2).mean()

    def test_step(self, batch, batch_idx):
        x, y = batch
        self.log("test/mse", (self(x) - y).pow(2).mean())

    def configure_optimizers(self):
        return torch.optim.SGD(self.head.parameters(), lr=self.lr)
