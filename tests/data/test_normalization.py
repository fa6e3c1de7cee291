"""BEAT's pooled normalisation statistics vs a hand computation, the corrected mode, save/load."""
import numpy as np
import pytest
import torch

from hipkit.data.normalization import Moments, NormStats, StatsInput, compute_norm_stats, feature_stats


def _speaker_files():
    rng = np.random.default_rng(0)
    files = []
    for speaker, split, frames, seconds, shift in [(2, "train", 30, 2, 0.0), (2, "test", 15, 1, 1.0),
                                                   (4, "train", 45, 3, 5.0), (4, "val", 15, 3, -2.0)]:
        files.append(StatsInput(speaker, split, rng.normal(shift, 1 + shift**2 / 10, (frames, 141)),
                                rng.random((frames, 51)) + shift, rng.normal(shift / 10, 0.1, seconds * 16000)))
    return files


def test_official_stats_pool_per_speaker_moments_by_audio_minutes():
    files = _speaker_files()
    stats = compute_norm_stats(files, "official")
    for key, got_mean, got_std in [("pose", stats.pose_mean, stats.pose_std), ("face", stats.face_mean, stats.face_std)]:
        per = {}
        for speaker in (2, 4):
            rows = np.concatenate([getattr(f, key) for f in files if f.speaker == speaker])  # every split
            minutes = sum(len(f.audio) for f in files if f.speaker == speaker) / 16000 / 60
            per[speaker] = (rows.mean(0), rows.std(0), minutes)
        w = np.array([per[s][2] for s in (2, 4)])  # 3/60 and 6/60 minutes
        mu = (w[0] * per[2][0] + w[1] * per[4][0]) / w.sum()
        var = (w[0] * (per[2][1] ** 2 + (per[2][0] - mu) ** 2) + w[1] * (per[4][1] ** 2 + (per[4][0] - mu) ** 2)) / w.sum()
        np.testing.assert_allclose(got_mean.numpy(), mu, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(got_std.numpy(), np.sqrt(var), rtol=1e-5)
    audio2 = np.concatenate([f.audio for f in files if f.speaker == 2])
    audio4 = np.concatenate([f.audio for f in files if f.speaker == 4])
    mu = (3 * audio2.mean() + 6 * audio4.mean()) / 9
    np.testing.assert_allclose(stats.audio_mean, mu, rtol=1e-6)
    var = (3 * (audio2.var() + (audio2.mean() - mu) ** 2) + 6 * (audio4.var() + (audio4.mean() - mu) ** 2)) / 9
    np.testing.assert_allclose(stats.audio_std, np.sqrt(var), rtol=1e-6)
    assert stats.pose_mean.dtype == torch.float32 and stats.pose_mean.shape == (141,) and stats.mode == "official"


def test_corrected_stats_use_train_frames_only_and_clamp_std():
    files = _speaker_files()
    for f in files:
        f.face[:, 7] = 0.25  # a constant blendshape
    stats = compute_norm_stats(files, "corrected")
    train = np.concatenate([f.pose for f in files if f.split == "train"])
    np.testing.assert_allclose(stats.pose_mean.numpy(), train.mean(0), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(stats.pose_std.numpy(), train.std(0), rtol=1e-5)
    assert stats.face_std[7].item() == pytest.approx(1e-8) and not stats.zero_std_channels()
    official = compute_norm_stats(files, "official")
    assert official.zero_std_channels() == {"face": [7]}


def test_moments_merge_equals_moments_of_concatenation():
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(7, 3)), rng.normal(3, 2, size=(11, 3))
    merged = Moments.of(a).merge(Moments.of(b))
    np.testing.assert_allclose(merged.mean, np.concatenate([a, b]).mean(0))
    np.testing.assert_allclose(merged.var, np.concatenate([a, b]).var(0))


def test_normalize_round_trip_and_save_load(tmp_path):
    stats = compute_norm_stats(_speaker_files(), "official")
    pose = torch.randn(2, 5, 141) * 10
    np.testing.assert_allclose(stats.denormalize_pose(stats.normalize_pose(pose)), pose, atol=1e-4)
    stats.save(tmp_path / "stats.npz")
    loaded = NormStats.load(tmp_path / "stats.npz")
    for key in ("pose_mean", "pose_std", "face_mean", "face_std"):
        assert torch.equal(getattr(loaded, key), getattr(stats, key))
    assert (loaded.audio_mean, loaded.audio_std, loaded.mode) == (stats.audio_mean, stats.audio_std, "official")
    assert [p.name for p in tmp_path.iterdir()] == ["stats.npz"]
    (tmp_path / "bad.npz").write_bytes(b"nope")
    with pytest.raises(ValueError, match="bad.npz: not a hipkit NormStats"):
        NormStats.load(tmp_path / "bad.npz")


def test_no_train_files_is_an_error():
    files = [f for f in _speaker_files() if f.split != "train"]
    with pytest.raises(ValueError, match="no train files"):
        compute_norm_stats(files, "corrected")


def test_feature_stats_are_the_moments_of_all_rows_with_a_floor():
    rng = np.random.default_rng(1)
    blocks = [rng.normal(3.0, 40.0, (n, 4)) for n in (5, 17, 2)]
    blocks[1][:, 2] = blocks[0][:, 2] = blocks[2][:, 2] = 7.0  # a constant column
    mean, std = feature_stats(iter(blocks))
    rows = np.concatenate(blocks)
    np.testing.assert_allclose(mean, rows.mean(0), rtol=1e-6)
    np.testing.assert_allclose(std[[0, 1, 3]], rows.std(0)[[0, 1, 3]], rtol=1e-6)
    assert std[2] == np.float32(1e-8) and mean.dtype == std.dtype == np.float32
    with pytest.raises(ValueError, match="no train files"):
        feature_stats(iter([]))
