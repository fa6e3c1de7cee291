"""Write a generated BEAT-141 pose sequence as a full BVH file that opens in Blender and other BVH tools.

``write_pose_bvh(path, pose_deg (T, 141), template, fps, root_positions=None)``: the 141 values go into the
channels of ``BEAT141_JOINTS`` of ``template`` (looked up by joint name, so any hierarchy that has those 47 joints
works; on BEAT's own 75-joint / 228-channel hierarchy these are exactly the columns ``BEAT141_CHANNELS``). Every
other joint is written at rest: 0 rotation, and position channels (the Hips' 3) equal to the joint's template
OFFSET, unless ``root_positions`` (T, 3) gives the root's X, Y, Z per frame.

Fidelity notes:
- Each joint's 3 values are written in the order of its ``CHANNELS`` line in the template, i.e. the 141 vector is
  taken to be in the channel order of the BVH files the model was trained on (BEAT keeps the file's order). A
  template whose rotation order differs from the training data's (e.g. ZXY vs XYZ) gives wrong poses: use a BVH
  from the same dataset as the template.
- The root rotation and the dropped joints (Spine1-3, Head, fingertips "4", legs) are 0, as in BEAT's
  ``bvh_rot_vis`` result files (docs/FORMATS.md §5.1), so the head follows Neck1 rigidly and the legs hang straight.
"""
from __future__ import annotations

import os
import numpy as np

from hipkit.data.bvh import BvhSkeleton, write_bvh
from hipkit.data.skeleton import BEAT141_JOINTS, POSE_DIM

_AXIS = {"X": 0, "Y": 1, "Z": 2}


def _position_axes(template: BvhSkeleton) -> list[tuple[np.ndarray, list[int]]]:
    """Per joint: its position-channel columns and the axis (0 X, 1 Y, 2 Z) each one holds."""
    out = []
    for joint, columns in enumerate(template.channel_columns("position")):
        names = [c for c in template.channels[joint] if c.endswith("position")]
        out.append((columns, [_AXIS[name[0]] for name in names]))
    return out


def rest_motion(template: BvhSkeleton, frames: int) -> np.ndarray:
    """(frames, C) rows of the rest pose: rotations 0, each position channel = its joint's OFFSET component."""
    motion = np.zeros((frames, template.num_channels))
    for joint, (columns, axes) in enumerate(_position_axes(template)):
        motion[:, columns] = template.offsets[joint, axes]
    return motion


def pose_motion(pose_deg: np.ndarray, template: BvhSkeleton, root_positions: np.ndarray | None = None,
                where: str = "pose_motion") -> np.ndarray:
    """(T, 141) degrees -> (T, C) motion rows of ``template``: the 141 values in place, every other channel at rest.

    ``root_positions``: optional (T, 3) root X, Y, Z (template units, cm for BEAT); default the root's OFFSET.
    Errors start with ``where``.
    """
    pose = np.asarray(pose_deg, dtype=np.float64)
    if pose.ndim != 2 or pose.shape[1] != POSE_DIM or len(pose) == 0:
        raise ValueError(f"{where}: pose_deg must be (frames >= 1, {POSE_DIM}) degrees, got {pose.shape}")
    if not np.isfinite(pose).all():
        raise ValueError(f"{where}: pose_deg has NaN or infinite values")
    try:
        columns = template.rotation_columns(BEAT141_JOINTS)
    except ValueError as error:
        raise ValueError(f"{where}: the template cannot hold BEAT-141 poses: {error}") from None
    motion = rest_motion(template, len(pose))
    motion[:, columns] = pose
    if root_positions is not None:
        root = np.asarray(root_positions, dtype=np.float64)
        position_columns, axes = _position_axes(template)[0]
        if root.shape != (len(pose), 3) or len(position_columns) != 3:
            raise ValueError(f"{where}: root_positions must be ({len(pose)}, 3) and the template root needs 3 "
                             f"position channels; got {root.shape} and {template.channels[0]}")
        motion[:, position_columns] = root[:, axes]
    return motion


def write_pose_bvh(
    path: str | os.PathLike,
    pose_deg: np.ndarray,
    template: BvhSkeleton,
    fps: float,
    root_positions: np.ndarray | None = None,
) -> None:
    """Write ``pose_deg`` (T, 141) Euler angles in degrees under ``template``'s hierarchy at ``fps``; atomic.

    ``root_positions``: optional (T, 3) root X, Y, Z (template units, cm for BEAT); default the root's OFFSET.
    """
    where = f"write_pose_bvh({path})"
    if not fps > 0:
        raise ValueError(f"{where}: fps must be > 0, got {fps}")
    write_bvh(path, template, pose_motion(pose_deg, template, root_positions, where), 1.0 / fps)
