import pytest
import torch

from hipkit.components.fusion import FusionNet


def tiny_fusion(**kwargs):
    torch.manual_seed(0)
    return FusionNet(**{"audio_dim": 6, "vocab_size": 20, "face_dim": 3, "word_dim": 4, "hidden": 8, "out_dim": 7,
                        **kwargs})


def test_shape_and_face_features_matter(make_batch):
    fusion, batch = tiny_fusion(), make_batch()
    face = torch.randn(2, 12, 3)
    out = fusion(batch, face)
    assert out.shape == (2, 12, 7)
    assert not torch.allclose(fusion(batch, face + 1), out)


def test_fusion_is_causal_in_time(make_batch):
    # Eq. 9: h_t depends on h_{t-1}: a unidirectional LSTM, so the future cannot change the past.
    fusion, batch = tiny_fusion(face_dim=0), make_batch()
    changed = dict(batch, audio_features=batch["audio_features"].clone())
    changed["audio_features"][:, 8:] += 1.0
    before, after = fusion(batch), fusion(changed)
    torch.testing.assert_close(after[:, :8], before[:, :8])
    assert not torch.allclose(after[:, 8:], before[:, 8:])


def test_face_features_must_match_face_dim(make_batch):
    batch = make_batch()
    with pytest.raises(ValueError, match=r"face_dim=3\) needs face features"):
        tiny_fusion()(batch, None)
    with pytest.raises(ValueError, match="face_dim=0"):
        tiny_fusion(face_dim=0)(batch, torch.randn(2, 12, 3))


def test_missing_condition_is_named(make_batch):
    batch = make_batch()
    del batch["speaker"]
    with pytest.raises(KeyError, match="speaker"):
        tiny_fusion(face_dim=0)(batch)
