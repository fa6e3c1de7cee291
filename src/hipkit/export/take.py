"""Every export of one generated take at once: ``export_take(folder, stem, pose_deg, fps, template, ...)``.

Writes ``<stem>.bvh`` (``write_pose_bvh``), ``<stem>.json`` (BEAT face JSON at 60 fps, when a face is given),
``<stem>.npz`` (``GestureBundle`` with the pose, its FK positions (T, J, 3) of all template joints, face, audio)
and, with ``video=True``, ``<stem>.mp4`` (``render_video``). Positions are the template's FK with the root at
the origin (``root_positions`` adds the root translation to the BVH only).
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from hipkit.data.bvh import BvhMotion, BvhSkeleton
from hipkit.data.kinematics import joint_positions
from hipkit.export.bundle import GestureBundle
from hipkit.export.bvh_export import pose_motion, write_pose_bvh
from hipkit.export.face_json import write_face_json
from hipkit.export.render import render_video


def export_take(
    folder: str | os.PathLike,
    stem: str,
    pose_deg: np.ndarray,
    fps: float,
    template: BvhSkeleton,
    face: np.ndarray | None = None,
    face_names: Sequence[str] | None = None,
    audio: np.ndarray | None = None,
    sample_rate: int = 16000,
    root_positions: np.ndarray | None = None,
    metadata: dict[str, Any] | None = None,
    video: bool = False,
) -> dict[str, Path]:
    """Write the files of one take (``pose_deg`` (T, 141) degrees, ``face`` (T, F), ``audio`` (S,)); returns paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    positions = joint_positions(BvhMotion(template, 1.0 / fps, pose_motion(pose_deg, template, where=stem), 0))
    bundle = GestureBundle(pose_deg, fps, positions=positions, face=face,
                           face_names=None if face_names is None else list(face_names), audio=audio,
                           audio_sample_rate=sample_rate,
                           metadata={"joints": list(template.names), **(metadata or {})})
    written = {"bvh": folder / f"{stem}.bvh", "npz": folder / f"{stem}.npz"}
    write_pose_bvh(written["bvh"], pose_deg, template, fps, root_positions)
    bundle.save(written["npz"])
    if face is not None:
        written["face"] = folder / f"{stem}.json"
        write_face_json(written["face"], face, face_names, fps_in=fps)
    if video:
        written["video"] = folder / f"{stem}.mp4"
        render_video(written["video"], positions, template.parents, fps, audio=audio, face=face,
                     face_names=face_names, sample_rate=sample_rate, title=stem)
    return written
