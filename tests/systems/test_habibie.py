import pytest
import torch
from baseline_batch import A, F, random_batch, recipe_cli

from hipkit.components.discriminator import ConvDiscriminator
from hipkit.systems.habibie import Habibie


def make_habibie(**kwargs):
    torch.manual_seed(0)
    return Habibie(A, face_dim=F, width=8, layers=2, **kwargs)


def test_face_and_pose_from_audio():
    out = make_habibie().eval().predict_step(random_batch())
    assert out["pose"].shape == (2, 12, 141) and out["face"].shape == (2, 12, F)


def test_loss_is_pose_l1_plus_weighted_face_l1():
    model, batch = make_habibie(face_weight=2.0), random_batch()
    losses = model.losses(batch, {"pose": batch["pose"] + 0.1, "face": batch["face"] - 0.3})
    torch.testing.assert_close(losses["pose_l1"], torch.tensor(0.1))
    torch.testing.assert_close(losses["loss"], torch.tensor(0.1 + 2.0 * 0.3))


def test_discriminator_is_conditioned_on_the_audio():
    model = make_habibie(discriminator=ConvDiscriminator(condition_dim=A, frames=12, hidden=4, layers=1),
                         adversarial_from_epoch=0)
    batch = random_batch()
    condition = model.discriminator_condition(batch)
    assert torch.equal(condition, batch["audio_features"])
    assert model.discriminator(batch["pose"], condition).shape == (2,)
    with pytest.raises(ValueError, match="condition_dim must be audio_dim"):
        make_habibie(discriminator=ConvDiscriminator(), adversarial_from_epoch=0)


def test_habibie_recipe_instantiates(tmp_path):
    model = recipe_cli("habibie", tmp_path).model
    assert type(model) is Habibie and model.discriminator.condition_dim == model.audio_dim == 42
    assert model.adversarial_from_epoch == 5 and len(model.configure_optimizers()) == 2
