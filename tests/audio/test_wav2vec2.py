import json

import numpy as np
import pytest
import torch

transformers = pytest.importorskip("transformers")

from tiny_wav2vec2 import save_tiny_wav2vec2  # noqa: E402

from hipkit.audio.wav2vec2 import Wav2Vec2Features  # noqa: E402

SR = 16000


@pytest.fixture(scope="module")
def tiny_dir(tmp_path_factory):
    """A randomly initialised 2-layer wav2vec2: stride 5 * 2 = 10 samples, receptive field 10 + 2 * 5 = 20."""
    return save_tiny_wav2vec2(tmp_path_factory.mktemp("w2v"))


def _wave(seconds=0.5):
    return (0.1 * np.random.default_rng(0).standard_normal(int(seconds * SR))).astype(np.float32)


def test_frames_are_interpolated_at_pose_times_from_the_model_output(tiny_dir):
    enc = Wav2Vec2Features(tiny_dir, fps=30.0, normalize=False)
    assert (enc.stride, enc.receptive_field, enc.dim) == (10, 20, 32)
    wave = _wave()
    out = enc.encode(wave, 15)
    with torch.no_grad():
        hidden = enc.model(torch.from_numpy(wave)[None]).last_hidden_state[0].numpy()
    position = (np.arange(15) / 30.0 * SR - 9.5) / 10  # frame k centred at sample 10 k + 9.5
    grid = np.arange(len(hidden))
    expected = np.stack([np.interp(np.clip(position, 0, None), grid, hidden[:, d]) for d in range(32)], axis=1)
    assert out.shape == (15, 32) and out.dtype == np.float32
    np.testing.assert_allclose(out, expected, rtol=1e-5, atol=1e-6)


def test_layer_selection_and_settings(tiny_dir):
    wave = _wave()
    last = Wav2Vec2Features(tiny_dir, layer=None)
    first = Wav2Vec2Features(tiny_dir, layer=0)
    two = Wav2Vec2Features(tiny_dir, layer=2)
    assert not np.allclose(first.encode(wave, 7), last.encode(wave, 7))
    assert first.settings()["layer"] == 0 and first.settings()["checkpoint"] == last.settings()["checkpoint"]
    assert two.encode(wave, 7).shape == (7, 32)
    with pytest.raises(ValueError, match=r"layer must be in 0\.\.2"):
        Wav2Vec2Features(tiny_dir, layer=3)


def test_normalize_makes_output_gain_invariant(tiny_dir):
    enc = Wav2Vec2Features(tiny_dir)
    wave = _wave()
    np.testing.assert_allclose(enc.encode(wave, 7), enc.encode(4 * wave, 7), rtol=1e-4, atol=1e-4)


def test_missing_or_wrong_checkpoint_errors(tmp_path, tiny_dir):
    with pytest.raises(FileNotFoundError, match="not a folder"):
        Wav2Vec2Features(tmp_path / "nope")
    with pytest.raises(ValueError, match="config.json: cannot read"):
        Wav2Vec2Features(tmp_path)
    (tmp_path / "config.json").write_text(json.dumps({"model_type": "bert"}))
    with pytest.raises(ValueError, match="model_type is 'bert', expected 'wav2vec2'"):
        Wav2Vec2Features(tmp_path)
    (tmp_path / "config.json").write_text((tiny_dir / "config.json").read_text())
    with pytest.raises(FileNotFoundError, match="no weights"):
        Wav2Vec2Features(tmp_path)
    with pytest.raises(ValueError, match="NaN"):
        Wav2Vec2Features(tiny_dir).encode(np.full(SR, np.nan, np.float32), 3)
