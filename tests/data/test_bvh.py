"""BVH reader/writer: hand-written file, round trip, BEAT downsampling offset, pybvh agreement, error messages."""
import numpy as np
import pytest

from hipkit.data.bvh import BvhSkeleton, beat_frame_offset, extract_channels, read_bvh, write_bvh
from hipkit.data.skeleton import BEAT141_CHANNELS, BEAT141_JOINTS, JOINTS, PARENTS

HAND_WRITTEN = """HIERARCHY
ROOT Hips
{
\tOFFSET 0.5 1.0 2.0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Spine
\t{
\t\tOFFSET 0 10 0
\t\tCHANNELS 3 Xrotation Yrotation Zrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 5 0
\t\t}
\t}
\tJOINT Leg
\t{
\t\tOFFSET 3 -10 0.25
\t\tCHANNELS 3 Yrotation Zrotation Xrotation
\t}
}
MOTION
Frames: 2
Frame Time: 0.008333
1 2 3 4 5 6 7 8 9 10 11 12
-1.5 -2 -3 -4 -5 -6 -7 -8 -9 -10 -11 1e-3
"""


def _write_text(tmp_path, text, name="file.bvh"):
    path = tmp_path / name
    path.write_text(text)
    return path


def beat_like_skeleton(rng):
    """BEAT's 75 joints/parents, random offsets, root 6 channels, others ZXY, an End Site on every leaf."""
    leaves = set(range(len(JOINTS))) - set(PARENTS)
    channels = [["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]]
    channels += [["Zrotation", "Xrotation", "Yrotation"]] * (len(JOINTS) - 1)
    return BvhSkeleton(list(JOINTS), list(PARENTS), rng.normal(0, 5, (len(JOINTS), 3)), channels,
                       {j: rng.normal(0, 2, 3) for j in sorted(leaves)})


def test_parses_hand_written_file(tmp_path, engine):
    bvh = read_bvh(_write_text(tmp_path, HAND_WRITTEN))
    skeleton = bvh.skeleton
    assert skeleton.names == ["Hips", "Spine", "Leg"]
    assert skeleton.parents == [-1, 0, 0]
    np.testing.assert_array_equal(skeleton.offsets, [[0.5, 1, 2], [0, 10, 0], [3, -10, 0.25]])
    assert skeleton.channels[2] == ["Yrotation", "Zrotation", "Xrotation"]
    assert list(skeleton.end_sites) == [1]
    np.testing.assert_array_equal(skeleton.end_sites[1], [0, 5, 0])
    assert skeleton.num_channels == 12
    assert [skeleton.rotation_order(j) for j in range(3)] == ["ZXY", "XYZ", "YZX"]
    assert [c.tolist() for c in skeleton.channel_columns("position")] == [[0, 1, 2], [], []]
    assert skeleton.rotation_columns(["Leg", "Hips"]).tolist() == [9, 10, 11, 3, 4, 5]
    np.testing.assert_array_equal(bvh.motion[0], np.arange(1, 13))
    np.testing.assert_array_equal(bvh.motion[1], [-1.5, -2, -3, -4, -5, -6, -7, -8, -9, -10, -11, 0.001])
    assert bvh.header_lines == 23 and bvh.frame_time == 0.008333


def test_index_names_missing_joints():
    skeleton = BvhSkeleton(["A", "B"], [-1, 0], np.zeros((2, 3)), [["Xrotation"], []])
    assert skeleton.index(["B", "A"]).tolist() == [1, 0]
    with pytest.raises(ValueError, match=r"no joint\(s\) \['C', 'D'\]"):
        skeleton.index(["A", "C", "D"])


def test_write_read_round_trip(tmp_path, engine):
    rng = np.random.default_rng(0)
    skeleton = BvhSkeleton(["Root", "A", "B", "C"], [-1, 0, 1, 0], rng.normal(size=(4, 3)),
                           [["Zrotation", "Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation"],
                            ["Xrotation", "Zrotation", "Yrotation"], ["Yrotation", "Xrotation", "Zrotation"],
                            ["Zrotation", "Yrotation", "Xrotation"]],
                           {2: rng.normal(size=3), 3: rng.normal(size=3)})
    motion = rng.uniform(-180, 180, (17, skeleton.num_channels))
    path = tmp_path / "round.bvh"
    write_bvh(path, skeleton, motion, 1 / 120)
    bvh = read_bvh(path)
    assert bvh.skeleton.names == skeleton.names and bvh.skeleton.parents == skeleton.parents
    assert bvh.skeleton.channels == skeleton.channels
    np.testing.assert_allclose(bvh.skeleton.offsets, skeleton.offsets, atol=5e-7)
    assert sorted(bvh.skeleton.end_sites) == [2, 3]
    np.testing.assert_allclose(bvh.skeleton.end_sites[3], skeleton.end_sites[3], atol=5e-7)
    np.testing.assert_allclose(bvh.motion, motion, atol=5e-7, rtol=0)
    assert bvh.frame_time == pytest.approx(1 / 120, rel=1e-8)
    assert [p.name for p in tmp_path.iterdir()] == ["round.bvh"]  # no temp file left behind


def test_failed_write_keeps_the_old_file(tmp_path):
    path = _write_text(tmp_path, HAND_WRITTEN)
    skeleton = read_bvh(path).skeleton
    with pytest.raises(ValueError, match="NaN"):
        write_bvh(path, skeleton, np.full((2, 12), np.nan), 0.1)
    with pytest.raises(ValueError, match=r"\(frames, 12\)"):
        write_bvh(path, skeleton, np.zeros((2, 11)), 0.1)
    assert path.read_text() == HAND_WRITTEN
    assert len(list(tmp_path.iterdir())) == 1


def test_writer_rejects_joints_out_of_depth_first_order(tmp_path):
    skeleton = BvhSkeleton(["R", "A", "B", "A1"], [-1, 0, 0, 1], np.zeros((4, 3)), [[]] * 4)
    with pytest.raises(ValueError, match="depth-first"):
        write_bvh(tmp_path / "x.bvh", skeleton, np.zeros((1, 0)), 0.1)


def test_beat_downsampling_keeps_file_lines_divisible_by_8(tmp_path, engine):
    rng = np.random.default_rng(1)
    skeleton = beat_like_skeleton(rng)
    motion = rng.uniform(-90, 90, (40, skeleton.num_channels))
    path = tmp_path / "beat.bvh"
    write_bvh(path, skeleton, motion, 1 / 120)
    bvh_full = read_bvh(path)
    assert bvh_full.header_lines == 431 and bvh_full.skeleton.num_channels == 228
    offset = beat_frame_offset(bvh_full.header_lines, 8)
    assert offset == 1
    bvh = read_bvh(path, every=8, offset=offset)
    # Independent selection: the 0-based file lines i with i % 8 == 0 after the header.
    lines = path.read_text().splitlines()
    kept = [[float(v) for v in lines[i].split()] for i in range(431, len(lines)) if i % 8 == 0]
    np.testing.assert_array_equal(bvh.motion, kept)
    np.testing.assert_array_equal(bvh.motion, bvh_full.motion[[1, 9, 17, 25, 33]])
    assert bvh.frame_time == pytest.approx(8 / 120)
    beat141 = extract_channels(bvh.motion, bvh.skeleton.rotation_columns(BEAT141_JOINTS))
    np.testing.assert_array_equal(beat141, bvh.motion[:, BEAT141_CHANNELS])


def test_beat_frame_offset_values():
    assert [beat_frame_offset(431, 8), beat_frame_offset(432, 8), beat_frame_offset(24, 8)] == [1, 0, 0]
    assert beat_frame_offset(10, 4) == 2
    with pytest.raises(ValueError, match="every"):
        beat_frame_offset(431, 0)


def test_pybvh_reads_our_file_with_the_same_angles(tmp_path):
    pybvh = pytest.importorskip("pybvh")
    rng = np.random.default_rng(2)
    skeleton = BvhSkeleton(["Hips", "Spine", "Head", "Leg"], [-1, 0, 1, 0], rng.normal(0, 5, (4, 3)),
                           [["Zrotation", "Xrotation", "Yrotation", "Xposition", "Yposition", "Zposition"],
                            ["Xrotation", "Yrotation", "Zrotation"], ["Yrotation", "Zrotation", "Xrotation"],
                            ["Zrotation", "Yrotation", "Xrotation"]], {2: np.array([0, 3.0, 0]), 3: np.ones(3)})
    motion = rng.uniform(-170, 170, (9, skeleton.num_channels))
    path = tmp_path / "ours.bvh"
    write_bvh(path, skeleton, motion, 1 / 30)
    theirs = pybvh.read_bvh_file(path, world_up="+y")
    assert theirs.joint_names == skeleton.names
    assert theirs.euler_orders == ["ZXY", "XYZ", "YZX", "ZYX"]
    ours = read_bvh(path)
    np.testing.assert_allclose(theirs.root_pos, ours.motion[:, skeleton.channel_columns("position")[0]], atol=1e-9)
    angles = np.stack([ours.motion[:, c] for c in skeleton.channel_columns("rotation")], axis=1)  # (F, J, 3)
    np.testing.assert_allclose(theirs.joint_angles, np.radians(angles), atol=1e-12)
    assert theirs.frame_time == pytest.approx(1 / 30)


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("HIERARCHY\n", ""), r"no HIERARCHY section"),
    (lambda t: t[:t.index("MOTION")], r"no complete MOTION section"),
    (lambda t: t.replace("MOTION\n", ""), r"unexpected line 'Frames: 2'"),
    (lambda t: t.replace("-11 1e-3", "1e-3"), r"motion row 1 \(file line 25\) has 11 values; "
                                                               r"the header declares 12"),
    (lambda t: t.replace("Frames: 2", "Frames: 3"), r"'Frames: 3' but the file has 2 motion rows"),
    (lambda t: t.replace(" 5 6 7", " 5 abc 7", 1), r"motion row 0 \(file line 24\) has a non-numeric value 'abc'"),
    (lambda t: t.replace("-6", "nan"), r"motion row 1 \(file line 25\) has NaN or infinite"),
    (lambda t: t.replace("-6", "-inf"), r"motion row 1 \(file line 25\) has NaN or infinite"),
    (lambda t: t.replace("Yrotation Zrotation Xrotation", "Yrotation Wrotation Xrotation"),
     r"unknown channel names \['Wrotation'\]"),
    (lambda t: t.replace("CHANNELS 3 Xrotation", "CHANNELS 4 Xrotation"), r"expected 'CHANNELS <n> <n channel"),
    (lambda t: t.replace("OFFSET 0 10 0", "OFFSET 0 10"), r":8 OFFSET: expected 3 finite number"),
    (lambda t: t.replace("MOTION", "ROOT Other\n{\n}\nMOTION"), r":21: a second ROOT"),
    (lambda t: t.replace("\tJOINT Leg", "\tJOINT Foo\n\tJOINT Leg"), r":16: unexpected line 'JOINT Leg'"),
])
def test_bad_files_raise_naming_file_and_problem(tmp_path, engine, edit, message):
    path = _write_text(tmp_path, edit(HAND_WRITTEN), name="broken.bvh")
    with pytest.raises(ValueError, match=message) as caught:
        read_bvh(path)
    assert str(path) in str(caught.value)


def test_malformed_row_is_found_even_when_not_kept(tmp_path, engine):
    path = _write_text(tmp_path, HAND_WRITTEN.replace("-11 1e-3", "1e-3"))
    with pytest.raises(ValueError, match="motion row 1"):
        read_bvh(path, every=2, offset=0)


def test_offset_beat_and_bad_offsets(tmp_path):
    path = tmp_path / "rows.bvh"
    skeleton = BvhSkeleton(["Root"], [-1], np.zeros((1, 3)), [["Xrotation"]])
    write_bvh(path, skeleton, np.arange(20.0)[:, None], 0.01)
    header_lines = read_bvh(path).header_lines  # 9 lines -> BEAT keeps file lines 16, 24 = rows 7, 15
    assert header_lines == 9
    np.testing.assert_array_equal(read_bvh(path, every=8, offset="beat").motion[:, 0], [7, 15])
    for bad in (-1, "first", 1.5):
        with pytest.raises(ValueError, match=r"offset an int >= 0 or 'beat'"):
            read_bvh(path, every=8, offset=bad)
