import lightning as L
import pytest
import torch
from torch.utils.data import DataLoader

from hipkit.metrics.diversity import L1Diversity
from hipkit.metrics.fgd import FGD
from hipkit.metrics.srgr import SRGR


class Encoder(torch.nn.Module):
    num_features = 4

    def __init__(self) -> None:
        super().__init__()
        self.proj = torch.nn.Linear(34 * 141, 4)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.proj(x.flatten(1))


def fake_prediction(target: torch.Tensor) -> torch.Tensor:
    return target + 3.0 * torch.sin(target)


class Scorer(L.LightningModule):
    """Test loop over whole files (B = 1): metrics as attributes, logged as metric objects."""

    def __init__(self) -> None:
        super().__init__()
        self.srgr, self.div, self.fgd = SRGR(), L1Diversity(), FGD(Encoder())

    def test_step(self, batch, batch_idx):
        pred = fake_prediction(batch["target"])
        self.srgr.update(pred, batch["target"], batch["semantic"])
        self.div.update(pred)
        self.fgd.update(pred, batch["target"])
        self.log_dict({"test/srgr": self.srgr, "test/div": self.div, "test/fgd": self.fgd}, batch_size=1)


@pytest.mark.filterwarnings("ignore")
def test_metrics_log_from_a_lightning_test_loop():
    torch.manual_seed(0)
    files = [{"target": torch.randn(60 + 10 * i, 141) * 3, "semantic": torch.rand(60 + 10 * i)} for i in range(3)]
    model = Scorer()
    assert not any(key.startswith("fgd.") for key in model.state_dict())  # encoder kept out of checkpoints
    trainer = L.Trainer(accelerator="cpu", logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False)
    results = trainer.test(model, DataLoader(files, batch_size=1), verbose=False)[0]
    srgr, div = SRGR(), L1Diversity()
    for f in files:
        target = f["target"][None]
        pred = fake_prediction(target)
        srgr.update(pred, target, f["semantic"][None])
        div.update(pred)
    assert results["test/srgr"] == pytest.approx(srgr.compute().item(), rel=1e-6)
    assert results["test/div"] == pytest.approx(div.compute().item(), rel=1e-6)
    assert results["test/fgd"] >= 0
