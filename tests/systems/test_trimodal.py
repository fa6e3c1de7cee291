import torch
from baseline_batch import V, random_batch, recipe_cli

from hipkit.systems.trimodal import Trimodal, diversity_regulariser

SMALL = dict(word_dim=4, style_dim=3, hidden=8, layers=2, audio_dim=8, audio_channels=4, text_dim=8, text_hidden=8,
             dropout=0.0)


def make_trimodal(**kwargs):
    torch.manual_seed(0)
    return Trimodal(V, **SMALL, adversarial_from_epoch=None, **kwargs)


def test_outputs_and_loss_terms():
    model, batch = make_trimodal(), random_batch()
    out = model(batch)
    assert out["pose"].shape == (2, 12, 141) and out["style"].shape == (2, 3)
    model.train()
    train = model.losses(batch, model(batch), "train")
    assert set(train) == {"loss", "reconstruction", "kld", "diversity"}
    torch.testing.assert_close(train["loss"], train["reconstruction"] + 0.1 * train["kld"] + 0.01 * train["diversity"])
    assert set(model.losses(batch, out, "val")) == {"loss", "reconstruction", "kld"}


def test_style_is_sampled_in_training_and_the_mean_otherwise():
    model, batch = make_trimodal(), random_batch()
    model.eval()
    out = model(batch)
    assert torch.equal(out["style"], out["style_mu"])
    model.train()
    assert not torch.allclose(model(batch)["style"], out["style_mu"])


def test_kld_is_zero_for_a_standard_normal_style():
    model, batch = make_trimodal(), random_batch()
    zeros = torch.zeros(2, 3)
    losses = model.losses(batch, {"pose": batch["pose"], "style_mu": zeros, "style_logvar": zeros}, "val")
    torch.testing.assert_close(losses["kld"], torch.tensor(0.0))
    torch.testing.assert_close(losses["reconstruction"], torch.tensor(0.0))


def test_diversity_regulariser_by_hand():
    pose, other = torch.zeros(1, 2, 1), torch.tensor([[[1.0], [0.01]]])
    z, other_z = torch.zeros(1, 2), torch.tensor([[0.5, 1.5]])
    # Huber(0.05): 1.0 -> 0.975, 0.01 -> 0.5 * 0.01^2 / 0.05 = 0.001; z distance 1.0
    torch.testing.assert_close(diversity_regulariser(pose, other, z, other_z), torch.tensor(-0.976 / (1 + 1e-5)))


def test_trimodal_recipe_instantiates(tmp_path):
    model = recipe_cli("trimodal", tmp_path).model
    assert type(model) is Trimodal and model.adversarial_from_epoch == 10 and model.gru.hidden_size == 128
    assert isinstance(model.discriminator.rnn, torch.nn.GRU)
