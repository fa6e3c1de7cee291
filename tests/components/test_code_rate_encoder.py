import pytest
import torch
from torch import nn

from hipkit.components.code_rate_encoder import AudioCodeEncoder
from hipkit.components.vqvae import VQVAE1D


@pytest.mark.parametrize("downsample", [1, 2, 4, 8])
def test_features_come_out_at_the_code_rate(downsample):
    encoder = AudioCodeEncoder(5, 16, downsample, residual_layers=1)
    assert encoder(torch.randn(2, 24, 5)).shape == (2, 24 // downsample, 16)


def test_checkpoint_keys_and_widths_stay_those_of_the_layer_lists():
    """The parameter names of saved TalkSHOW / ProbTalk / VQ-VAE checkpoints: flat Sequentials, one index a layer."""
    encoder = AudioCodeEncoder(5, 16, 4, residual_layers=1).net
    vq = VQVAE1D("beat", "body", hidden=16, code_dim=4, codes=8, downsample=4, residual_layers=1).encoder
    kinds = [type(m).__name__ for m in encoder]
    assert kinds == ["Conv1d", "LeakyReLU"] + ["Sequential", "Conv1d", "LeakyReLU"] * 2 + ["Sequential"]
    assert [type(m).__name__ for m in vq] == ["Conv1d"] + kinds[2:] + ["Conv1d"]
    convs = [(m.in_channels, m.out_channels, m.stride[0]) for m in encoder if isinstance(m, nn.Conv1d)]
    assert convs == [(5, 4, 1), (4, 8, 2), (8, 16, 2)]
    assert {k.split(".")[0] for k in encoder.state_dict()} == {"0", "2", "3", "5", "6", "8"}
