import pytest
import torch

from hipkit.components.emage_fgd_autoencoder import EmageFGDAutoencoder
from hipkit.components.skeleton_conv import SkeletonConv, neighbours, pool_groups, skeleton_edges
from hipkit.data.smplx_layout import SMPLX_PARENTS

# docs/EMAGE_EVALUATION.md 1.5-1.6: the release's topology and state dict, worked out from its code
LAYER0_GROUPS = [[0], [1, 4], [7, 10], [2, 5], [8, 11], [3], [6, 9], [12, 15], [22], [23], [24], [13, 16], [18, 20],
                 [25], [26, 27], [28], [29, 30], [31], [32, 33], [34], [35, 36], [37], [38, 39], [14, 17], [19, 21],
                 [40], [41, 42], [43], [44, 45], [46], [47, 48], [49], [50, 51], [52], [53, 54]]
SHAPES = {"residual.0.weight": [(330, 330, 4), (210, 210, 4), (240, 120, 4), (240, 240, 4)],
          "shortcut.weight": [(330, 330, 1), (210, 210, 1), (240, 120, 1), (240, 240, 1)]}


def test_the_topology_is_the_releases():
    edges = skeleton_edges(SMPLX_PARENTS)
    assert len(edges) == 55 and edges[0] == (0, 55) and edges[20] == (18, 20)
    near = neighbours(edges, 2)
    assert near[0] == list(range(7)) and near[20] == [16, 18, 20, 25, 26, 28, 29, 31, 32, 34, 35, 37, 38]
    groups, pooled = pool_groups(edges)
    assert groups == LAYER0_GROUPS and pooled[:4] == [(0, 55), (0, 4), (4, 10), (0, 5)]
    model = EmageFGDAutoencoder()
    sums, ones, layer_edges = [], [], edges
    for layer in model.encoder.layers:
        block = layer[0]
        sums.append(sum(len(n) for n in neighbours(layer_edges, 2)))
        ones.append((int(block.residual[0].mask.sum()), int(block.shortcut.mask.sum())))
        layer_edges = block.edges_out
    assert sums == [427, 335, 212, 212]
    assert ones == [(61488, 15372), (48240, 12060), (61056, 15264), (122112, 30528)]
    assert len(model.encoder.edges) == 20


def test_state_dict_has_the_released_keys_and_shapes():
    state = EmageFGDAutoencoder().state_dict()
    for i in range(4):
        prefix = f"encoder.layers.{i}.0."
        for key, shapes in SHAPES.items():
            assert tuple(state[prefix + key].shape) == shapes[i]
            assert state[prefix + key.replace("weight", "mask")].shape == state[prefix + key].shape
        assert (prefix + "common.0.weight" in state) == (i < 2)
    assert tuple(state["encoder.layers.0.0.common.0.weight"].shape) == (210, 330)
    assert tuple(state["encoder.layers.1.0.common.0.weight"].shape) == (120, 210)
    assert tuple(state["decoder.main.12.weight"].shape) == (330, 240, 3)
    assert tuple(state["decoder.main.14.weight"].shape) == (330, 330, 3)
    decoder = {k for k in state if k.startswith("decoder.")}
    assert decoder == {f"decoder.main.{i}.model.{j}.{p}" for i in (0, 1) for j in (0, 2) for p in ("weight", "bias")} \
        | {f"decoder.main.{i}.{p}" for i in (3, 6, 9, 12, 14) for p in ("weight", "bias")}
    assert {"fc_mu.weight", "fc_mu.bias", "fc_logvar.weight", "fc_logvar.bias"} <= set(state)
    assert len(state) == 4 * 8 + 2 + len(decoder) + 4


def test_latents_are_sixteen_times_shorter_and_lengths_are_checked():
    model = EmageFGDAutoencoder().eval()
    x = torch.randn(2, 64, 330)
    assert model.map2latent(x).shape == (2, 4, 240) and model(x).shape == (2, 64, 330)
    with pytest.raises(ValueError, match=r"rot6d \(B, T, 330\) with T a multiple of 16, got \(2, 40, 330\)"):
        model.map2latent(torch.randn(2, 40, 330))


def test_an_output_edge_reads_only_its_neighbours():
    edges = skeleton_edges(SMPLX_PARENTS)
    conv = SkeletonConv(neighbours(edges, 2), 330, 330, 4, stride=2, padding=1)
    x = torch.randn(1, 330, 16)
    far = x.clone()
    far[:, 6 * 54:] += 1.0  # right_thumb3's channels: not within 2 edges of the root's virtual edge 0
    assert torch.equal(conv(x)[:, :6], conv(far)[:, :6]) and not torch.equal(conv(x)[:, 6 * 53:], conv(far)[:, 6 * 53:])


def test_the_released_checkpoint_format_loads(tmp_path):
    torch.manual_seed(0)
    trained = EmageFGDAutoencoder().eval()
    state = {f"module.{k}": v for k, v in trained.state_dict().items()}
    torch.save({"model_state": state, "epoch": 100}, tmp_path / "AESKConv_240_100.bin")
    torch.manual_seed(1)
    loaded = EmageFGDAutoencoder(official_weights=tmp_path / "AESKConv_240_100.bin").eval()
    x = torch.randn(1, 32, 330)
    assert torch.equal(loaded.map2latent(x), trained.map2latent(x))
    torch.save({"model_state": {"encoder.layers.0.0.shortcut.weight": torch.zeros(3)}}, tmp_path / "other.bin")
    with pytest.raises(ValueError, match=r"other.bin: not EMAGE's VAESKConv"):
        EmageFGDAutoencoder(official_weights=tmp_path / "other.bin")


def test_training_lowers_the_reconstruction_loss():
    torch.manual_seed(0)
    model = EmageFGDAutoencoder(lr=1e-3)
    from hipkit.data.rotations import axis_angle_to_rot6d

    x = axis_angle_to_rot6d(0.3 * torch.randn(4, 32, 165))
    optimizer = model.configure_optimizers()
    losses = []
    for _ in range(5):
        loss = model.reconstruction_loss(model(x), x)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    assert losses[-1] < losses[0]
