import pytest
import torch

from hipkit.components.tcn import TCN


def test_tcn_keeps_length_and_sets_width():
    out = TCN(5, 7, layers=3)(torch.randn(2, 11, 5))
    assert out.shape == (2, 11, 7)


def test_tcn_receptive_field_is_symmetric_and_bounded():
    # 2 layers, kernel 3, dilations 1 and 2, two convs per layer: radius 2 * 1 + 2 * 2 = 6 frames.
    torch.manual_seed(0)
    tcn = TCN(3, 4, layers=2).eval()
    x = torch.randn(8, 30, 3)  # several samples, so that a ReLU that happens to be off cannot hide a frame
    bumped = x.clone()
    bumped[:, 15] += 5.0
    changed = ((tcn(bumped) - tcn(x)).abs().sum(-1) > 1e-6).any(0)
    assert changed[15 - 6 : 15 + 7].all()
    assert not changed[: 15 - 6].any() and not changed[15 + 7 :].any()


def test_tcn_rejects_even_kernel():
    with pytest.raises(ValueError, match="odd kernel"):
        TCN(3, 4, layers=2, kernel=4)
