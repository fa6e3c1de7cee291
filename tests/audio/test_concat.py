import numpy as np
import pytest

from hipkit.audio.concat import ConcatFeatures
from hipkit.audio.librosa_features import LibrosaFeatures


def test_columns_are_each_encoders_in_order_and_settings_hold_them_all():
    mfcc, mel = LibrosaFeatures(prosody=False), LibrosaFeatures(content="logmel", n_mels=16, prosody=False)
    encoder = ConcatFeatures([mfcc, mel])
    wave = (0.1 * np.random.default_rng(0).standard_normal(16000)).astype(np.float32)
    features = encoder.frames(wave, 12, "wave")
    assert features.shape == (12, 39 + 16) and encoder.dim == 55 and encoder.fps == 15.0
    np.testing.assert_array_equal(features[:, :39], mfcc.encode(wave, 12))
    np.testing.assert_array_equal(features[:, 39:], mel.encode(wave, 12))
    assert encoder.settings()["encoders"] == [mfcc.settings(), mel.settings()]


def test_encoders_must_share_the_frame_rate():
    with pytest.raises(ValueError, match="fps"):
        ConcatFeatures([LibrosaFeatures(fps=15), LibrosaFeatures(fps=30)])
    with pytest.raises(ValueError, match="at least one"):
        ConcatFeatures([])
