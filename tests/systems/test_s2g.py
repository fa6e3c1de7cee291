import pytest
import torch
from baseline_batch import A, random_batch, recipe_cli

from hipkit.components.discriminator import ConvDiscriminator
from hipkit.components.unet1d import UNet1d
from hipkit.systems.s2g import S2G


def make_s2g(**kwargs):
    torch.manual_seed(0)
    return S2G(A, width=8, depth=3, **kwargs)


@pytest.mark.parametrize("frames", [12, 34, 7])
def test_any_length_maps_to_poses(frames):
    model, batch = make_s2g().eval(), random_batch(t=frames)
    assert model.predict_step(batch)["pose"].shape == (2, frames, 141)


def test_unet_output_is_local_in_time():
    unet = UNet1d(4, depth=1).eval()  # one k3 stride-2 level: frame 0 cannot see the last frames of 20
    x = torch.randn(1, 20, 4)
    later = x.clone()
    later[:, 15:] += 1.0
    with torch.no_grad():
        assert torch.equal(unet(x)[:, 0], unet(later)[:, 0]) and not torch.equal(unet(x), unet(later))


def test_loss_is_mean_l1():
    model, batch = make_s2g(), random_batch()
    offset = torch.zeros(2, 12, 141)
    offset[0] = 0.5  # half the elements off by 0.5
    losses = model.losses(batch, {"pose": batch["pose"] + offset})
    torch.testing.assert_close(losses["loss"], torch.tensor(0.25))
    assert set(losses) == {"loss", "reconstruction"}


def test_only_audio_features_are_used():
    model, batch = make_s2g().eval(), random_batch()
    other = {**random_batch(seed=1), "audio_features": batch["audio_features"]}
    with torch.no_grad():
        assert torch.equal(model(batch)["pose"], model(other)["pose"])


def test_adversarial_part_is_optional():
    model = make_s2g(discriminator=ConvDiscriminator(hidden=4, layers=1), adversarial_from_epoch=0)
    assert len(model.configure_optimizers()) == 2
    assert len(make_s2g().configure_optimizers()) == 1


def test_s2g_recipe_instantiates(tmp_path):
    model = recipe_cli("s2g", tmp_path).model
    assert type(model) is S2G and model.audio_dim == 42 and model.unet.width == 128 and set(model.stages()) == {"fgd"}
