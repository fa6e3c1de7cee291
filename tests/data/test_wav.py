"""load_wave: mono 16 kHz float32 like librosa.load(sr=16000), clear errors for bad files."""
import warnings

import numpy as np
import pytest
import soundfile as sf

from hipkit.data.wav import load_wave


def _tone(rate, seconds=0.5, channels=1):
    t = np.arange(int(rate * seconds)) / rate
    wave = np.stack([0.2 * (c + 1) * np.sin(2 * np.pi * 220 * t) for c in range(channels)], axis=1)
    return wave.astype(np.float32)


def test_16k_mono_keeps_every_sample(tmp_path):
    wave = _tone(16000)
    sf.write(tmp_path / "a.wav", wave, 16000, subtype="FLOAT")
    out = load_wave(tmp_path / "a.wav")
    assert out.dtype == np.float32 and out.shape == (8000,)
    np.testing.assert_array_equal(out, wave[:, 0])


def test_stereo_is_averaged_to_mono(tmp_path):
    wave = _tone(16000, channels=2)
    sf.write(tmp_path / "b.wav", wave, 16000, subtype="FLOAT")
    np.testing.assert_allclose(load_wave(tmp_path / "b.wav"), wave.mean(axis=1), atol=1e-7)


@pytest.mark.parametrize("rate, ext", [(44100, "wav"), (48000, "flac"), (22050, "mp3")])
def test_other_rates_and_formats_are_resampled_like_librosa_load(tmp_path, rate, ext):
    import librosa

    path = tmp_path / f"c.{ext}"
    sf.write(path, _tone(rate, channels=2), rate)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = load_wave(path)
    reference, _ = librosa.load(path, sr=16000)
    assert out.dtype == np.float32 and out.shape == reference.shape
    np.testing.assert_allclose(out, reference, atol=1e-5)
    if ext != "mp3":  # mp3 adds encoder delay
        assert abs(len(out) - 8000) <= 1


def test_truncated_wav_names_the_file(tmp_path):
    path = tmp_path / "t.wav"
    sf.write(path, _tone(16000), 16000, subtype="PCM_16")
    path.write_bytes(path.read_bytes()[:5000])
    with pytest.raises(ValueError, match=r"t\.wav: truncated WAV, the header declares 16000 bytes"):
        load_wave(path)


def test_corrupt_and_empty_files_are_rejected(tmp_path):
    corrupt = tmp_path / "x.wav"
    corrupt.write_bytes(np.random.default_rng(0).bytes(3000))
    with pytest.raises(ValueError, match=r"x\.wav: cannot decode audio"):
        load_wave(corrupt)
    empty = tmp_path / "e.wav"
    empty.write_bytes(b"")
    with pytest.raises(ValueError, match=r"e\.wav: audio file is empty"):
        load_wave(empty)
    with pytest.raises(ValueError, match="not found"):
        load_wave(tmp_path / "missing.wav")


def test_zero_samples_and_nan_samples_are_rejected(tmp_path):
    sf.write(tmp_path / "z.wav", np.zeros((0, 1), dtype=np.float32), 16000)
    with pytest.raises(ValueError, match=r"z\.wav: audio file holds no samples"):
        load_wave(tmp_path / "z.wav")
    wave = _tone(16000)
    wave[10] = np.nan
    sf.write(tmp_path / "n.wav", wave, 16000, subtype="FLOAT")
    with pytest.raises(ValueError, match=r"n\.wav: audio contains 1 NaN/inf"):
        load_wave(tmp_path / "n.wav")
