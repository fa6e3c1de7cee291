"""Pose layouts: what a dataset's pose vector holds, so that systems, decoders and losses read it, not constants.

A ``PoseLayout`` names the joints whose rotations the vector holds, their rotation type, the frame rate, and the
vector's channel groups. HIP's cascade (body decoder -> hand decoder conditioned on the body, §III-D) splits the
vector into ``hands`` = the columns of the layout's hand groups and ``body`` = every other column, each in vector
order; ``merge`` is the exact inverse of ``split``.

Layouts (``pose_layout(name)``; docs/FORMATS.md):

- ``beat``: BEAT v1's 141-d vector, 47 joints' Euler triplets in degrees (each in its BVH channel order, Z X Y),
  15 fps. Groups ``body`` (27: spine, necks, shoulders, arms, forearms) and ``hands`` (114: both wrists and their
  fingers), exactly CaMN's slices ``[0:18] + [75:84]`` and ``[18:75] + [84:141]``. Face: the ARKit blendshapes.
- ``beat2``: BEAT2's SMPL-X pose at 30 fps: 55 joints in 6D rotation (``6 j .. 6 j + 5`` for joint j, 330) and the
  global translation in metres (330:333), 333 channels. Groups ``upper`` (13 joints, 78), ``hands`` (the 30 finger
  joints, 180), ``lower`` (9 joints, 54), ``jaw`` (6), ``eyes`` (12), ``translation`` (3); EMAGE's parts without
  its foot contacts. Face: FLAME's 100 expressions (the jaw is a joint of the pose).
  Fidelity note: the paper does not say how HIP's body/hand cascade maps onto SMPL-X. hipkit's cascade keeps the
  paper's meaning: the hand decoder produces the fingers (180), the body decoder everything else (upper, lower,
  jaw, eyes and translation, 153) and conditions the hands. Unlike BEAT v1, where ``hands`` includes the wrist
  joints, SMPL-X's wrists belong to ``upper`` (EMAGE's split).

``parents``: for each joint of the vector, the index (into ``joints``) of its nearest ancestor that the vector also
holds, -1 for none. BEAT v1's vector skips joints of its BVH hierarchy (Hips, Spine1-3): its full hierarchy is in
the BVH template (``hipkit.data.skeleton``), which forward kinematics reads.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import torch

from hipkit.data import skeleton, smplx_layout
from hipkit.data.beat2 import MOCAP_FPS

Rotation = Literal["euler", "rot6d"]


@dataclass(frozen=True, eq=False)
class PoseLayout:
    """A pose vector's layout: ``joints`` (J names), ``parents`` (J,), ``groups`` name -> column indices (disjoint,
    covering ``0 .. dim - 1``), ``hand_groups`` (the cascade's hands), ``rotation``, ``fps``, ``face``."""

    name: str
    rotation: Rotation
    fps: float
    joints: tuple[str, ...]
    parents: tuple[int, ...]
    groups: dict[str, np.ndarray]
    hand_groups: tuple[str, ...]
    face: str
    rotation_dim: int = field(init=False)  # channels per joint: 3 (Euler) or 6 (rot6d)

    def __post_init__(self) -> None:
        object.__setattr__(self, "rotation_dim", {"euler": 3, "rot6d": 6}[self.rotation])
        columns = np.sort(np.concatenate(list(self.groups.values())))
        if not np.array_equal(columns, np.arange(len(columns))):
            raise ValueError(f"layout {self.name!r}: groups must cover the columns 0..{len(columns) - 1} once each")
        if len(self.parents) != len(self.joints) or any(not -1 <= p < i for i, p in enumerate(self.parents)):
            raise ValueError(f"layout {self.name!r}: parents must list one earlier joint (or -1) per joint")
        if unknown := set(self.hand_groups) - set(self.groups):
            raise ValueError(f"layout {self.name!r}: hand groups {sorted(unknown)} are not groups")
        hands = np.sort(np.concatenate([self.groups[g] for g in self.hand_groups]))
        body = np.setdiff1d(np.arange(len(columns)), hands)
        order = np.concatenate([body, hands])
        object.__setattr__(self, "_split", (torch.from_numpy(body), torch.from_numpy(hands)))
        object.__setattr__(self, "_merge", torch.from_numpy(np.argsort(order)))

    @property
    def dim(self) -> int:
        """Channels of the pose vector."""
        return len(self._merge)

    @property
    def body_dim(self) -> int:
        """Channels the cascade's body decoder produces."""
        return len(self._split[0])

    @property
    def hands_dim(self) -> int:
        """Channels the cascade's hand decoder produces."""
        return len(self._split[1])

    @property
    def position_dim(self) -> int:
        """Channels of the flattened joint positions (J * 3) that a velocity PD reads."""
        return 3 * len(self.joints)

    @property
    def rotation_columns(self) -> np.ndarray:
        """(J * rotation_dim,) columns of the joints' rotations, joint by joint (the vector's first columns)."""
        return np.arange(len(self.joints) * self.rotation_dim)

    def split(self, pose: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(..., dim) -> body (..., body_dim), hands (..., hands_dim), each in vector order."""
        self._check(pose, self.dim, "pose")
        body, hands = self._split
        return pose[..., body.to(pose.device)], pose[..., hands.to(pose.device)]

    def merge(self, body: torch.Tensor, hands: torch.Tensor) -> torch.Tensor:
        """Inverse of ``split``: body (..., body_dim), hands (..., hands_dim) -> (..., dim)."""
        self._check(body, self.body_dim, "body")
        self._check(hands, self.hands_dim, "hands")
        return torch.cat([body, hands], dim=-1)[..., self._merge.to(body.device)]

    def _check(self, x: torch.Tensor, width: int, what: str) -> None:
        if x.shape[-1] != width:
            raise ValueError(f"layout {self.name!r}: {what} must be (..., {width}), got {tuple(x.shape)}")


def _nearest_held_ancestors(names: list[str], all_names: list[str], all_parents: list[int]) -> tuple[int, ...]:
    """For each of ``names``, the index in ``names`` of its nearest ancestor in ``names`` (-1 for none)."""
    held = {name: i for i, name in enumerate(names)}
    parents = []
    for name in names:
        parent = all_parents[all_names.index(name)]
        while parent != -1 and all_names[parent] not in held:
            parent = all_parents[parent]
        parents.append(-1 if parent == -1 else held[all_names[parent]])
    return tuple(parents)


_BEAT_BODY = np.r_[0:18, 75:84]
BEAT = PoseLayout(
    name="beat", rotation="euler", fps=15.0, joints=tuple(skeleton.BEAT141_JOINTS),
    parents=_nearest_held_ancestors(skeleton.BEAT141_JOINTS, skeleton.JOINTS, skeleton.PARENTS),
    groups={"body": _BEAT_BODY, "hands": np.setdiff1d(np.arange(skeleton.POSE_DIM), _BEAT_BODY)},
    hand_groups=("hands",), face="ARKit blendshape weights",
)

_ROT6D = smplx_layout.rot6d_columns
BEAT2 = PoseLayout(
    name="beat2", rotation="rot6d", fps=float(MOCAP_FPS), joints=tuple(smplx_layout.SMPLX_JOINTS),
    parents=tuple(smplx_layout.SMPLX_PARENTS),
    groups={"upper": _ROT6D(smplx_layout.PART_JOINTS["upper"]), "hands": _ROT6D(smplx_layout.PART_JOINTS["hands"]),
            "lower": _ROT6D(smplx_layout.PART_JOINTS["lower"]), "jaw": _ROT6D(smplx_layout.PART_JOINTS["face"]),
            "eyes": _ROT6D(np.array([23, 24])),
            "translation": np.arange(smplx_layout.ROT6D_DIM, smplx_layout.ROT6D_DIM + 3)},
    hand_groups=("hands",), face="FLAME expression coefficients (100)",
)

LAYOUTS: dict[str, PoseLayout] = {layout.name: layout for layout in (BEAT, BEAT2)}


def check_same_layout(parts: dict, expected: PoseLayout, owner: str) -> None:
    """Refuse, by name, the first of ``parts`` ({name: component or None}) whose ``layout`` is not ``expected``;
    ``owner`` says whose layout that is (e.g. "body.layout='beat2'")."""
    for name, part in parts.items():
        if part is not None and part.layout is not expected:
            raise ValueError(f"{name}.layout={part.layout.name!r} must equal {owner}")


def pose_layout(name: str) -> PoseLayout:
    """The layout registered as ``name`` (``beat`` or ``beat2``); an unknown name lists the known ones."""
    if name not in LAYOUTS:
        raise ValueError(f"unknown pose layout {name!r}; known layouts: {', '.join(sorted(LAYOUTS))}")
    return LAYOUTS[name]
