import numpy as np
import pytest

from hipkit.audio.resample import resample_to_pose_frames


def test_box_mean_matches_hand_computed_windows():
    # Frame k has value k, centres every 10 ms; pose frame t at 15 fps covers [(t - .5)/15, (t + .5)/15).
    features = np.arange(30, dtype=np.float32)[:, None]
    out = resample_to_pose_frames(features, 0.0, 0.01, 5, 15.0)
    # t=0: centres 0..3 (0..30 ms < 33.3 ms); t=1: 4..9 (40..90 ms, 100 ms excluded); t=2: 10..16.
    np.testing.assert_allclose(out[:3, 0], [1.5, 6.5, 13.0])
    assert out.dtype == np.float32 and out.shape == (5, 1)


def test_box_beyond_the_end_takes_the_last_frame():
    features = np.arange(4, dtype=np.float32)[:, None] * [1.0, -1.0]
    out = resample_to_pose_frames(features, 0.0, 0.01, 3, 15.0)
    np.testing.assert_allclose(out, [[1.5, -1.5], [3.0, -3.0], [3.0, -3.0]])


def test_linear_interpolates_at_frame_times_with_offset():
    features = np.arange(20, dtype=np.float64)[:, None] * 2.0
    out = resample_to_pose_frames(features, 0.005, 0.02, 4, 30.0, mode="linear")
    times = np.arange(4) / 30.0
    expected = np.clip((times - 0.005) / 0.02, 0, 19) * 2.0
    np.testing.assert_allclose(out[:, 0], expected, rtol=1e-6)


def test_bad_input():
    with pytest.raises(ValueError, match="shape"):
        resample_to_pose_frames(np.zeros((0, 3)), 0.0, 0.01, 2, 15.0)
    with pytest.raises(ValueError, match="mode"):
        resample_to_pose_frames(np.zeros((3, 3)), 0.0, 0.01, 2, 15.0, mode="cubic")
