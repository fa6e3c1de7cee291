import pytest
import torch

from hipkit.components.emage_parts import EmageParts
from hipkit.components.global_motion import GlobalMotion, integrate
from hipkit.components.vqvae import VQVAE1D
from hipkit.data.layout import BEAT2

F = 5  # face channels of the test batches
VQ = dict(hidden=16, code_dim=8, codes=16, downsample=1, residual_layers=1)


def make_parts(seed=0, **face):
    torch.manual_seed(seed)
    return EmageParts(VQVAE1D("beat2", "jaw", **VQ, face_dim=F, **face), VQVAE1D("beat2", "upper", **VQ),
                      VQVAE1D("beat2", "hands", **VQ), VQVAE1D("beat2", ["lower", "translation"], **VQ),
                      GlobalMotion("beat2", hidden=16, residual_layers=1))


def beat2_batch(t=16, seed=0):
    g = torch.Generator().manual_seed(seed)
    return {"pose": torch.randn(2, t, 333, generator=g), "face": torch.randn(2, t, F, generator=g)}


def test_the_face_vq_encodes_the_jaw_then_the_face():
    vq, batch = VQVAE1D("beat2", "jaw", **VQ, face_dim=F), beat2_batch()
    inputs = vq.inputs(batch)
    assert vq.dim == 6 + F and inputs.shape == (2, 16, 6 + F)
    torch.testing.assert_close(inputs[..., :6], batch["pose"][..., BEAT2.groups["jaw"]])
    torch.testing.assert_close(inputs[..., 6:], batch["face"])
    with pytest.raises(ValueError, match=r"batch\['face'\] must be \(B, T, face_dim=5\)"):
        vq.inputs({**batch, "face": batch["face"][:, :, :3]})
    loss = vq.training_step(batch, 0)
    assert torch.isfinite(loss) and loss.requires_grad


def test_the_parts_refuse_the_wrong_groups_rates_and_code_sizes():
    good = [VQVAE1D("beat2", "jaw", **VQ, face_dim=F), VQVAE1D("beat2", "upper", **VQ),
            VQVAE1D("beat2", "hands", **VQ), VQVAE1D("beat2", ["lower", "translation"], **VQ), GlobalMotion()]
    with pytest.raises(ValueError, match=r"upper_vq must encode groups \['upper'\]"):
        EmageParts(good[0], good[2], *good[2:])
    with pytest.raises(ValueError, match="lower_vq must encode groups"):
        EmageParts(*good[:3], VQVAE1D("beat2", "lower", **VQ), good[4])
    with pytest.raises(ValueError, match="face_vq needs downsample 1"):
        EmageParts(VQVAE1D("beat2", "jaw", **VQ), *good[1:])
    with pytest.raises(ValueError, match="hands_vq needs downsample 1"):
        EmageParts(*good[:2], VQVAE1D("beat2", "hands", **{**VQ, "downsample": 2}), *good[3:])
    with pytest.raises(ValueError, match="same codes and code_dim"):
        EmageParts(*good[:2], VQVAE1D("beat2", "hands", **{**VQ, "codes": 8}), *good[3:])


def test_targets_and_decode_use_each_vq_and_the_global_translation():
    parts, batch = make_parts().eval(), beat2_batch()
    targets = parts.targets(batch)
    assert set(targets) == {"face", "upper", "hands", "lower"}
    for part, (codes, latents) in targets.items():
        vq = parts.vqs[part]
        assert codes.shape == (2, 16) and latents.shape == (2, 16, 8)
        torch.testing.assert_close(latents, vq.quantizer.codebook[codes])
        assert torch.equal(codes, vq.encode(vq.inputs(batch)))
    start = batch["pose"][:, 0, 330:]
    with torch.no_grad():
        pose, face = parts.decode({k: v[0] for k, v in targets.items()}, start)
        upper = parts.vqs["upper"].decode(targets["upper"][0])
        face_out = parts.vqs["face"].decode(targets["face"][0])
        legs = parts.vqs["lower"].decode(targets["lower"][0])[..., :54]
        translation = parts.global_motion.translation(legs, start)
    assert pose.shape == (2, 16, 333) and face.shape == (2, 16, F)
    torch.testing.assert_close(pose[..., BEAT2.groups["upper"]], upper)
    torch.testing.assert_close(pose[..., BEAT2.groups["jaw"]], face_out[..., :6])
    torch.testing.assert_close(face, face_out[..., 6:])
    torch.testing.assert_close(pose[..., BEAT2.groups["lower"]], legs)
    torch.testing.assert_close(pose[..., 330:], translation)
    torch.testing.assert_close(pose[:, 0, [330, 332]], start[:, [0, 2]])  # x, z start at the given frame
    assert torch.equal(pose[..., BEAT2.groups["eyes"]], torch.zeros(2, 16, 12))


def test_integrate_matches_a_loop_and_inverts_forward_differences():
    g = torch.Generator().manual_seed(1)
    velocity, start = torch.randn(2, 7, 2, generator=g), torch.randn(2, 2, generator=g)
    expected = [start]
    for t in range(1, 7):
        expected.append(expected[-1] + velocity[:, t - 1])
    torch.testing.assert_close(integrate(velocity, start), torch.stack(expected, dim=1))
    positions = torch.randn(2, 7, 2, generator=g)
    velocity = torch.cat([positions.diff(dim=1), positions[:, -1:] - positions[:, -2:-1]], dim=1)
    torch.testing.assert_close(integrate(velocity, positions[:, 0]), positions)


def test_the_global_motion_loss_decreases_on_a_fixed_batch_and_checks_its_input():
    torch.manual_seed(0)
    model, batch = GlobalMotion(hidden=16, residual_layers=1), beat2_batch(t=20)
    optimizer = torch.optim.Adam(model.parameters(), lr=3e-3)
    before = model.loss(batch["pose"])[0].item()
    for _ in range(30):
        optimizer.zero_grad()
        model.loss(batch["pose"])[0].backward()
        optimizer.step()
    loss, terms = model.loss(batch["pose"])
    assert loss.item() < 0.9 * before and set(terms) == {"velocity", "position"}
    with pytest.raises(ValueError, match=r"legs must be \(B, T, 54\)"):
        model(batch["pose"])
    with pytest.raises(ValueError, match="needs groups 'lower' and 'translation'"):
        GlobalMotion("beat")
