"""HIP's h^v: two local wav2vec 2.0 models (content, emotion) concatenated at the pose frame rate."""
import numpy as np
import pytest
import torch

transformers = pytest.importorskip("transformers")

from tiny_wav2vec2 import save_tiny_wav2vec2  # noqa: E402

from hipkit.audio.content_emotion import ContentEmotionFeatures  # noqa: E402
from hipkit.audio.wav2vec2 import Wav2Vec2Features  # noqa: E402


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """A tiny random ASR-style encoder (32-d) and a tiny random emotion classifier (24-d, with its head)."""
    return (save_tiny_wav2vec2(tmp_path_factory.mktemp("content"), 32),
            save_tiny_wav2vec2(tmp_path_factory.mktemp("emotion"), 24, classifier=True))


def test_features_are_content_then_emotion_at_pose_frames(models):
    content, emotion = models
    wave = (0.1 * np.random.default_rng(0).standard_normal(16000)).astype(np.float32)
    encoder = ContentEmotionFeatures(content, emotion, fps=15.0)
    out = encoder.encode(wave, 15)
    assert encoder.dim == 56 and out.shape == (15, 56) and out.dtype == np.float32
    np.testing.assert_array_equal(out[:, :32], Wav2Vec2Features(content, fps=15.0).encode(wave, 15))
    np.testing.assert_array_equal(out[:, 32:], Wav2Vec2Features(emotion, fps=15.0).encode(wave, 15))
    classifier = transformers.Wav2Vec2ForSequenceClassification.from_pretrained(emotion).eval()
    inputs = torch.from_numpy(wave)[None]
    with torch.no_grad():  # the emotion features are the classifier's own encoder states (trained weights, no head)
        expected = classifier.wav2vec2(inputs).last_hidden_state
        torch.testing.assert_close(encoder.emotion.model(inputs).last_hidden_state, expected)


def test_settings_key_the_cache_on_both_models_and_layers(models):
    content, emotion = models
    base = ContentEmotionFeatures(content, emotion).settings()
    assert base["class"] == "ContentEmotionFeatures" and base["content"]["model_dir"] == str(content.resolve())
    assert ContentEmotionFeatures(content, emotion, emotion_layer=1).settings() != base
    assert ContentEmotionFeatures(emotion, content).settings() != base


def test_a_missing_model_folder_is_named(models, tmp_path):
    with pytest.raises(FileNotFoundError, match=f"wav2vec2 model_dir {tmp_path / 'nope'} is not a folder"):
        ContentEmotionFeatures(models[0], tmp_path / "nope")
