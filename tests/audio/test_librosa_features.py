import numpy as np
import pytest

from hipkit.audio.librosa_features import LibrosaFeatures

SR = 16000


def _tone(freq, seconds, amplitude=0.3):
    return (amplitude * np.sin(2 * np.pi * freq * np.arange(int(seconds * SR)) / SR)).astype(np.float32)


@pytest.mark.parametrize(
    "kwargs, dim",
    [({}, 13 * 3 + 3), ({"deltas": 0}, 16), ({"content": "logmel", "n_mels": 40, "prosody": False}, 40),
     ({"n_mfcc": 20, "deltas": 1, "prosody": False}, 40)],
)
def test_dim_is_exact(kwargs, dim):
    enc = LibrosaFeatures(**kwargs)
    out = enc.encode(_tone(200, 2.3), 34)
    assert enc.dim == dim and out.shape == (34, dim) and out.dtype == np.float32


@pytest.mark.parametrize("freq", [120.0, 200.0])
def test_pitch_column_is_log_f0_of_a_tone(freq):
    out = LibrosaFeatures(deltas=0).encode(_tone(freq, 2.0), 30)
    np.testing.assert_allclose(np.exp(out[2:-2, 13]), freq, rtol=0.01)


def test_energy_doubles_with_amplitude_and_deltas_vanish_on_a_steady_tone():
    enc = LibrosaFeatures(deltas=2)
    quiet, loud = enc.encode(_tone(200, 2.0, 0.1), 30), enc.encode(_tone(200, 2.0, 0.2), 30)
    np.testing.assert_allclose(loud[3:-3, 40] - quiet[3:-3, 40], np.log(2), atol=1e-4)
    assert np.abs(quiet[3:-3, 13:39]).max() < 1e-3 * np.abs(quiet[3:-3, :13]).max()


def test_logmel_of_a_steady_tone_equals_librosa_directly():
    import librosa

    wave = _tone(300, 2.0)
    out = LibrosaFeatures(content="logmel", n_mels=32, prosody=False).encode(wave, 30)
    mel = librosa.feature.melspectrogram(y=wave, sr=SR, n_fft=512, hop_length=160, n_mels=32)
    np.testing.assert_allclose(out[15], librosa.power_to_db(mel, ref=1.0, top_db=None)[:, 100], rtol=1e-4, atol=1e-3)


def test_onset_and_energy_land_on_the_right_pose_frame():
    wave = np.zeros(3 * SR, np.float32)
    wave[SR:] = _tone(250, 2.0)  # sound starts at exactly 1.0 s = pose frame 15
    out = LibrosaFeatures(deltas=0).encode(wave, 45)
    energy, onset = out[:, 14], out[:, 15]
    assert np.argmax(onset) == 15
    assert energy[13] < energy[17] - 10 and energy[13] == pytest.approx(energy[5])
    assert energy[14] < energy[15] < energy[16]


def test_window_features_match_the_whole_file_away_from_the_edges():
    rng = np.random.default_rng(0)
    wave = (0.1 * rng.standard_normal(4 * SR) + _tone(180, 4.0)).astype(np.float32)
    enc = LibrosaFeatures()
    whole = enc.encode(wave, 60)
    window = enc.encode(wave[SR : 3 * SR], 30)  # starts at pose frame 15
    np.testing.assert_allclose(window[4:-4], whole[19:41], rtol=1e-3, atol=1e-3)


def test_silence_gives_finite_features_and_deterministic_output():
    enc = LibrosaFeatures()
    assert np.isfinite(enc.encode(np.zeros(SR, np.float32), 15)).all()
    wave = _tone(200, 1.0)
    assert np.array_equal(enc.encode(wave, 15), enc.encode(wave, 15))


def test_bad_audio_errors():
    enc = LibrosaFeatures()
    with pytest.raises(ValueError, match="empty"):
        enc.encode(np.zeros(0, np.float32), 1)
    with pytest.raises(ValueError, match="2 NaN or infinite"):
        enc.encode(np.array([0.0, np.nan, np.inf] + [0.0] * 2000, np.float32), 1)
    with pytest.raises(ValueError, match="1-D float"):
        enc.encode(np.zeros((2, 2000), np.float32), 1)
    with pytest.raises(ValueError, match="1-D float"):
        enc.encode(np.zeros(2000, np.int16), 1)
    with pytest.raises(ValueError, match="too short for 34 frames"):
        enc.encode(np.zeros(16000, np.float32), 34)
    with pytest.raises(ValueError, match="deltas"):
        LibrosaFeatures(deltas=3)


def test_settings_key_every_option():
    base = LibrosaFeatures().settings()
    assert base["class"] == "LibrosaFeatures" and base["fps"] == 15.0
    assert LibrosaFeatures(n_mfcc=20).settings() != base and LibrosaFeatures(prosody=False).settings() != base
    assert LibrosaFeatures(fps=30.0).settings()["fps"] == 30.0
