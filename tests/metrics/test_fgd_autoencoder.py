import pytest
import torch

from hipkit.components.fgd_autoencoder import FGDAutoencoder, official_to_hipkit_keys


def official_layout(model: FGDAutoencoder) -> dict[str, torch.Tensor]:
    """A state dict in HalfEmbeddingNet's key layout (pose_encoder.* / decoder.*, DataParallel prefix)."""
    return {"module." + k.replace("encoder.", "pose_encoder.", 1) if k.startswith("encoder.") else "module." + k: v
            for k, v in model.state_dict().items()}


def test_encoder_shapes_and_time_lengths():
    model = FGDAutoencoder().eval()
    assert model.num_features == 300
    assert model.encode(torch.randn(3, 34, 141)).shape == (3, 300)
    assert model.encoder.net(torch.randn(2, 141, 34)).shape == (2, 300, 12)
    assert model(torch.randn(2, 34, 141)).shape == (2, 34, 141)
    with pytest.raises(ValueError, match="34"):
        model.encode(torch.randn(2, 30, 141))


def test_official_fc_slope_is_identity():
    model = FGDAutoencoder(fc_slope=1.0)
    x = torch.tensor([-3.0, 2.0])
    assert torch.equal(model.encoder.out_net[2](x), x)
    assert torch.equal(FGDAutoencoder(fc_slope=0.2).encoder.out_net[2](x), torch.tensor([-0.6, 2.0]))


def test_load_official_maps_keys(tmp_path):
    torch.manual_seed(0)
    source = FGDAutoencoder()
    path = tmp_path / "ae_300.bin"
    torch.save({"epoch": 140, "model_state": official_layout(source)}, path)
    target = FGDAutoencoder()
    target.load_official(path)
    for key, value in source.state_dict().items():
        assert torch.equal(target.state_dict()[key], value), key
    source.eval(), target.eval()
    x = torch.randn(2, 34, 141)
    assert torch.equal(source.encode(x), target.encode(x))


def test_load_official_rejects_foreign_keys():
    with pytest.raises(KeyError, match="unexpected key"):
        official_to_hipkit_keys({"text_encoder.weight": torch.zeros(1)})


def test_loss_reductions_hand_computed():
    model = FGDAutoencoder()
    target = torch.zeros(2, 34, 141)
    rec = torch.zeros(2, 34, 141)
    rec[0] = 1.0  # sample 0: L1 = 1, velocity error 0; sample 1: 0
    rec[1, 1:] = 2.0  # sample 1: L1 = 2·33/34, velocity MSE = 4·1/33 (one jump of 2 in 33 differences)
    l1_1, vel_1 = 2 * 33 / 34, 4 / 33
    expected_sum = 1.0 + l1_1 + 0.1 * vel_1
    assert model.reconstruction_loss(rec, target).item() == pytest.approx(expected_sum, rel=1e-6)
    mean_model = FGDAutoencoder(loss_reduction="mean")
    assert mean_model.reconstruction_loss(rec, target).item() == pytest.approx(expected_sum / 2, rel=1e-6)


@pytest.mark.filterwarnings("ignore:.*self.trainer.*")
def test_optimizer_and_training_step():
    model = FGDAutoencoder()
    optimizer = model.configure_optimizers()
    assert optimizer.defaults["lr"] == 2.4e-4 and optimizer.defaults["betas"] == (0.5, 0.999)
    pose = torch.randn(4, 34, 141)
    loss = model.training_step({"pose": pose}, 0)
    loss.backward()
    assert loss.item() == pytest.approx(model.reconstruction_loss(model(pose), pose).item(), rel=1e-5)
    assert model.encoder.net[0][0].weight.grad is not None


def test_official_weights_from_a_recipe_are_loaded_and_not_trained_as_a_stage(tmp_path):
    from hipkit.systems.base import System

    torch.manual_seed(1)
    source = FGDAutoencoder()
    path = tmp_path / "ae_300.bin"
    torch.save({"model_state": official_layout(source)}, path)
    system = System(fgd=FGDAutoencoder(official_weights=path))
    assert torch.equal(system.fgd.encoder.fc_mu.weight, source.encoder.fc_mu.weight)
    assert system.stage_checkpoints == {"fgd": path}
    assert System(fgd=FGDAutoencoder()).stage_checkpoints == {}
