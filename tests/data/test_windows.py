"""34/10 windows: counts, BEAT's audio offsets, the static-window filter, whole-file test samples."""
import numpy as np
import pytest
import torch

from hipkit.data.windows import Track, Windows, WholeFiles, audio_length, audio_start, check_pose_diff, window_count


@pytest.mark.parametrize("n", [0, 33, 34, 35, 43, 44, 45, 60, 900, 9000])
def test_window_count_matches_beat_formula(n):
    expected = 0 if n < 34 else int(np.floor((n - 34) / 10)) + 1
    assert window_count(n) == expected
    assert window_count(n) == len(range(0, n - 34 + 1, 10))  # every full window, none past the end


def test_audio_window_is_36266_samples_at_floor_i_10_16000_over_15():
    assert audio_length(34) == 36266  # floor(34 / 15 * 16000) = floor(36266.67)
    assert [audio_start(10 * i) for i in range(5)] == [0, 10666, 21333, 32000, 42666]


def _track(n_frames, pose=None):
    seconds = n_frames // 15
    frames = {"pose": np.arange(n_frames, dtype=np.float32)[:, None].repeat(141, 1) if pose is None else pose,
              "positions": np.zeros((n_frames, 47, 3), np.float32), "face": np.zeros((n_frames, 51), np.float32),
              "audio_features": np.zeros((n_frames, 2), np.float32), "word": np.arange(n_frames),
              "emotion": np.zeros(n_frames, np.int64), "semantic": np.zeros(n_frames, np.float32)}
    return Track("t", frames, np.arange(seconds * 16000, dtype=np.float32), 3)


def test_window_items_slice_frames_and_audio_as_beat():
    track = _track(60)
    windows = Windows.build([track], [track.frames["pose"]], 34, 10, drop_static=True)
    assert len(windows) == 3
    item = windows[2]
    assert item["word"].tolist() == list(range(20, 54))
    assert item["audio"].shape == (36266,) and item["audio"][0].item() == 21333.0
    assert item["speaker"].dtype == torch.int64 and item["speaker"].item() == 3


def test_static_filter_threshold_is_mean_absolute_deviation_below_0_02():
    base = np.zeros((34, 141))
    base[::2] = 0.019 * 2  # |x - mean| = 0.019 everywhere
    assert check_pose_diff(base)
    base[::2] = 0.021 * 2
    assert not check_pose_diff(base)


def test_static_windows_are_dropped():
    pose = np.full((64, 141), 5.0, np.float32)
    pose[0:44:2] += 0.01  # frames 0..43 jitter by 0.005 around their mean: static
    pose[44:] += np.sin(np.arange(20))[:, None]  # frames 44.. move
    track = _track(64, pose)
    kept = Windows.build([track], [pose], 34, 10, drop_static=True)
    assert kept.index[:, 1].tolist() == [20, 30]  # windows at 0 (frames 0..33) and 10 (10..43) are static
    assert len(Windows.build([track], [pose], 34, 10, drop_static=False)) == 4


def test_whole_file_sample_holds_every_frame_and_sample():
    item = WholeFiles([_track(75)])[0]
    assert item["pose"].shape == (75, 141) and item["audio"].shape == (80000,)
