import pytest
import torch

from hipkit.components.face import FaceGenerator


def tiny_face(**kwargs):
    torch.manual_seed(0)
    return FaceGenerator(**{"audio_dim": 6, "vocab_size": 20, "face_dim": 5, "word_dim": 4, "fusion_dim": 8,
                            "hidden": 8, "dropout": 0.0, **kwargs})


def test_shapes_of_blendshapes_and_features(make_batch):
    face, batch = tiny_face(), make_batch()
    assert face(batch).shape == (2, 12, 5)
    assert face.features(batch).shape == (2, 12, 8)
    assert len(face.tcn.blocks) == 3  # the paper's three TCN layers


def test_loss_is_weighted_mse_plus_velocity_l1():
    face = tiny_face(mse_weight=2.0, velocity_weight=3.0)
    target = torch.zeros(1, 4, 5)
    prediction = torch.arange(4.0).reshape(1, 4, 1).expand(1, 4, 5)  # squared errors 0, 1, 4, 9; differences 1
    torch.testing.assert_close(face.loss(prediction, target), torch.tensor(2.0 * 3.5 + 3.0 * 1.0))
    with pytest.raises(ValueError, match="face"):
        face.loss(prediction, torch.zeros(1, 4, 6))


def test_every_condition_reaches_the_output(make_batch):
    face = tiny_face().eval()
    batch = make_batch()
    reference = face(batch)
    for key, change in (("speaker", lambda v: (v + 1) % 30), ("emotion", lambda v: (v + 1) % 8),
                        ("word", lambda v: (v + 1) % 20), ("audio_features", lambda v: v + 1)):
        changed = dict(batch, **{key: change(batch[key])})
        assert not torch.allclose(face(changed), reference), key


def test_wrong_audio_width_is_reported(make_batch):
    with pytest.raises(ValueError, match=r"audio_features'\] must be \(B, T, 7\)"):
        tiny_face(audio_dim=7)(make_batch())


def test_training_step_learns_on_a_fixed_batch(make_batch):
    face, batch = tiny_face(optimizer=lambda params: torch.optim.Adam(params, lr=1e-2)), make_batch()
    optimizer = face.configure_optimizers()
    losses = []
    for _ in range(30):
        optimizer.zero_grad()
        loss = face.training_step(batch, 0)
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    assert losses[-1] < 0.9 * losses[0]
