"""Forward kinematics of SMPL-X's 55 joints: BEAT2 poses -> joint positions (metres).

``SmplxSkeleton.positions(rotations, translation)``: local rotation matrices (..., 55, 3, 3) and the global
translation (..., 3) -> joint positions (..., 55, 3). With rest joints J (55, 3) and SMPL-X's kinematic tree:
``G_0 = R_0, p_0 = t + J_0``; ``G_j = G_parent R_j, p_j = p_parent + G_parent (J_j - J_parent)``.
``from_rot6d`` / ``from_axis_angle`` take the flat BEAT2 vectors (330 / 165).

Where the rest joints come from:

- ``SmplxSkeleton.from_model(path, betas)`` (or ``SmplxModel.load(path).skeleton(betas)``, which reads the file
  once for many shapes): the user's SMPL-X model file (``SMPLX_NEUTRAL_2020.npz`` and the other
  genders; licence-gated, never bundled or downloaded). ``J = J_regressor (v_template + shapedirs[:, :, :K] betas)``
  with K = min(len(betas), shape components), the shape components being 300 when ``shapedirs`` holds 400 (300
  shape + 100 expression, the 2020 files) and 10 otherwise, as the ``smplx`` package reads them. These are the
  model's own joints with expression coefficients 0 (as EMAGE's joint metrics take them): SMPL-X regresses them
  from the shaped rest mesh before pose blend shapes (a non-zero expression moves the jaw, eye and head joints
  slightly), and its 55 output joints are their forward kinematics. The file's ``kintree_table`` must be SMPL-X's
  tree. As the ``smplx`` package does by default (``flat_hand_mean=False``, which EMAGE's evaluation keeps), the
  model's mean hand pose (``hands_meanl``, ``hands_meanr``) is added to the fingers' axis-angles before forward
  kinematics.
- ``SmplxSkeleton.stand_in()``: hipkit's built-in skeleton, SMPL-X's tree with the rest joints of ``STAND_IN_REST``
  (rounded values of an average adult in SMPL-X's frame: y up, x the subject's left, z forward; hipkit's own
  numbers, not the model's), so that tests and the embedded corpus run anywhere. Expect positions to differ from
  a real model's by centimetres; metrics on joints are comparable between runs on the same skeleton only.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from hipkit.data.npz import open_npz
from hipkit.data.rotations import axis_angle_to_matrix, rot6d_to_axis_angle, rot6d_to_matrix
from hipkit.data.smplx_layout import NUM_SMPLX_JOINTS, SMPLX_JOINTS, SMPLX_PARENTS

_SHAPE_SPACE, _EXPRESSION_SPACE = 300, 100
HAND_POSE_DIM = 90  # axis-angles of the 30 finger joints (25-54), the poses' last columns

_LEFT_REST = {  # the left side; the right side mirrors x
    "hip": (0.060, -0.440, 0.000), "knee": (0.105, -0.820, 0.005), "ankle": (0.090, -1.220, -0.030),
    "foot": (0.115, -1.280, 0.090), "collar": (0.075, 0.080, -0.005), "shoulder": (0.170, 0.115, -0.015),
    "elbow": (0.425, 0.090, -0.035), "wrist": (0.680, 0.095, -0.035), "eye": (0.030, 0.290, 0.085),
    "index1": (0.775, 0.090, 0.025), "index2": (0.810, 0.088, 0.025), "index3": (0.835, 0.085, 0.025),
    "middle1": (0.780, 0.092, 0.000), "middle2": (0.820, 0.090, 0.000), "middle3": (0.848, 0.087, 0.000),
    "pinky1": (0.755, 0.085, -0.045), "pinky2": (0.778, 0.083, -0.045), "pinky3": (0.795, 0.081, -0.045),
    "ring1": (0.770, 0.088, -0.022), "ring2": (0.805, 0.086, -0.022), "ring3": (0.830, 0.083, -0.022),
    "thumb1": (0.715, 0.075, 0.030), "thumb2": (0.740, 0.065, 0.050), "thumb3": (0.765, 0.060, 0.065),
}
_CENTRE_REST = {
    "pelvis": (0.0, -0.350, 0.010), "spine1": (0.0, -0.240, -0.010), "spine2": (0.0, -0.100, 0.015),
    "spine3": (0.0, -0.045, 0.015), "neck": (0.0, 0.165, -0.020), "head": (0.0, 0.255, 0.030),
    "jaw": (0.0, 0.225, 0.050),
}


def _stand_in_rest() -> np.ndarray:
    rest = []
    for name in SMPLX_JOINTS:
        side, _, part = name.partition("_")
        if name in _CENTRE_REST:
            rest.append(_CENTRE_REST[name])
        else:
            x, y, z = _LEFT_REST[part]
            rest.append((x if side == "left" else -x, y, z))
    return np.array(rest)


STAND_IN_REST: np.ndarray = _stand_in_rest()  # (55, 3) metres, SMPL-X joint order


def tree_offsets(rest: torch.Tensor) -> torch.Tensor:
    """Rest joints J (..., 55, 3) -> offsets (..., 55, 3): J_0, then J_j - J_parent."""
    return torch.cat([rest[..., :1, :], rest[..., 1:, :] - rest[..., SMPLX_PARENTS[1:], :]], dim=-2)


def down_the_tree(rotations: torch.Tensor, offsets: torch.Tensor,
                  root: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """SMPL-X's chain: local rotations R (..., 55, 3, 3), offsets o (55, 3) or (..., 55, 3) (J_0, then
    J_j - J_parent), a root translation t (..., 3) or None -> global rotations G (..., 55, 3, 3) and joint positions
    p (..., 55, 3): ``G_0 = R_0, p_0 = o_0 + t; G_j = G_parent R_j, p_j = p_parent + G_parent o_j``."""
    offsets = offsets.expand(*rotations.shape[:-2], 3)
    glob, pos = [rotations[..., 0, :, :]], [offsets[..., 0, :]]
    if root is not None:
        pos[0] = pos[0] + root
    for j in range(1, NUM_SMPLX_JOINTS):
        parent = SMPLX_PARENTS[j]
        glob.append(glob[parent] @ rotations[..., j, :, :])
        pos.append(pos[parent] + (glob[parent] @ offsets[..., j, :, None])[..., 0])
    return torch.stack(glob, dim=-3), torch.stack(pos, dim=-2)


class SmplxSkeleton:
    """SMPL-X's kinematic tree with rest joints ``rest`` (55, 3) metres."""

    def __init__(self, rest: np.ndarray | torch.Tensor, source: str, hand_mean: np.ndarray | None = None) -> None:
        rest = torch.as_tensor(np.asarray(rest, dtype=np.float64))
        if rest.shape != (NUM_SMPLX_JOINTS, 3):
            raise ValueError(f"{source}: rest joints must be ({NUM_SMPLX_JOINTS}, 3), got {tuple(rest.shape)}")
        if hand_mean is not None and np.shape(hand_mean) != (HAND_POSE_DIM,):
            raise ValueError(f"{source}: the hand mean pose must be ({HAND_POSE_DIM},), got {np.shape(hand_mean)}")
        self.rest, self.source = rest, source
        self.hand_mean = None if hand_mean is None else torch.as_tensor(np.asarray(hand_mean, dtype=np.float64))
        self.offsets = tree_offsets(rest)

    @classmethod
    def stand_in(cls) -> SmplxSkeleton:
        """hipkit's built-in skeleton (``STAND_IN_REST``)."""
        return cls(STAND_IN_REST, "hipkit's stand-in SMPL-X skeleton")

    @classmethod
    def from_model(cls, path: Path | str, betas: np.ndarray | None = None,
                   flat_hand_mean: bool = False) -> SmplxSkeleton:
        """Rest joints of a SMPL-X model ``.npz`` shaped by ``betas`` (B,) (e.g. a BEAT2 file's 300); unless
        ``flat_hand_mean``, the model's mean hand pose is added to the finger poses (``hand_mean``). To shape
        several skeletons from one file, load it once: ``SmplxModel.load(path).skeleton(betas)``."""
        return SmplxModel.load(path, flat_hand_mean).skeleton(betas)

    def positions(self, rotations: torch.Tensor, translation: torch.Tensor | None = None) -> torch.Tensor:
        """Local rotations (..., 55, 3, 3), translation (..., 3) or None -> joint positions (..., 55, 3)."""
        if rotations.shape[-3:] != (NUM_SMPLX_JOINTS, 3, 3):
            raise ValueError(f"rotations must be (..., {NUM_SMPLX_JOINTS}, 3, 3), got {tuple(rotations.shape)}")
        return down_the_tree(rotations, self.offsets.to(rotations), translation)[1]

    def from_rot6d(self, rot6d: torch.Tensor, translation: torch.Tensor | None = None) -> torch.Tensor:
        """BEAT2 rot6d (..., 330) [, translation (..., 3)] -> joint positions (..., 55, 3)."""
        if self.hand_mean is not None:  # the mean is added to the fingers' axis-angles, as the model does
            return self.from_axis_angle(rot6d_to_axis_angle(rot6d), translation)
        return self.positions(rot6d_to_matrix(rot6d.reshape(*rot6d.shape[:-1], NUM_SMPLX_JOINTS, 6)), translation)

    def from_axis_angle(self, poses: torch.Tensor, translation: torch.Tensor | None = None) -> torch.Tensor:
        """BEAT2 axis-angle ``poses`` (..., 165) [, translation (..., 3)] -> joint positions (..., 55, 3)."""
        if self.hand_mean is not None:
            fingers = poses[..., -HAND_POSE_DIM:] + self.hand_mean.to(poses)
            poses = torch.cat([poses[..., :-HAND_POSE_DIM], fingers], dim=-1)
        return self.positions(axis_angle_to_matrix(poses.reshape(*poses.shape[:-1], NUM_SMPLX_JOINTS, 3)),
                              translation)


@dataclass(frozen=True, eq=False)
class SmplxModel:
    """What a SMPL-X model file says about its rest shape and joints: ``template`` (V, 3), the shape blend shapes
    ``shapedirs`` (V, 3, K: 300 for the 2020 files, else 10), the expression blend shapes ``expression_dirs``
    (V, 3, E: the file's ``shapedirs`` columns 300:400 for the 2020 files, else 10:20), ``regressor`` (55, V) and
    the mean hand pose (90,) or None."""

    path: str
    template: np.ndarray
    shapedirs: np.ndarray
    expression_dirs: np.ndarray
    regressor: np.ndarray
    hand_mean: np.ndarray | None

    @classmethod
    def load(cls, path: Path | str, flat_hand_mean: bool = False) -> SmplxModel:
        """Read and check a SMPL-X model ``.npz``; ``flat_hand_mean`` drops its mean hand pose."""
        path = Path(path)
        with open_npz(path, "a SMPL-X model .npz") as npz:
            missing = sorted({"v_template", "shapedirs", "J_regressor", "kintree_table"} - set(npz.files))
            if missing:
                raise ValueError(f"{path}: not a SMPL-X model file, missing {missing}")
            template, shapedirs = npz["v_template"], npz["shapedirs"]
            regressor, tree = npz["J_regressor"], npz["kintree_table"]
            means = [npz[key] for key in ("hands_meanl", "hands_meanr") if key in npz.files]
        vertices = len(template)
        if template.shape != (vertices, 3) or shapedirs.shape[:2] != (vertices, 3) \
                or regressor.shape != (NUM_SMPLX_JOINTS, vertices):
            raise ValueError(f"{path}: expected v_template (V, 3), shapedirs (V, 3, C), J_regressor "
                             f"({NUM_SMPLX_JOINTS}, V); got {template.shape}, {shapedirs.shape}, {regressor.shape}")
        parents = np.asarray(tree[0][:NUM_SMPLX_JOINTS], dtype=np.int64)
        parents[0] = -1  # the files store the root's parent as 2**32 - 1
        if parents.tolist() != SMPLX_PARENTS:
            raise ValueError(f"{path}: kintree_table is not SMPL-X's 55-joint tree")
        components, expressions = (_SHAPE_SPACE, _EXPRESSION_SPACE) \
            if shapedirs.shape[2] >= _SHAPE_SPACE + _EXPRESSION_SPACE else (10, 10)
        hand_mean = None if flat_hand_mean or len(means) < 2 else np.concatenate([np.ravel(m) for m in means])
        if hand_mean is not None and hand_mean.shape != (HAND_POSE_DIM,):
            raise ValueError(f"{path}: hands_meanl and hands_meanr must hold {HAND_POSE_DIM // 2} values each, got "
                             f"{[np.shape(m) for m in means]}")
        return cls(str(path), template.astype(np.float64), shapedirs[:, :, :components].astype(np.float64),
                   shapedirs[:, :, components:components + expressions].astype(np.float64),
                   regressor.astype(np.float64), hand_mean)

    def skeleton(self, betas: np.ndarray | None = None) -> SmplxSkeleton:
        """The skeleton of shape ``betas`` (B,): the first min(B, shape components) are used."""
        shaped = self.template
        if betas is not None and len(betas):
            k = min(len(betas), self.shapedirs.shape[2])
            shaped = shaped + self.shapedirs[:, :, :k] @ np.asarray(betas[:k], dtype=np.float64)
        return SmplxSkeleton(self.regressor @ shaped, self.path, self.hand_mean)

