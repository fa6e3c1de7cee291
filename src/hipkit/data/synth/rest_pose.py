"""A plausible adult BEAT skeleton: OFFSETs (cm) of the 75 joints of ``hipkit.data.skeleton.JOINTS``, T-pose.

``beat_skeleton(scale)`` -> ``BvhSkeleton`` with BEAT's joint names and parents, channels
``Xposition Yposition Zposition Zrotation Xrotation Yrotation`` for Hips and ``Zrotation Xrotation Yrotation``
for every other joint (228 channels), and an End Site under each of the 13 leaf joints (HeadEnd, the ten "4"
fingertips, both ToeBaseEnd), which makes the header exactly BEAT's 431 lines.

Frame: Y up, the character faces +Z, its right side is -X; arms horizontal along -X / +X with palms down, thumbs
forward. Sizes are those of a ~175 cm adult (hip height 97 cm, upper arm 28, forearm 26 cm) times ``scale``.
The Hips OFFSET is (0, 0, 0) and the root translation channels start at (0, 0, 0) as in BEAT v0.2.1, so the
hips sit at the origin and the feet at y = -97 cm whether a reader adds the channels to the OFFSET or not.
"""
from __future__ import annotations

import numpy as np

from hipkit.data.bvh import BvhSkeleton
from hipkit.data.skeleton import JOINTS, PARENTS

HIPS_CHANNELS = ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]
JOINT_CHANNELS = ["Zrotation", "Xrotation", "Yrotation"]

_TORSO = {"Hips": (0, 0, 0), "Spine": (0, 8, -1), "Spine1": (0, 10, 0), "Spine2": (0, 10, 0.5),
          "Spine3": (0, 10, 0.5), "Neck": (0, 14, -1), "Neck1": (0, 5, 1), "Head": (0, 5, 1), "HeadEnd": (0, 18, 0)}
# Right side (x < 0); the left side mirrors x.
_RIGHT_ARM = {"Shoulder": (-3, 10, 1), "Arm": (-15, 0, 0), "ForeArm": (-28, 0, 0), "Hand": (-26, 0, 0),
              "HandMiddle1": (-9.5, 0.2, 0.8), "HandMiddle2": (-4.5, 0, 0), "HandMiddle3": (-3, 0, 0),
              "HandMiddle4": (-2.3, 0, 0),
              "HandRing": (-3, 0, -0.5), "HandRing1": (-6, 0.1, -0.4), "HandRing2": (-4.2, 0, 0),
              "HandRing3": (-2.8, 0, 0), "HandRing4": (-2.1, 0, 0),
              "HandPinky": (-3, -0.2, -1.5), "HandPinky1": (-5.5, 0, -1.1), "HandPinky2": (-3.3, 0, 0),
              "HandPinky3": (-2.2, 0, 0), "HandPinky4": (-1.9, 0, 0),
              "HandIndex": (-3, 0, 1.2), "HandIndex1": (-6.3, 0.2, 1.3), "HandIndex2": (-4, 0, 0),
              "HandIndex3": (-2.6, 0, 0), "HandIndex4": (-2, 0, 0),
              "HandThumb1": (-2.5, -1, 2.5), "HandThumb2": (-3, -0.5, 2.2), "HandThumb3": (-2.8, -0.3, 1.5),
              "HandThumb4": (-2.2, -0.2, 1)}
_RIGHT_LEG = {"UpLeg": (-9.5, -3, 0), "Leg": (0, -44, 0), "Foot": (0, -42, 0), "ForeFoot": (0, -6, 9),
              "ToeBase": (0, -2, 6), "ToeBaseEnd": (0, 0, 5)}


def _offset(name: str) -> np.ndarray:
    if name in _TORSO:
        return np.array(_TORSO[name], dtype=np.float64)
    side = "Right" if name.startswith("Right") else "Left"
    part = name[len(side):]
    offset = np.array(_RIGHT_ARM.get(part, _RIGHT_LEG.get(part)), dtype=np.float64)
    return offset if side == "Right" else offset * (-1, 1, 1)


def beat_skeleton(scale: float = 1.0) -> BvhSkeleton:
    """The 75-joint BEAT hierarchy with offsets in cm times ``scale``."""
    offsets = np.stack([_offset(name) for name in JOINTS]) * scale
    leaves = sorted(set(range(len(JOINTS))) - set(PARENTS))
    end_sites = {}
    for leaf in leaves:
        length = np.linalg.norm(offsets[leaf])
        end_sites[leaf] = offsets[leaf] / length * min(length / 2.0, 3.0 * scale)
    channels = [list(HIPS_CHANNELS)] + [list(JOINT_CHANNELS) for _ in JOINTS[1:]]
    return BvhSkeleton(list(JOINTS), list(PARENTS), offsets, channels, end_sites)
