import json

import numpy as np
import pytest

from hipkit.data.annotations import read_face_json
from hipkit.export.face_json import write_face_json

NAMES = ["jawOpen", "mouthSmileLeft", "browInnerUp"]


def test_model_rate_round_trip(tmp_path):
    face = np.random.default_rng(0).uniform(0, 1, (7, 3))
    write_face_json(tmp_path / "f.json", face, NAMES, fps_in=15, fps_out=None)
    track = read_face_json(tmp_path / "f.json")
    assert track.names == NAMES
    np.testing.assert_allclose(track.weights, face, atol=1e-6)
    times = [frame["time"] for frame in json.loads((tmp_path / "f.json").read_text())["frames"]]
    np.testing.assert_allclose(times, np.arange(7) / 15, atol=1e-6)


def test_upsampling_to_60_fps_interpolates_and_every_fourth_frame_is_the_input(tmp_path):
    face = np.array([[0.0, 1.0, 0.2], [0.4, 0.0, 0.2], [1.0, 0.5, 0.2]])
    write_face_json(tmp_path / "f.json", face, NAMES, fps_in=15)
    data = json.loads((tmp_path / "f.json").read_text())
    weights = read_face_json(tmp_path / "f.json").weights
    assert weights.shape == (9, 3)
    np.testing.assert_allclose(weights[::4], face, atol=1e-6)
    np.testing.assert_allclose(weights[1:4, 0], [0.1, 0.2, 0.3], atol=1e-6)  # (0 -> 0.4) at 1/4, 2/4, 3/4
    np.testing.assert_allclose(weights[5:8, 1], [0.125, 0.25, 0.375], atol=1e-6)
    np.testing.assert_allclose([f["time"] for f in data["frames"]], np.arange(9) / 60, atol=1e-6)


def test_errors(tmp_path):
    with pytest.raises(ValueError, match=r"f.json.*\(frames >= 1, 3\)"):
        write_face_json(tmp_path / "f.json", np.zeros((4, 2)), NAMES, fps_in=15)
    with pytest.raises(ValueError, match="NaN"):
        write_face_json(tmp_path / "f.json", np.full((4, 3), np.inf), NAMES, fps_in=15)
    with pytest.raises(ValueError, match="fps_in and fps_out must be > 0"):
        write_face_json(tmp_path / "f.json", np.zeros((4, 3)), NAMES, fps_in=0)
    assert list(tmp_path.iterdir()) == []
