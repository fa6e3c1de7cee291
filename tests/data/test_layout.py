import numpy as np
import pytest
import torch

from hipkit.data import skeleton
from hipkit.data.layout import BEAT, BEAT2, PoseLayout, pose_layout
from hipkit.data.smplx_layout import SMPLX_JOINTS


def test_beat_layout_is_camns_body_and_hands_split():
    pose = torch.randn(2, 3, 141)
    body, hands = BEAT.split(pose)
    # CaMN's slices of the 141 vector, written out
    assert torch.equal(body, torch.cat([pose[..., 0:18], pose[..., 75:84]], dim=-1))
    assert torch.equal(hands, torch.cat([pose[..., 18:75], pose[..., 84:141]], dim=-1))
    merged = BEAT.merge(body, hands)
    assert torch.equal(merged, torch.cat([body[..., :18], hands[..., :57], body[..., 18:], hands[..., 57:]], -1))
    assert torch.equal(merged, pose)
    assert (BEAT.dim, BEAT.body_dim, BEAT.hands_dim, BEAT.position_dim) == (141, 27, 114, 141)
    body_joints = {BEAT.joints[c // 3] for c in BEAT.groups["body"]}
    assert body_joints == {"Spine", "Neck", "Neck1", "RightShoulder", "RightArm", "RightForeArm", "LeftShoulder",
                           "LeftArm", "LeftForeArm"}


def test_beat_parents_skip_the_joints_the_vector_drops():
    parent = {name: BEAT.joints[p] if p >= 0 else None for name, p in zip(BEAT.joints, BEAT.parents)}
    assert parent["Spine"] is None  # Hips is not in the vector
    assert parent["Neck"] == "Spine" and parent["RightShoulder"] == "Spine"  # Spine1-3 are not either
    assert parent["RightHand"] == "RightForeArm" and parent["LeftHandIndex2"] == "LeftHandIndex1"
    assert parent["RightHandIndex"] == "RightHand"
    assert BEAT.joints == tuple(skeleton.BEAT141_JOINTS)


def test_beat2_layout_groups_and_cascade():
    assert (BEAT2.dim, BEAT2.body_dim, BEAT2.hands_dim, BEAT2.position_dim) == (333, 153, 180, 165)
    assert BEAT2.rotation == "rot6d" and BEAT2.fps == 30.0
    assert {SMPLX_JOINTS[c // 6] for c in BEAT2.groups["hands"]} == set(SMPLX_JOINTS[25:])
    assert list(BEAT2.groups["translation"]) == [330, 331, 332]
    assert {SMPLX_JOINTS[c // 6] for c in BEAT2.groups["jaw"]} == {"jaw"}
    pose = torch.randn(4, 333)
    body, hands = BEAT2.split(pose)
    assert torch.equal(hands, pose[:, 150:330]) and torch.equal(body[:, -3:], pose[:, 330:])
    assert torch.equal(body[:, :150], pose[:, :150])
    assert torch.equal(BEAT2.merge(body, hands), pose)


def test_beat2_parents_are_smplx_tree_by_name():
    parent = {name: SMPLX_JOINTS[p] if p >= 0 else None for name, p in zip(BEAT2.joints, BEAT2.parents)}
    assert parent["pelvis"] is None and parent["left_knee"] == "left_hip" and parent["head"] == "neck"
    assert parent["left_shoulder"] == "left_collar" and parent["right_wrist"] == "right_elbow"
    assert parent["jaw"] == parent["left_eye"] == "head"
    for side in ("left", "right"):
        for finger in ("index", "middle", "pinky", "ring", "thumb"):
            assert parent[f"{side}_{finger}1"] == f"{side}_wrist"
            assert parent[f"{side}_{finger}3"] == f"{side}_{finger}2"


def test_wrong_widths_and_names_are_reported():
    with pytest.raises(ValueError, match=r"layout 'beat': pose must be \(\.\.\., 141\), got \(2, 140\)"):
        BEAT.split(torch.zeros(2, 140))
    with pytest.raises(ValueError, match=r"hands must be \(\.\.\., 180\)"):
        BEAT2.merge(torch.zeros(1, 153), torch.zeros(1, 114))
    with pytest.raises(ValueError, match="unknown pose layout 'smpl'; known layouts: beat, beat2"):
        pose_layout("smpl")
    assert pose_layout("beat2") is BEAT2
    with pytest.raises(ValueError, match="groups must cover the columns 0..3 once each"):
        PoseLayout("bad", "euler", 15.0, ("a",), (-1,), {"x": np.array([0, 1]), "y": np.array([1, 2])}, ("y",), "")
