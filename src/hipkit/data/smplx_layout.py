"""SMPL-X joint layout of BEAT2 poses and EMAGE's part masks (docs/FORMATS.md 6.2, 6.4).

``poses`` (T, 165) holds axis-angle for the 55 joints of ``SMPLX_JOINTS``; rot6d (T, 330) holds 6 values per joint
in the same order, so joint j occupies columns ``6 j .. 6 j + 5`` (``rot6d_columns``).

Parts (EMAGE VQ-VAEs): ``upper`` 13 joints (78 rot6d), ``hands`` 30 finger joints (180), ``lower`` 9 joints (54;
EMAGE appends 3 translation + 4 foot-contact values, 61 in all, taken from ``trans`` / contacts, not from rot6d),
``face`` the jaw (6; EMAGE appends the 100 expressions, 106 in all). The eyes (23, 24) belong to no part.
``SMPLX_PARENTS``: SMPL-X's kinematic tree. How HIP's body/hand cascade maps onto these parts:
``hipkit.data.layout`` (layout ``beat2``).
"""
from __future__ import annotations

import numpy as np

_FINGERS = [f"{finger}{i}" for finger in ("index", "middle", "pinky", "ring", "thumb") for i in (1, 2, 3)]
SMPLX_JOINTS: list[str] = [
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2", "left_ankle", "right_ankle",
    "spine3", "left_foot", "right_foot", "neck", "left_collar", "right_collar", "head", "left_shoulder",
    "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "jaw", "left_eye", "right_eye",
    *[f"left_{f}" for f in _FINGERS], *[f"right_{f}" for f in _FINGERS],
]
NUM_SMPLX_JOINTS = len(SMPLX_JOINTS)  # 55
# SMPL-X's kinematic tree (the model files' ``kintree_table[0]``): the 22 SMPL body joints, jaw and eyes under the
# head, each finger a chain of three from its wrist.
_FINGER_PARENTS = [parent for wrist, start in ((20, 25), (21, 40)) for first in range(start, start + 15, 3)
                   for parent in (wrist, first, first + 1)]
SMPLX_PARENTS: list[int] = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 15, 15, 15,
                            *_FINGER_PARENTS]
POSE_DIM, ROT6D_DIM = 3 * NUM_SMPLX_JOINTS, 6 * NUM_SMPLX_JOINTS  # 165, 330

PART_JOINTS: dict[str, np.ndarray] = {
    "upper": np.array([3, 6, 9, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21]),
    "hands": np.arange(25, 55),
    "lower": np.array([0, 1, 2, 4, 5, 7, 8, 10, 11]),
    "face": np.array([22]),
}


def rot6d_columns(joints: np.ndarray) -> np.ndarray:
    """Joint indices (J,) -> their (6 J,) columns in the 330-d rot6d vector, joint by joint."""
    joints = np.asarray(joints, dtype=np.int64)
    return (6 * joints[:, None] + np.arange(6)).reshape(-1)


PART_ROT6D: dict[str, np.ndarray] = {part: rot6d_columns(joints) for part, joints in PART_JOINTS.items()}
