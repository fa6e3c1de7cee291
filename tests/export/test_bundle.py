import numpy as np
import pytest

from hipkit.export.bundle import GestureBundle


def test_round_trip_all_fields(tmp_path):
    rng = np.random.default_rng(0)
    bundle = GestureBundle(rng.normal(size=(5, 141)), 15.0, positions=rng.normal(size=(5, 47, 3)),
                           face=rng.uniform(size=(5, 2)), face_names=["jawOpen", "eyeBlinkLeft"],
                           audio=rng.normal(size=(5333,)), audio_sample_rate=16000,
                           metadata={"speaker": 2, "checkpoint": "hip.ckpt"})
    bundle.save(tmp_path / "take.npz")
    loaded = GestureBundle.load(tmp_path / "take.npz")
    for key in ("pose141", "positions", "face", "audio"):
        np.testing.assert_array_equal(getattr(loaded, key), getattr(bundle, key))
    assert (loaded.fps, loaded.audio_sample_rate) == (15.0, 16000)
    assert loaded.face_names == ["jawOpen", "eyeBlinkLeft"]
    assert loaded.metadata == {"speaker": 2, "checkpoint": "hip.ckpt"}


def test_optional_fields_stay_absent(tmp_path):
    GestureBundle(np.zeros((3, 141)), 30.0).save(tmp_path / "take.npz")
    loaded = GestureBundle.load(tmp_path / "take.npz")
    assert loaded.positions is None and loaded.face is None and loaded.face_names is None and loaded.audio is None
    assert set(np.load(tmp_path / "take.npz").files) == {"pose141", "fps", "audio_sample_rate", "metadata"}


def test_validation_and_foreign_files(tmp_path):
    with pytest.raises(ValueError, match=r"pose141 must be \(T, 141\).*face and face_names"):
        GestureBundle(np.zeros((3, 140)), 15.0, face=np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"positions must be \(3, J, 3\)"):
        GestureBundle(np.zeros((3, 141)), 15.0, positions=np.zeros((4, 47, 3)))
    np.savez(tmp_path / "other.npz", x=np.zeros(2))
    with pytest.raises(ValueError, match=r"other.npz: gesture .npz lacks \['pose141'"):
        GestureBundle.load(tmp_path / "other.npz")
    (tmp_path / "text.npz").write_text("hello")
    with pytest.raises(ValueError, match="text.npz: not a readable"):
        GestureBundle.load(tmp_path / "text.npz")
