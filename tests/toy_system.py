"""A toy system with one pre-trained stage, for testing the CLI's stage cache and resuming without real data."""
import os

import lightning as L
import torch
from torch.utils.data import DataLoader, TensorDataset

from hipkit.components.base import Component
from hipkit.systems.base import System


class ToyData(L.LightningDataModule):
    """y = x @ w for a fixed w; 64 samples."""

    def __init__(self, width: int = 4, batch_size: int = 16, num_workers: int = 0):
        super().__init__()
        generator = torch.Generator().manual_seed(0)
        x = torch.randn(64, width, generator=generator)
        self.data = TensorDataset(x, x @ torch.randn(width, 1, generator=generator))
        self.batch_size = batch_size

    def train_dataloader(self):
        return DataLoader(self.data, batch_size=self.batch_size)

    def test_dataloader(self):
        return DataLoader(self.data, batch_size=self.batch_size)


class ToyStage(Component):
    """A linear encoder trained alone as a stage; fails once at step $TOY_FAIL_AT_STEP if set."""

    def __init__(self, width: int = 4):
        super().__init__()
        self.layer = torch.nn.Linear(width, width)

    def training_step(self, batch, batch_idx):
        if os.environ.get("TOY_FAIL_AT_STEP") == str(self.global_step):
            os.environ.pop("TOY_FAIL_AT_STEP")
            raise KeyboardInterrupt("simulated kill")
        if not self.training:
            raise AssertionError("a stage must train in train mode")
        x, _ = batch
        loss = (self.layer(x) - x).pow(2).mean()
        self.log("train/loss", loss, on_step=False, on_epoch=True)
        return loss

    def configure_optimizers(self):
        return torch.optim.SGD(self.parameters(), lr=0.1)


class ToySystem(System):
    """Head on top of the frozen ToyStage."""

    def __init__(self, encoder: ToyStage, lr: float = 0.05):
        super().__init__()
        self.encoder = encoder
        self.head = torch.nn.Linear(encoder.layer.in_features, 1)
        self.lr = lr
        self.freeze_stages()  # as HIP does: the stage arrives frozen and in eval mode

    def stages(self):
        return {"encoder": self.encoder}

    def forward(self, x):
        return self.head(self.encoder.layer(x))

    def training_step(self, batch, batch_idx):
        x, y = batch
        return (self(x) - y).pow(2).mean()

    def test_step(self, batch, batch_idx):
        x, y = batch
        self.log("test/mse", (self(x) - y).pow(2).mean())

    def configure_optimizers(self):
        return torch.optim.SGD(self.head.parameters(), lr=self.lr)
