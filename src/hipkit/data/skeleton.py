"""BEAT v1 skeleton: the 75-joint / 228-channel BVH hierarchy and the 141-d training vector.

Facts from ``docs/FORMATS.md`` sections 2-3:

- ``JOINTS``: the 75 BVH joint names in file (depth-first) order; ``Hips`` has 6 channels (3 position +
  3 rotation), every other joint 3 rotation channels, so a motion row has 6 + 74 * 3 = 228 values.
- ``PARENTS``: index of each joint's parent in ``JOINTS`` (-1 for the root).
- ``BEAT141_JOINTS``: the 47 joints whose Euler triplets form the 141-d vector, in BEAT's order.
- ``BEAT141_CHANNELS``: for each of the 141 values, its column in the 228-channel row.
"""
from __future__ import annotations

import numpy as np


def _finger_chain(side: str) -> list[str]:
    hand = f"{side}Hand"
    return (
        [f"{hand}Middle{i}" for i in range(1, 5)]
        + [f"{hand}Ring"] + [f"{hand}Ring{i}" for i in range(1, 5)]
        + [f"{hand}Pinky"] + [f"{hand}Pinky{i}" for i in range(1, 5)]
        + [f"{hand}Index"] + [f"{hand}Index{i}" for i in range(1, 5)]
        + [f"{hand}Thumb{i}" for i in range(1, 5)]
    )


def _arm(side: str) -> list[str]:
    return [f"{side}Shoulder", f"{side}Arm", f"{side}ForeArm", f"{side}Hand"] + _finger_chain(side)


def _leg(side: str) -> list[str]:
    return [f"{side}UpLeg", f"{side}Leg", f"{side}Foot", f"{side}ForeFoot", f"{side}ToeBase", f"{side}ToeBaseEnd"]


TORSO = ["Hips", "Spine", "Spine1", "Spine2", "Spine3", "Neck", "Neck1", "Head", "HeadEnd"]
JOINTS: list[str] = TORSO + _arm("Right") + _arm("Left") + _leg("Right") + _leg("Left")
JOINT_INDEX = {name: i for i, name in enumerate(JOINTS)}
NUM_JOINTS = len(JOINTS)  # 75
NUM_CHANNELS = 6 + 3 * (NUM_JOINTS - 1)  # 228


def _parent_name(name: str) -> str | None:
    """Parent of a joint in the BEAT hierarchy (fingers hang off the wrist, chains link consecutive indices)."""
    if name == "Hips":
        return None
    if name in ("Spine", "RightUpLeg", "LeftUpLeg"):
        return "Hips"
    if name.endswith("Shoulder"):
        return "Spine3"
    for side in ("Right", "Left"):
        hand = f"{side}Hand"
        if name.startswith(hand) and name != hand:
            digit = name[len(hand):].rstrip("01234")
            number = name[len(hand) + len(digit):]
            first = "1" if digit in ("Middle", "Thumb") else ""
            return hand if number == first else f"{hand}{digit}{'' if number == '1' else int(number) - 1}"
    return JOINTS[JOINT_INDEX[name] - 1]


PARENTS: list[int] = [-1 if (p := _parent_name(n)) is None else JOINT_INDEX[p] for n in JOINTS]

# First column of each joint's 3 rotation channels in a 228-channel row (Hips' rotation follows its position).
ROTATION_COLUMN = np.array([3] + [6 + 3 * (i - 1) for i in range(1, NUM_JOINTS)])


def _beat141_side(side: str) -> list[str]:
    hand = f"{side}Hand"
    fingers = (
        [f"{hand}Middle{i}" for i in (1, 2, 3)]
        + [f"{hand}Ring"] + [f"{hand}Ring{i}" for i in (1, 2, 3)]
        + [f"{hand}Pinky"] + [f"{hand}Pinky{i}" for i in (1, 2, 3)]
        + [f"{hand}Index"] + [f"{hand}Index{i}" for i in (1, 2, 3)]
        + [f"{hand}Thumb{i}" for i in (1, 2, 3)]
    )
    return [f"{side}Shoulder", f"{side}Arm", f"{side}ForeArm", hand] + fingers


BEAT141_JOINTS: list[str] = ["Spine", "Neck", "Neck1"] + _beat141_side("Right") + _beat141_side("Left")
BEAT141_JOINT_INDEX = np.array([JOINT_INDEX[n] for n in BEAT141_JOINTS])  # (47,) indices into JOINTS
BEAT141_CHANNELS = (ROTATION_COLUMN[BEAT141_JOINT_INDEX][:, None] + np.arange(3)).reshape(-1)  # (141,)

POSE_DIM = 141  # the 47 joints' Euler triplets; its body/hands groups: hipkit.data.layout.BEAT
