import numpy as np
import pybvh
import pytest

from hipkit.data.bvh import BvhSkeleton, read_bvh
from hipkit.data.skeleton import BEAT141_CHANNELS, BEAT141_JOINTS, JOINTS
from hipkit.export.bvh_export import write_pose_bvh


def _pose(frames: int, seed: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-170.0, 170.0, (frames, 141))


def test_beat_template_round_trip_with_hipkit_reader(tmp_path, beat_template):
    pose = _pose(5)
    write_pose_bvh(tmp_path / "out.bvh", pose, beat_template, fps=15)
    motion = read_bvh(tmp_path / "out.bvh")
    assert motion.motion.shape == (5, 228)
    assert motion.frame_time == pytest.approx(1 / 15)
    np.testing.assert_allclose(motion.motion[:, BEAT141_CHANNELS], pose, atol=1e-6)
    others = np.setdiff1d(np.arange(228), np.r_[BEAT141_CHANNELS, 0:3])
    assert np.all(motion.motion[:, others] == 0.0)
    np.testing.assert_allclose(motion.motion[:, :3], np.tile(beat_template.offsets[0], (5, 1)), atol=1e-6)
    np.testing.assert_allclose(motion.skeleton.offsets, beat_template.offsets, atol=1e-6)
    assert motion.skeleton.names == JOINTS


def test_root_positions_written(tmp_path, beat_template):
    root = np.arange(12.0).reshape(4, 3)
    write_pose_bvh(tmp_path / "out.bvh", _pose(4), beat_template, fps=30, root_positions=root)
    np.testing.assert_allclose(read_bvh(tmp_path / "out.bvh").motion[:, :3], root, atol=1e-6)


def test_independent_parser_pybvh_reads_the_same_angles(tmp_path, beat_template):
    pose = _pose(6, seed=2)
    write_pose_bvh(tmp_path / "out.bvh", pose, beat_template, fps=15)
    parsed = pybvh.read_bvh_file(tmp_path / "out.bvh", world_up="+y")
    assert parsed.frame_count == 6 and parsed.joint_names == JOINTS
    angles = np.degrees(parsed.joint_angles[:, [parsed.joint_index[n] for n in BEAT141_JOINTS]])
    np.testing.assert_allclose(angles.reshape(6, 141), pose, atol=1e-5)
    np.testing.assert_allclose(parsed.root_pos, np.tile(beat_template.offsets[0], (6, 1)), atol=1e-6)


def _foreign_template() -> BvhSkeleton:
    """A different hierarchy: extra joints, root rotations before positions, ZXY order, joints in another order."""
    names = ["Root", "Extra"] + list(reversed(BEAT141_JOINTS))
    parents = [-1, 0] + [1] * len(BEAT141_JOINTS)
    channels = [["Zrotation", "Xrotation", "Yrotation", "Xposition", "Yposition", "Zposition"],
                ["Yrotation", "Xrotation", "Zrotation"]]
    channels += [["Zrotation", "Xrotation", "Yrotation"] for _ in BEAT141_JOINTS]
    offsets = np.random.default_rng(3).normal(size=(len(names), 3))
    return BvhSkeleton(names, parents, offsets, channels, {len(names) - 1: np.ones(3)})


def test_foreign_hierarchy_mapped_by_name_in_declared_channel_order(tmp_path):
    template = _foreign_template()
    pose, root = _pose(3, seed=4), np.random.default_rng(5).normal(size=(3, 3))
    write_pose_bvh(tmp_path / "out.bvh", pose, template, fps=20, root_positions=root)
    motion = read_bvh(tmp_path / "out.bvh")
    np.testing.assert_allclose(motion.motion[:, template.rotation_columns(BEAT141_JOINTS)], pose, atol=1e-6)
    np.testing.assert_allclose(motion.motion[:, 3:6], root, atol=1e-6)
    assert np.all(motion.motion[:, [0, 1, 2, 6, 7, 8]] == 0.0)
    parsed = pybvh.read_bvh_file(tmp_path / "out.bvh", world_up="+y")  # reorders the root channels
    np.testing.assert_allclose(parsed.root_pos, root, atol=1e-6)
    angles = np.degrees(parsed.joint_angles[:, [parsed.joint_index[n] for n in BEAT141_JOINTS]])
    np.testing.assert_allclose(angles.reshape(3, 141), pose, atol=1e-5)


def test_beat_layout_columns_are_beat141_channels(beat_template):
    np.testing.assert_array_equal(beat_template.rotation_columns(BEAT141_JOINTS), BEAT141_CHANNELS)


def test_bad_input_errors_name_the_problem(tmp_path, beat_template):
    with pytest.raises(ValueError, match=r"out.bvh.*\(frames >= 1, 141\)"):
        write_pose_bvh(tmp_path / "out.bvh", np.zeros((4, 140)), beat_template, fps=15)
    with pytest.raises(ValueError, match="NaN"):
        write_pose_bvh(tmp_path / "out.bvh", np.full((2, 141), np.nan), beat_template, fps=15)
    with pytest.raises(ValueError, match=r"root_positions must be \(2, 3\)"):
        write_pose_bvh(tmp_path / "out.bvh", np.zeros((2, 141)), beat_template, fps=15, root_positions=np.zeros(3))
    small = BvhSkeleton(["Hips", "Spine"], [-1, 0], np.zeros((2, 3)), [["Xrotation"] * 0, ["Xrotation"]])
    with pytest.raises(ValueError, match="cannot hold BEAT-141 poses.*no joint"):
        write_pose_bvh(tmp_path / "out.bvh", np.zeros((2, 141)), small, fps=15)
    assert not (tmp_path / "out.bvh").exists()


def test_beat_skeleton_output_keeps_beats_431_header_lines(tmp_path):
    from hipkit.data.synth.rest_pose import beat_skeleton

    pose = _pose(3, seed=6)
    write_pose_bvh(tmp_path / "out.bvh", pose, beat_skeleton(), fps=15)
    lines = (tmp_path / "out.bvh").read_text().splitlines()
    assert len(lines) == 431 + 3 and lines[430].startswith("Frame Time:")
    rows = np.array([line.split() for line in lines[431:]], dtype=float)
    np.testing.assert_allclose(rows[:, BEAT141_CHANNELS], pose, atol=1e-6)  # what BEAT's own loaders slice
