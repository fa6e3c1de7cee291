import pytest
import torch

from hipkit.components.pq_vae import PQVAE1D, ProductQuantizer


def hand_quantizer():
    pq = ProductQuantizer(groups=2, codes=2, code_dim=4).eval()
    pq.quantizers[0].codebook.copy_(torch.tensor([[0.0, 0.0], [1.0, 1.0]]))
    pq.quantizers[1].codebook.copy_(torch.tensor([[2.0, 0.0], [0.0, 2.0]]))
    return pq


def test_each_slice_takes_the_nearest_code_of_its_own_codebook():
    pq = hand_quantizer()
    z = torch.tensor([[[0.9, 0.8, 0.1, 1.9], [0.1, 0.2, 1.5, 0.4]]])  # (1, 2, 4)
    # slice 0 = channels 0-1: [0.9, 0.8] -> [1, 1], [0.1, 0.2] -> [0, 0]
    # slice 1 = channels 2-3: [0.1, 1.9] -> [0, 2], [1.5, 0.4] -> [2, 0]
    assert pq.nearest(z).tolist() == [[[1, 1], [0, 0]]]
    quantised, indices, stats = pq(z)
    e = torch.tensor([[[1.0, 1.0, 0.0, 2.0], [0.0, 0.0, 2.0, 0.0]]])
    torch.testing.assert_close(quantised, e)
    torch.testing.assert_close(pq.lookup(indices), e)
    torch.testing.assert_close(stats["commit"], 0.25 * ((z - e) ** 2).mean())  # the groups' mean = beta MSE over z
    assert stats["restarted"] == 0 and 1.0 <= stats["perplexity"] <= 2.0


def test_shape_checks_and_group_count():
    with pytest.raises(ValueError, match="divide code_dim"):
        ProductQuantizer(groups=3, codes=4, code_dim=8)
    pq = hand_quantizer()
    with pytest.raises(ValueError, match="must be \\(..., 4\\)"):
        pq.nearest(torch.zeros(1, 2, 3))
    with pytest.raises(ValueError, match="groups=2"):
        pq.lookup(torch.zeros(1, 2, 3, dtype=torch.long))


def test_pq_vae_codes_are_groups_per_frame_of_codes_and_the_loss_decreases():
    torch.manual_seed(0)
    vq = PQVAE1D("beat2", hidden=16, code_dim=8, codes=8, groups=4, downsample=8, face_dim=5)
    batch = {"pose": torch.randn(2, 32, 333), "face": torch.randn(2, 32, 5)}
    motion = vq.inputs(batch)
    assert motion.shape == (2, 32, 338)
    codes = vq.encode(motion)
    assert codes.shape == (2, 4, 4) and int(codes.max()) < 8
    assert vq.decode(codes).shape == (2, 32, 338)
    assert sorted(k.split(".")[1] for k in vq.state_dict() if k.startswith("quantizer.") and k.endswith("codebook")) \
        == ["quantizers"] * 4
    optimizer = vq.configure_optimizers()
    losses = []
    for _ in range(30):
        loss, _ = vq.loss(motion)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    assert losses[-1] < losses[0]
