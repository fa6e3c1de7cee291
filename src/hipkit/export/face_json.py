"""Write generated ARKit blendshapes in BEAT's face JSON format (read back with ``hipkit.data.annotations``).

File: ``{"names": [F names], "frames": [{"time": t, "weights": [F values]}, ...]}`` (docs/FORMATS.md §4.1).

Fidelity notes:
- ``fps_out=60`` (BEAT's face rate): the model-rate track is linearly interpolated onto ``k / 60`` s for
  ``k = 0 .. floor((T - 1) * 60 / fps_in)``, so the last written frame is the last model frame (no extrapolation;
  a 15 fps clip of T frames gives 4 (T - 1) + 1 frames). Keeping every 4th of them gives back the model frames,
  which inverts BEAT's 60 -> 15 fps ``index % 4 == 0`` downsampling. ``fps_out=None`` writes the model rate as is.
- ``time`` starts at 0 s (BEAT's capture files may carry other start times); values are written with 6 decimals.
- Weights are written as given (de-normalised by the caller), not clipped to [0, 1].
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from hipkit.audio.resample import resample_to_pose_frames
from hipkit.atomic import atomic_write_text


def resample_face(face: np.ndarray, fps_in: float, fps_out: float) -> np.ndarray:
    """(T, F) at ``fps_in`` -> (floor((T - 1) fps_out / fps_in) + 1, F) by linear interpolation."""
    frames = math.floor((len(face) - 1) * fps_out / fps_in + 1e-9) + 1
    return resample_to_pose_frames(face, 0.0, 1.0 / fps_in, frames, fps_out, mode="linear")


def write_face_json(
    path: str | os.PathLike,
    face: np.ndarray,
    names: Sequence[str],
    fps_in: float,
    fps_out: float | None = 60.0,
) -> None:
    """Write ``face`` (T, F) weights at ``fps_in`` as BEAT face JSON at ``fps_out`` (None: ``fps_in``); atomic."""
    path = Path(path)
    face = np.asarray(face, dtype=np.float64)
    if face.ndim != 2 or len(face) == 0 or face.shape[1] != len(names):
        raise ValueError(f"write_face_json({path}): face must be (frames >= 1, {len(names)}) for the "
                         f"{len(names)} names given, got {face.shape}")
    if not np.isfinite(face).all():
        raise ValueError(f"write_face_json({path}): face has NaN or infinite values")
    if not fps_in > 0 or (fps_out is not None and not fps_out > 0):
        raise ValueError(f"write_face_json({path}): fps_in and fps_out must be > 0, got {fps_in}, {fps_out}")
    rate = fps_in if fps_out is None else fps_out
    weights = face if fps_out is None else resample_face(face, fps_in, fps_out)
    frames = [{"time": round(k / rate, 6), "weights": [round(float(w), 6) for w in row]}
              for k, row in enumerate(weights)]
    atomic_write_text(path, json.dumps({"names": [str(n) for n in names], "frames": frames}))
