"""BVH Euler angles <-> rotation matrices, and forward kinematics to joint positions (NumPy, float64).

Conventions (standard BVH, as Blender's importer and pybvh read it):
- Column vectors, right-handed: ``Rx(a) = [[1, 0, 0], [0, cos a, -sin a], [0, sin a, cos a]]`` (Ry, Rz likewise).
- Channels listed ``Zrotation Xrotation Yrotation`` give ``R = Rz(z) @ Rx(x) @ Ry(y)`` (``order = "ZXY"``, angles in
  that order): intrinsic rotations applied as listed.
- A child's world position is ``parent position + parent world R @ local translation``; its world rotation is
  ``parent world R @ local R``. The local translation is the joint's OFFSET with the axes of any position channels
  replaced by their values, so the root sits at its ``X/Y/Zposition`` values (its OFFSET is ignored when it has all
  three position channels). ``root_translation=False`` puts the root at the origin (its rotation is kept), as the
  ``positions`` batch key of docs/ARCHITECTURE.md ("root translation removed").
- ``matrix_to_euler`` returns the middle angle in [-90, 90] degrees; at +-90 (gimbal lock) the last angle is 0.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from hipkit.data.bvh import BvhMotion, BvhSkeleton

_AXES = "XYZ"


def _axis_matrices(angles_rad: np.ndarray, axis: int) -> np.ndarray:
    """(...,) radians -> (..., 3, 3) rotations about one axis (0 = X, 1 = Y, 2 = Z)."""
    cos, sin = np.cos(angles_rad), np.sin(angles_rad)
    out = np.zeros(angles_rad.shape + (3, 3))
    i, j = (axis + 1) % 3, (axis + 2) % 3
    out[..., axis, axis] = 1.0
    out[..., i, i], out[..., i, j], out[..., j, i], out[..., j, j] = cos, -sin, sin, cos
    return out


def _check_order(order: str, lengths: tuple[int, ...]) -> list[int]:
    if len(order) not in lengths or any(a not in _AXES for a in order) or len(set(order)) != len(order):
        raise ValueError(f"rotation order must be {' or '.join(map(str, lengths))} distinct letters of 'XYZ' "
                         f"(e.g. 'ZXY'), got {order!r}")
    return [_AXES.index(a) for a in order]


def euler_to_matrix(angles_deg: np.ndarray, order: str) -> np.ndarray:
    """(..., k) angles in degrees, one per letter of ``order`` (k = len(order), usually 3) -> (..., 3, 3).

    ``R = R_order[0] @ R_order[1] @ R_order[2]``; an empty order gives identities.
    """
    angles = np.radians(np.asarray(angles_deg, dtype=np.float64))
    axes = _check_order(order, (0, 1, 2, 3))
    if angles.shape[-1] != len(order):
        raise ValueError(f"euler_to_matrix: order {order!r} needs {len(order)} angles, got shape {angles.shape}")
    result = np.broadcast_to(np.eye(3), angles.shape[:-1] + (3, 3)).copy()
    for k, axis in enumerate(axes):
        result = result @ _axis_matrices(angles[..., k], axis)
    return result


def matrix_to_euler(matrices: np.ndarray, order: str) -> np.ndarray:
    """(..., 3, 3) rotations -> (..., 3) degrees such that ``euler_to_matrix(angles, order)`` gives them back."""
    first, middle, last = _check_order(order, (3,))
    matrices = np.asarray(matrices, dtype=np.float64)
    # sign = +1 for cyclic orders (XYZ, YZX, ZXY), -1 for the others.
    sign = 1.0 if (middle - first) % 3 == 1 else -1.0
    sin_middle = np.clip(sign * matrices[..., first, last], -1.0, 1.0)
    middle_angle = np.arcsin(sin_middle)
    locked = np.abs(sin_middle) > 1.0 - 1e-12
    first_angle = np.where(
        locked,
        np.arctan2(sign * matrices[..., last, middle], matrices[..., middle, middle]),
        np.arctan2(-sign * matrices[..., middle, last], matrices[..., last, last]),
    )
    last_angle = np.where(locked, 0.0, np.arctan2(-sign * matrices[..., first, middle], matrices[..., first, first]))
    return np.degrees(np.stack([first_angle, middle_angle, last_angle], axis=-1))


def _rotations_of(skeleton: BvhSkeleton, motion: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """(F, C) motion -> (F, len(joints), 3, 3) local rotations of the given joint indices."""
    columns = skeleton.channel_columns("rotation")
    result = np.empty((len(motion), len(joints), 3, 3))
    orders = [skeleton.rotation_order(j) for j in joints]
    for order in set(orders):
        slots = [k for k, o in enumerate(orders) if o == order]
        angles = motion[:, np.stack([columns[joints[k]] for k in slots])]  # (F, n, len(order))
        result[:, slots] = euler_to_matrix(angles, order)
    return result


def local_rotations(bvh: BvhMotion) -> np.ndarray:
    """(F, J, 3, 3) local rotation of every joint, from its declared channel order."""
    return _rotations_of(bvh.skeleton, bvh.motion, np.arange(len(bvh.skeleton.names)))


def _chain_positions(parents: Sequence[int], translations: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    """Parents (J,) listed before children, translations (F|1, J, 3), rotations (F, J, 3, 3) -> (F, J, 3).

    Joints of equal depth are processed together, so the loop runs over tree depth, not over joints.
    """
    depth = np.zeros(len(parents), dtype=np.int64)
    for j, parent in enumerate(parents):
        depth[j] = 0 if parent < 0 else depth[parent] + 1
    frames = rotations.shape[0]
    translations = np.broadcast_to(translations, (frames, len(parents), 3))
    world_rotations = np.empty_like(rotations)
    positions = np.empty((frames, len(parents), 3))
    parents = np.asarray(parents)
    for level in range(depth.max() + 1 if len(parents) else 0):
        joints = np.flatnonzero(depth == level)
        if level == 0:
            world_rotations[:, joints] = rotations[:, joints]
            positions[:, joints] = translations[:, joints]
            continue
        up = parents[joints]
        world_rotations[:, joints] = world_rotations[:, up] @ rotations[:, joints]
        positions[:, joints] = positions[:, up] + np.einsum("fjab,fjb->fja", world_rotations[:, up],
                                                            translations[:, joints])
    return positions


def forward_kinematics(skeleton: BvhSkeleton, rotations: np.ndarray,
                       root_positions: np.ndarray | None = None) -> np.ndarray:
    """(F, J, 3, 3) local rotations, (F, 3) root positions or None (root at the origin) -> (F, J, 3) positions.

    Non-root joints are translated by their OFFSETs (position channels of non-root joints: see ``joint_positions``).
    """
    rotations = np.asarray(rotations, dtype=np.float64)
    count = len(skeleton.names)
    if rotations.ndim != 4 or rotations.shape[1:] != (count, 3, 3):
        raise ValueError(f"forward_kinematics: rotations must be (frames, {count}, 3, 3), got {rotations.shape}")
    translations = np.repeat(skeleton.offsets[None], len(rotations), axis=0)
    translations[:, 0] = 0.0 if root_positions is None else root_positions
    return _chain_positions(skeleton.parents, translations, rotations)


def joint_positions(bvh: BvhMotion, joints: Sequence[str] | None = None,
                    root_translation: bool = False) -> np.ndarray:
    """(F, len(joints), 3) world positions (file units, cm for BEAT) of the named joints (None = all joints).

    Only the named joints and their ancestors are computed. Position channels replace the OFFSET axes they name.
    """
    skeleton = bvh.skeleton
    wanted = np.arange(len(skeleton.names)) if joints is None else skeleton.index(joints)
    needed = set()
    for j in wanted.tolist():
        while j >= 0 and j not in needed:
            needed.add(j)
            j = skeleton.parents[j]
    subset = np.array(sorted(needed), dtype=np.int64)  # file order keeps parents before children
    slot = {j: k for k, j in enumerate(subset.tolist())}
    parents = [slot.get(skeleton.parents[j], -1) for j in subset.tolist()]
    translations = np.repeat(skeleton.offsets[subset][None], len(bvh.motion), axis=0)
    position_columns = skeleton.channel_columns("position")
    for k, j in enumerate(subset.tolist()):
        axes = [_AXES.index(c[0]) for c in skeleton.channels[j] if c.endswith("position")]
        if axes:
            translations[:, k, axes] = bvh.motion[:, position_columns[j]]
    if not root_translation:
        translations[:, 0] = 0.0
    positions = _chain_positions(parents, translations, _rotations_of(skeleton, bvh.motion, subset))
    return positions[:, [slot[j] for j in wanted.tolist()]]
