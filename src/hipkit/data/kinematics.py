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


def _is_zero(entry) -> bool:
    return isinstance(entry, float) and entry == 0.0


def _combine(first, second, cos: np.ndarray, sin: np.ndarray, sign: float):
    """``first * cos + sign * second * sin``; entries that are the exact scalar 0.0 are skipped (kept sparse)."""
    if _is_zero(second):
        return 0.0 if _is_zero(first) else first * cos
    term = second * sin
    if _is_zero(first):
        return term if sign > 0 else -term
    return first * cos + term if sign > 0 else first * cos - term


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
    # Entries are scalars or (...) arrays; zeros stay scalars, so the first rotations cost almost nothing.
    rows: list[list] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    cosines, sines = np.cos(angles), np.sin(angles)
    for k, axis in enumerate(axes):  # rows @ R_axis only mixes the columns of the two other axes
        cos, sin = cosines[..., k], sines[..., k]
        i, j = (axis + 1) % 3, (axis + 2) % 3
        for row in rows:
            row[i], row[j] = _combine(row[i], row[j], cos, sin, 1.0), _combine(row[j], row[i], cos, sin, -1.0)
    result = np.empty(angles.shape[:-1] + (3, 3))
    for r in range(3):
        for c in range(3):
            result[..., r, c] = rows[r][c]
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
    """(F, C) motion -> (len(joints), F, 3, 3) local rotations of the given joints (joint-major layout)."""
    columns = skeleton.channel_columns("rotation")
    result = np.empty((len(joints), len(motion), 3, 3))
    orders = [skeleton.rotation_order(j) for j in joints]
    for order in set(orders):
        slots = [k for k, o in enumerate(orders) if o == order]
        angles = motion[:, np.stack([columns[joints[k]] for k in slots])]  # (F, n, len(order))
        result[slots] = euler_to_matrix(angles.transpose(1, 0, 2), order)
    return result


def local_rotations(bvh: BvhMotion) -> np.ndarray:
    """(F, J, 3, 3) local rotation of every joint, from its declared channel order."""
    joint_major = _rotations_of(bvh.skeleton, bvh.motion, np.arange(len(bvh.skeleton.names)))
    return np.ascontiguousarray(joint_major.transpose(1, 0, 2, 3))


def _chain_positions(parents: Sequence[int], translations: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    """Joint-major: parents (J,) listed before children, translations (J, F|1, 3), rotations (J, F, 3, 3)
    -> positions (J, F, 3). One vectorised step per joint over all frames (contiguous (F, 3, 3) blocks)."""
    world = np.empty_like(rotations)
    positions = np.empty((len(parents),) + rotations.shape[1:3])
    for j, parent in enumerate(parents):
        if parent < 0:
            world[j], positions[j] = rotations[j], translations[j]
            continue
        np.matmul(world[parent], rotations[j], out=world[j])
        np.add(positions[parent], (world[parent] @ translations[j][..., None])[..., 0], out=positions[j])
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
    translations = [offset[None] for offset in skeleton.offsets]
    translations[0] = np.zeros((1, 3)) if root_positions is None else np.asarray(root_positions, dtype=np.float64)
    positions = _chain_positions(skeleton.parents, translations, np.ascontiguousarray(rotations.transpose(1, 0, 2, 3)))
    return positions.transpose(1, 0, 2)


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
    translations = []  # per joint (1, 3) or (F, 3)
    position_columns = skeleton.channel_columns("position")
    for j in subset.tolist():
        axes = [_AXES.index(c[0]) for c in skeleton.channels[j] if c.endswith("position")]
        translation = np.repeat(skeleton.offsets[j][None], len(bvh.motion) if axes else 1, axis=0)
        if axes:
            translation[:, axes] = bvh.motion[:, position_columns[j]]
        translations.append(translation)
    if not root_translation:
        translations[0] = np.zeros((1, 3))
    positions = _chain_positions(parents, translations, _rotations_of(skeleton, bvh.motion, subset))
    return np.ascontiguousarray(positions[[slot[j] for j in wanted.tolist()]].transpose(1, 0, 2))
