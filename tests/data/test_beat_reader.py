"""BEAT take discovery and per-file preprocessing: offsets, joint mapping, trimming, per-frame labels, bad input."""
import warnings

import numpy as np
import pytest
from beat_fixture_files import FACE_NAMES, FrameEnergy, beat_skeleton, motion_rows, write_take

from hipkit.data.beat import BeatName, discover, preprocess, read_beat_pose
from hipkit.data.bvh import read_bvh, write_bvh
from hipkit.data.skeleton import JOINTS, TORSO, _arm, _leg

STEM = "2_scott_0_9_9"


def _only(root, speaker=2):
    files, problems = discover(root, [speaker])
    assert not problems, problems
    return files[0]


def _take(tmp_path, stem=STEM, **kwargs):
    write_take(tmp_path / stem.split("_")[0], stem, **kwargs)
    return preprocess(_only(tmp_path, int(stem.split("_")[0])), FrameEnergy())


def test_names_parse():
    name = BeatName.parse("2_scott_1_12_12")
    assert (name.speaker, name.person, name.kind, name.first, name.last, name.half) == (2, "scott", 1, 12, 12, None)
    assert (name.speaker_index, name.split) == (1, "val")
    assert BeatName.parse("5_stewart_0_3_3_b").time_offset == 30.0
    for bad in ("scott_0_1_1", "2_scott_0_1", "2_scott_0_5_1", "2_scott_0_1_1_c"):
        with pytest.raises(ValueError, match="BEAT file name|reversed"):
            BeatName.parse(bad)


def test_discover_sorts_and_reports_problems(tmp_path):
    for stem in ("2_scott_0_10_10", "2_scott_0_9_9", "2_scott_1_2_2", "2_scott_0_11_11"):
        write_take(tmp_path / "2", stem, 2.0)
    (tmp_path / "2" / "2_scott_0_11_11.csv").unlink()
    write_take(tmp_path / "2", "4_lawrence_0_9_9", 2.0)
    write_take(tmp_path / "2", "2_scott_0_119_119", 2.0)
    files, problems = discover(tmp_path, [2])
    assert "type 0 take 119" in problems["2_scott_0_119_119"]
    assert [f.stem for f in files] == ["2_scott_0_9_9", "2_scott_0_10_10", "2_scott_1_2_2"]
    assert "missing companion file(s) ['2_scott_0_11_11.csv']" in problems["2_scott_0_11_11"]
    assert "speaker 4 inside the folder of speaker 2" in problems["4_lawrence_0_9_9"]
    with pytest.raises(FileNotFoundError, match="no folder for speaker 6"):
        discover(tmp_path, [6])


def test_15_fps_keeps_beat_line_offset_rows(tmp_path):
    out = _take(tmp_path)
    assert read_bvh(tmp_path / "2" / f"{STEM}.bvh").header_lines == 431
    n = len(out["pose"])
    assert n == 60
    np.testing.assert_allclose(out["pose"][:, 0], (1 + 8 * np.arange(n)) / 100, atol=1e-6)  # rows 1, 9, 17, ...


def test_15_fps_offset_follows_the_header_length(tmp_path):
    folder = tmp_path / "2"
    write_take(folder, STEM)
    skeleton = beat_skeleton()
    skeleton.end_sites = {}  # 52 fewer header lines: 379, so rows with (379 + r) % 8 == 0 -> r = 5, 13, ...
    write_bvh(folder / f"{STEM}.bvh", skeleton, motion_rows(481), 1 / 120)
    out = preprocess(_only(tmp_path), FrameEnergy())
    np.testing.assert_allclose(out["pose"][:, 0], (5 + 8 * np.arange(len(out["pose"]))) / 100, atol=1e-6)


def test_read_beat_pose_keeps_beat_rows_at_any_whole_rate_ratio(tmp_path):
    path = tmp_path / "x.bvh"
    write_bvh(path, beat_skeleton(), motion_rows(40), 1 / 30)
    pose, motion = read_beat_pose(path)  # 30 -> 15 fps: every 2; 431 header lines keep rows 1, 3, ..., 39
    assert pose.shape == (20, 141) and motion.frame_time == pytest.approx(1 / 15)
    np.testing.assert_allclose(pose[:, 0], (1 + 2 * np.arange(20)) / 100)
    with pytest.raises(ValueError, match=r"x\.bvh: Frame Time 0\.0333333 s; BEAT motion is 120 fps"):
        read_beat_pose(path, source_fps=120)
    with pytest.raises(ValueError, match=r"x\.bvh: Frame Time 0\.0333.* s is not a whole multiple of 1/20 s"):
        read_beat_pose(path, fps=20)


def test_pose_and_positions_are_picked_by_joint_name(tmp_path):
    reference = _take(tmp_path / "a")
    swapped = TORSO + _arm("Left") + _arm("Right") + _leg("Right") + _leg("Left")  # left arm listed first
    original = read_bvh(tmp_path / "a" / "2" / f"{STEM}.bvh")
    skeleton = beat_skeleton(swapped)
    old_columns = original.skeleton.channel_columns("rotation")
    motion = np.zeros((len(original.motion), skeleton.num_channels))
    motion[:, :6] = original.motion[:, :6]
    for j, columns in enumerate(skeleton.channel_columns("rotation")[1:], start=1):
        motion[:, columns] = original.motion[:, old_columns[JOINTS.index(swapped[j])]]
    skeleton.offsets = original.skeleton.offsets[[JOINTS.index(n) for n in swapped]]
    write_take(tmp_path / "b" / "2", STEM)
    write_bvh(tmp_path / "b" / "2" / f"{STEM}.bvh", skeleton, motion, 1 / 120)
    moved = preprocess(_only(tmp_path / "b"), FrameEnergy())
    np.testing.assert_allclose(moved["pose"], reference["pose"], atol=1e-5)
    np.testing.assert_allclose(moved["positions"], reference["positions"], atol=1e-4)


def test_missing_joints_are_listed_with_the_file(tmp_path):
    joints = [j for j in JOINTS if j not in ("RightHandThumb3", "RightHandThumb4")]
    write_take(tmp_path / "2", STEM, joints=joints)
    with pytest.raises(ValueError, match=rf"{STEM}\.bvh: .*no joint\(s\) \['RightHandThumb3'\]"):
        preprocess(_only(tmp_path), FrameEnergy())


@pytest.mark.parametrize("line, edit, message", [
    (431 + 9, lambda text: text.rsplit("\t", 1)[0], r"motion row 9 .*227 values"),  # row 9 loses its last value
    (431 + 17, lambda text: "nan" + text[text.index("\t"):], r"motion row 17 .*NaN"),
])
def test_bad_motion_row_names_the_file_and_row(tmp_path, line, edit, message):
    write_take(tmp_path / "2", STEM)
    path = tmp_path / "2" / f"{STEM}.bvh"
    lines = path.read_text().split("\n")
    lines[line] = edit(lines[line])
    path.write_text("\n".join(lines))
    with pytest.raises(ValueError, match=rf"{STEM}\.bvh: {message}"):
        preprocess(_only(tmp_path), FrameEnergy())


def test_joint_without_three_rotations_names_the_file(tmp_path):
    write_take(tmp_path / "2", STEM)
    skeleton = beat_skeleton()
    skeleton.channels[JOINTS.index("Neck")] = ["Xrotation", "Yrotation"]
    write_bvh(tmp_path / "2" / f"{STEM}.bvh", skeleton, motion_rows(481, skeleton.num_channels), 1 / 120)
    with pytest.raises(ValueError, match=rf"{STEM}\.bvh: .*\['Neck'\] do not have exactly 3 rotation channels"):
        preprocess(_only(tmp_path), FrameEnergy())


def test_face_keeps_every_fourth_frame(tmp_path):
    import json

    out = _take(tmp_path)
    frames = json.loads((tmp_path / "2" / f"{STEM}.json").read_text())["frames"]
    expected = np.array([f["weights"] for f in frames[::4]][:60], dtype=np.float32)
    np.testing.assert_array_equal(out["face"], expected)
    assert out["face_names"].tolist() == FACE_NAMES


def test_durations_are_trimmed_to_whole_seconds_with_a_warning(tmp_path):
    with pytest.warns(UserWarning, match=r"durations differ \(bvh 5\.0\d s, audio 4\.30 s, face 6\.00 s\); trimmed to 4 s"):
        out = _take(tmp_path, seconds=5.0, audio_seconds=4.3, face_seconds=6.0)
    assert {k: len(v) for k, v in out.items() if v.ndim and k not in ("face_names", "transcript")} == {
        "pose": 60, "positions": 60, "face": 60, "audio": 64000, "audio_features": 60, "word_interval": 60,
        "emotion": 60, "semantic": 60}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _take(tmp_path / "equal", seconds=3.0)


def test_shorter_than_a_second_is_an_error(tmp_path):
    with pytest.raises(ValueError, match=rf"{STEM}: shorter than one second"):
        _take(tmp_path, seconds=3.0, face_seconds=0.9)


def test_labels_use_frame_time_plus_the_b_half_offset(tmp_path):
    words = [(30.0, 30.5, "late"), (30.5, 31.0, " "), (31.2, 32.0, "word")]
    out = _take(tmp_path, stem="5_stewart_0_3_3_b", words=words, emotion=[(30.2, 31.0, 4)],
                semantic=[(31.0, 31.5, 0.5)])
    times = np.arange(60) / 15 + 30.0
    interval = np.full(60, -1)
    interval[(times >= 31.2) & (times <= 32.0)] = 2
    interval[(times >= 30.5) & (times <= 31.0)] = 1
    interval[(times >= 30.0) & (times <= 30.5)] = 0  # 30.5 itself: first interval wins
    assert out["word_interval"].tolist() == interval.tolist()
    assert out["transcript"].tolist() == ["late", " ", "word"]
    assert out["emotion"].tolist() == np.where((times >= 30.2) & (times <= 31.0), 4, 0).tolist()
    np.testing.assert_allclose(out["semantic"], np.where((times >= 31.0) & (times <= 31.5), 0.5, 0.0))
    assert int(out["speaker"]) == 4


def test_positions_ignore_root_translation(tmp_path):
    reference = _take(tmp_path / "a")
    write_take(tmp_path / "b" / "2", STEM)
    path = tmp_path / "b" / "2" / f"{STEM}.bvh"
    bvh = read_bvh(path)
    bvh.motion[:, :3] += np.array([100.0, -50.0, 25.0])
    write_bvh(path, bvh.skeleton, bvh.motion, 1 / 120)
    moved = preprocess(_only(tmp_path / "b"), FrameEnergy())
    np.testing.assert_allclose(moved["positions"], reference["positions"], atol=1e-4)
    assert np.abs(reference["positions"]).max() > 1.0


def test_stereo_44k_audio_is_resampled(tmp_path):
    out = _take(tmp_path, seconds=2.0, audio_rate=44100, audio_channels=2)
    assert out["audio"].shape == (32000,) and out["audio"].dtype == np.float32


def test_motion_that_is_not_120_fps_is_rejected(tmp_path):
    write_take(tmp_path / "2", STEM)
    write_bvh(tmp_path / "2" / f"{STEM}.bvh", beat_skeleton(), motion_rows(200), 1 / 60)
    with pytest.raises(ValueError, match=rf"{STEM}\.bvh: Frame Time 0\.0166667 s; BEAT motion is 120 fps"):
        preprocess(_only(tmp_path), FrameEnergy())
