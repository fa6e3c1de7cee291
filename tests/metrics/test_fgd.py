import numpy as np
import pytest
import torch
from torch import nn

from hipkit.metrics.fgd import FGD
from hipkit.metrics.frechet import frechet_distance
from hipkit.metrics.windows import beat_windows


class LinearWindowEncoder(nn.Module):
    """Deterministic toy encoder: (N, 34, D) -> (N, 6)."""

    num_features = 6

    def __init__(self, dim: int = 5) -> None:
        super().__init__()
        self.proj = nn.Linear(34 * dim, 6)

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        return self.proj(x.flatten(1))


def test_beat_windows_counts_and_content():
    seq = torch.arange(60.0).view(60, 1).repeat(1, 2)
    windows = beat_windows(seq)
    assert windows.shape == ((60 - 34) // 10 + 1, 34, 2)  # 3 windows; frames 54..59 dropped
    assert windows[1, 0, 0] == 10 and windows[2, -1, 1] == 53
    with pytest.raises(ValueError, match="fewer than one 34-frame window"):
        beat_windows(torch.zeros(33, 2))


def test_fgd_equals_frechet_distance_of_window_features():
    torch.manual_seed(0)
    encoder = LinearWindowEncoder()
    pred, target = torch.randn(2, 80, 5), torch.randn(2, 80, 5) * 1.5 + 0.3
    metric = FGD(encoder, mode="official")
    metric.update(pred, target)

    def feats(x):
        with torch.no_grad():
            return torch.cat([encoder.encode(beat_windows(s)) for s in x]).double().numpy()

    expected = frechet_distance(feats(pred), feats(target))
    assert metric.compute().item() == pytest.approx(expected, rel=1e-6)


def test_fgd_merged_states_equal_single_instance():
    torch.manual_seed(1)
    encoder = LinearWindowEncoder()
    data = [(torch.randn(1, 70, 5), torch.randn(1, 70, 5) + 0.5) for _ in range(4)]
    whole, part_a, part_b = (FGD(encoder, mode="corrected") for _ in range(3))
    for i, (p, t) in enumerate(data):
        whole.update(p, t)
        (part_a if i % 2 else part_b).update(p, t)
    part_a.merge_state(part_b)
    assert part_a.compute().item() == pytest.approx(whole.compute().item(), rel=1e-9)


def test_encoder_is_not_in_state_dict_and_is_frozen():
    encoder = LinearWindowEncoder()
    metric = FGD(encoder)
    holder = nn.Module()
    holder.fgd = metric
    assert not any("proj" in key for key in holder.state_dict())
    assert not any(p.requires_grad for p in encoder.parameters()) and not encoder.training


def test_fgd_errors():
    with pytest.raises(ValueError, match="num_features"):
        FGD(nn.Linear(3, 3))
    metric = FGD(LinearWindowEncoder())
    with pytest.raises(ValueError, match="fewer than one 34-frame window"):
        metric.update(torch.zeros(1, 20, 5), torch.zeros(1, 20, 5))
    metric.update(torch.randn(1, 34, 5), torch.randn(1, 34, 5))  # one window per side
    with pytest.raises(ValueError, match="at least 2"):
        metric.compute()


def test_real_features_kept_across_reset_when_asked():
    torch.manual_seed(2)
    encoder = LinearWindowEncoder()
    pred, target = torch.randn(1, 90, 5), torch.randn(1, 90, 5) + 1.0
    cached, fresh = FGD(encoder, reset_real_features=False), FGD(encoder)
    cached.update(torch.randn(1, 90, 5), target)
    cached.reset()
    cached.update(pred)  # real statistics survive the reset
    fresh.update(pred, target)
    assert cached.compute().item() == pytest.approx(fresh.compute().item(), rel=1e-9)
    fresh.reset()
    assert fresh.real_n.item() == 0
