import math

import numpy as np
import pytest
import soundfile as sf
import torch

from hipkit.data.beat2 import Beat2Dataset, emotion_of, read_beat2_npz, read_split_csv, speaker_of, to_rot6d
from hipkit.data.smplx_layout import PART_JOINTS, PART_ROT6D, SMPLX_JOINTS, rot6d_columns

SR = 16000


def _motion(frames, seed=0):
    rng = np.random.default_rng(seed)
    return {
        "betas": rng.standard_normal(300).astype(np.float32),
        "poses": (0.3 * rng.standard_normal((frames, 165))).astype(np.float32),
        "expressions": rng.standard_normal((frames, 100)).astype(np.float32),
        "trans": rng.standard_normal((frames, 3)).astype(np.float32),
        "model": np.array("smplx2020"), "gender": np.array("neutral"), "mocap_frame_rate": np.array(30),
    }


def _write_npz(path, **fields):
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **fields)
    return path


def test_read_npz_in_the_real_layout(tmp_path):
    fields = _motion(12)
    motion = read_beat2_npz(_write_npz(tmp_path / "2_scott_0_1_1.npz", **fields))
    for name in ("betas", "poses", "expressions", "trans"):
        np.testing.assert_array_equal(getattr(motion, name), fields[name])
        assert getattr(motion, name).dtype == np.float32
    assert motion.mocap_frame_rate == 30.0


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda f: f.pop("expressions"), r"missing field\(s\) \['expressions'\]"),
        (lambda f: f.update(poses=np.zeros((12, 164))), r"field 'poses' has shape \(12, 164\), expected \('T', 165\)"),
        (lambda f: f.update(trans=np.zeros((11, 3))), r"field 'trans' has shape \(11, 3\), expected \('T', 3\)"),
        (lambda f: f.update(betas=np.zeros(10)), r"field 'betas' has shape \(10,\), expected \(300,\)"),
        (lambda f: f["trans"].__setitem__((3, 1), np.nan), "field 'trans' must hold finite numbers"),
        (lambda f: f.update(mocap_frame_rate=np.array(0)), "field 'mocap_frame_rate' must be one positive number"),
    ],
)
def test_bad_npz_errors_name_file_and_field(tmp_path, change, message):
    fields = _motion(12)
    change(fields)
    path = _write_npz(tmp_path / "bad.npz", **fields)
    with pytest.raises(ValueError, match=f"bad.npz: {message}"):
        read_beat2_npz(path)


def test_not_an_npz(tmp_path):
    (tmp_path / "text.npz").write_text("hello")
    with pytest.raises(ValueError, match="text.npz: cannot read as npz"):
        read_beat2_npz(tmp_path / "text.npz")
    np.save(tmp_path / "array.npy", np.zeros(3))
    with pytest.raises(ValueError, match="array.npy: a single .npy array"):
        read_beat2_npz(tmp_path / "array.npy")


def test_to_rot6d_identity_and_quarter_turn_of_one_joint():
    poses = np.zeros((2, 165), np.float32)
    poses[1, 3:6] = [0, 0, math.pi / 2]  # joint 1 (left_hip), quarter turn about z
    out = to_rot6d(poses)
    assert out.shape == (2, 330) and out.dtype == np.float32
    np.testing.assert_allclose(out[0], np.tile([1, 0, 0, 0, 1, 0], 55), atol=1e-7)
    np.testing.assert_allclose(out[1, 6:12], [0, -1, 0, 1, 0, 0], atol=1e-6)
    np.testing.assert_allclose(out[1, 12:], np.tile([1, 0, 0, 0, 1, 0], 53), atol=1e-7)
    with pytest.raises(ValueError, match=r"\(T, 165\)"):
        to_rot6d(np.zeros((2, 55, 3)))


def test_part_masks_match_emage():
    assert {k: len(v) for k, v in PART_JOINTS.items()} == {"upper": 13, "hands": 30, "lower": 9, "face": 1}
    assert {k: len(v) for k, v in PART_ROT6D.items()} == {"upper": 78, "hands": 180, "lower": 54, "face": 6}
    assert [SMPLX_JOINTS[j] for j in PART_JOINTS["upper"][:4]] == ["spine1", "spine2", "spine3", "neck"]
    assert SMPLX_JOINTS[PART_JOINTS["face"][0]] == "jaw" and SMPLX_JOINTS[25] == "left_index1"
    assert SMPLX_JOINTS[54] == "right_thumb3" and len(SMPLX_JOINTS) == 55
    used = np.concatenate(list(PART_JOINTS.values()))
    assert len(set(used)) == len(used) == 53 and set(range(55)) - set(used) == {23, 24}  # eyes excluded
    np.testing.assert_array_equal(rot6d_columns([3, 0]), [18, 19, 20, 21, 22, 23, 0, 1, 2, 3, 4, 5])


def test_split_csv(tmp_path):
    (tmp_path / "s.csv").write_text("id,type\n2_scott_0_1_1,test\n2_scott_0_9_9,val\n")
    assert read_split_csv(tmp_path / "s.csv") == {"2_scott_0_1_1": "test", "2_scott_0_9_9": "val"}
    (tmp_path / "bad.csv").write_text("id,type\n2_scott_0_1_1,tset\n")
    with pytest.raises(ValueError, match=r"bad.csv:2: need an id and a type"):
        read_split_csv(tmp_path / "bad.csv")
    (tmp_path / "head.csv").write_text("name,split\na,train\n")
    with pytest.raises(ValueError, match="head.csv: header must have columns 'id,type'"):
        read_split_csv(tmp_path / "head.csv")
    (tmp_path / "dup.csv").write_text("id,type\na,train\na,val\n")
    with pytest.raises(ValueError, match="dup.csv:3: id 'a' listed twice"):
        read_split_csv(tmp_path / "dup.csv")
    assert speaker_of("22_luqi_0_9_9") == 22


def _audio(samples):
    return (np.arange(samples) % 997 / 997).astype(np.float32)


@pytest.fixture()
def root(tmp_path):
    rows = {"2_scott_0_20_20": "train", "4_lawrence_0_20_20": "train", "22_luqi_0_9_9": "train",
            "2_scott_0_1_1": "test"}
    (tmp_path / "train_test_split.csv").write_text("id,type\n" + "".join(f"{i},{t}\n" for i, t in rows.items()))
    for seed, file_id in enumerate(["2_scott_0_20_20", "4_lawrence_0_20_20", "2_scott_0_1_1"]):
        _write_npz(tmp_path / "smplxflame_30" / f"{file_id}.npz", **_motion(100, seed))
        (tmp_path / "wave16k").mkdir(exist_ok=True)
        samples = 100 * SR // 30 if seed != 1 else 80 * SR // 30  # lawrence's audio covers only 80 frames
        sf.write(tmp_path / "wave16k" / f"{file_id}.wav", _audio(samples), SR, subtype="FLOAT")
    return tmp_path


def test_dataset_windows_match_the_files_and_skip_missing(root):
    with pytest.warns(UserWarning, match="22_luqi_0_9_9 is in train_test_split.csv"):
        data = Beat2Dataset(root, split="train")
    assert [t.file_id for t in data.takes] == ["2_scott_0_20_20", "4_lawrence_0_20_20"]
    assert len(data) == 2 + 1  # (100 - 64) // 20 + 1 = 2; lawrence is cut to its 80 audio frames -> 1
    item = data[1]  # scott, window starting at frame 20
    poses = _motion(100, 0)["poses"]
    assert item["pose"].shape == (64, 330) and item["expressions"].shape == (64, 100) and item["trans"].shape == (64, 3)
    torch.testing.assert_close(item["pose"], torch.from_numpy(to_rot6d(poses[20:84])))
    torch.testing.assert_close(item["trans"], torch.from_numpy(_motion(100, 0)["trans"][20:84]))
    first = 20 * SR // 30
    torch.testing.assert_close(item["audio"], torch.from_numpy(_audio(100 * SR // 30)[first:first + 64 * SR // 30]))
    assert item["audio"].shape == (34133,) and item["speaker"].item() == 1
    assert data[2]["speaker"].item() == 3


def test_dataset_speaker_filter_and_15_fps(root):
    data = Beat2Dataset(root, split="test", speakers=[2], length=32, stride=10, fps=15)
    assert len(data) == (50 - 32) // 10 + 1
    item = data[1]
    torch.testing.assert_close(item["pose"], torch.from_numpy(to_rot6d(_motion(100, 2)["poses"][::2][10:42])))
    assert item["audio"].shape == (32 * SR // 15,)
    assert len(Beat2Dataset(root, split="train", speakers=[4])) == 1  # 22_luqi filtered out: no warning
    with pytest.raises(ValueError, match="fps must divide 30"):
        Beat2Dataset(root, fps=7)


def test_dataset_rejects_wrong_rates(root):
    _write_npz(root / "smplxflame_30" / "2_scott_0_1_1.npz", **{**_motion(100), "mocap_frame_rate": np.array(120)})
    with pytest.raises(ValueError, match="2_scott_0_1_1.npz: mocap_frame_rate is 120.0, expected 30"):
        Beat2Dataset(root, split="test")
    _write_npz(root / "smplxflame_30" / "2_scott_0_1_1.npz", **_motion(100))
    sf.write(root / "wave16k" / "2_scott_0_1_1.wav", _audio(8000), 8000)
    with pytest.raises(ValueError, match="2_scott_0_1_1.wav: sample rate 8000"):
        Beat2Dataset(root, split="test")


def test_emotion_from_the_take_name():
    takes = {"2_scott_0_1_1": 0, "2_scott_0_64_64": 0, "2_scott_0_65_65": 1, "2_scott_0_80_80": 2,
             "2_scott_0_81_81": 3, "2_scott_0_94_94": 4, "2_scott_0_95_95": 5, "2_scott_0_110_110": 6,
             "2_scott_0_118_118": 7, "2_scott_1_70_70": 0}  # a conversation (type 1) is neutral
    assert {take: emotion_of(take) for take in takes} == takes
    with pytest.raises(ValueError, match="BEAT2 id 'scott' is not"):
        emotion_of("scott")
