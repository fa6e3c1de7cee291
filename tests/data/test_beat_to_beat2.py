import json

import numpy as np
import pytest
import torch
from beat_fixture_files import FrameEnergy, write_corpus

from hipkit.data.annotations import read_face_json
from hipkit.data.beat import BeatName
from hipkit.data.beat2 import read_beat2_npz, read_split_csv
from hipkit.data.beat2_datamodule import Beat2DataModule
from hipkit.data.beat_to_beat2 import JOINT_MAP, SOURCE_FILE, beat_to_beat2
from hipkit.data.bvh import read_bvh
from hipkit.data.kinematics import local_rotations
from hipkit.data.rotations import axis_angle_to_matrix
from hipkit.data.smplx_layout import SMPLX_JOINTS

STEMS = ["2_scott_0_1_1", "2_scott_0_20_20", "2_scott_0_30_30", "2_scott_0_111_111"]  # test, train, train, test


@pytest.fixture()
def converted(tmp_path):
    beat = write_corpus(tmp_path / "beat", STEMS, seconds=4.0)
    return beat, beat_to_beat2(beat, tmp_path / "beat2", [2])


def smplx_rotations(npz):
    motion = read_beat2_npz(npz)
    return axis_angle_to_matrix(torch.from_numpy(motion.poses).double().reshape(len(motion.poses), 55, 3)).numpy()


def test_rotations_carry_over_joint_by_joint(converted):
    beat, out = converted
    bvh = read_bvh(beat / "2" / "2_scott_0_1_1.bvh", every=4, offset="beat")
    beat_rotations = local_rotations(bvh)  # (F, 75, 3, 3) at 30 fps
    index = {name: i for i, name in enumerate(bvh.skeleton.names)}
    ours = smplx_rotations(out / "smplxflame_30" / "2_scott_0_1_1.npz")
    assert len(ours) == len(beat_rotations) == 120  # 4 s of 120 fps rows from BEAT's line phase, every 4th
    j = SMPLX_JOINTS.index
    np.testing.assert_allclose(ours[:, j("right_elbow")], beat_rotations[:, index["RightForeArm"]], atol=2e-6)
    np.testing.assert_allclose(ours[:, j("spine3")], beat_rotations[:, index["Spine2"]] @ beat_rotations[:, index["Spine3"]],
                               atol=2e-6)
    np.testing.assert_allclose(ours[:, j("left_index1")],
                               beat_rotations[:, index["LeftHandIndex"]] @ beat_rotations[:, index["LeftHandIndex1"]],
                               atol=2e-6)
    np.testing.assert_allclose(ours[:, j("jaw")], np.broadcast_to(np.eye(3), (120, 3, 3)), atol=1e-7)
    assert set(JOINT_MAP) == set(SMPLX_JOINTS) - {"jaw", "left_eye", "right_eye"}


def test_face_audio_annotations_and_split(converted):
    beat, out = converted
    motion = read_beat2_npz(out / "smplxflame_30" / "2_scott_0_20_20.npz")
    face = read_face_json(beat / "2" / "2_scott_0_20_20.json")
    np.testing.assert_array_equal(motion.expressions[:, :52], face.weights[::2][:120])
    assert np.all(motion.expressions[:, 52:] == 0) and motion.mocap_frame_rate == 30 and np.all(motion.betas == 0)
    assert (out / "textgrid" / "2_scott_0_20_20.TextGrid").read_bytes() == (beat / "2" / "2_scott_0_20_20.TextGrid").read_bytes()
    assert (out / "sem" / "2_scott_0_20_20.txt").read_bytes() == (beat / "2" / "2_scott_0_20_20.txt").read_bytes()
    assert read_split_csv(out / "train_test_split.csv") == {s: BeatName.parse(s).split for s in STEMS}


def test_conversion_resumes_and_the_datamodule_serves_it(converted, tmp_path):
    beat, out = converted
    npz = out / "smplxflame_30" / "2_scott_0_1_1.npz"
    before = npz.stat().st_mtime_ns
    (out / "smplxflame_30" / "2_scott_0_20_20.npz").unlink()  # as if interrupted before its npz
    beat_to_beat2(beat, out, [2])
    assert npz.stat().st_mtime_ns == before and (out / "smplxflame_30" / "2_scott_0_20_20.npz").is_file()
    marker = out / SOURCE_FILE
    marker.write_text(marker.read_text().replace(str(beat.resolve()), "/elsewhere"))  # made from another source
    beat_to_beat2(beat, out, [2])
    assert npz.stat().st_mtime_ns != before and json.loads(marker.read_text())["source"] == str(beat.resolve())
    dm = Beat2DataModule(out, synthesize_if_missing=False, audio_encoder=FrameEnergy(fps=30),
                         cache_dir=tmp_path / "cache", pose_length=32, stride=16)
    dm.prepare_data()
    dm.setup("fit")
    batch = next(iter(dm.train_dataloader()))
    assert batch["pose"].shape[1:] == (32, 333) and batch["positions"].shape[1:] == (32, 55, 3)
    assert batch["face"].shape[1:] == (32, 100)
