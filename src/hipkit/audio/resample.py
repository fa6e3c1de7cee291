"""Features on an analysis grid (integer hop in samples) -> features at the pose frame times ``t / fps``.

16000 / 15 = 1066.67 samples is not an integer hop, so encoders analyse at a finer integer hop and map the
analysis frames onto pose frames deterministically here:

- ``"mean"``: pose frame ``t`` is the mean of the analysis frames whose centres lie in
  ``[(t - 0.5) / fps, (t + 0.5) / fps)`` (a box filter of one pose period, so no aliasing of fast features);
  a box with no centre (beyond the audio end, or a grid coarser than the pose rate) takes the nearest frame.
- ``"linear"``: linear interpolation between the two analysis frames around ``t / fps``; times outside the
  grid take the edge frame.
"""
from __future__ import annotations

from typing import Literal

import numpy as np


def resample_to_pose_frames(
    features: np.ndarray,
    first_centre_s: float,
    hop_s: float,
    n_frames: int,
    fps: float,
    mode: Literal["mean", "linear"] = "mean",
) -> np.ndarray:
    """features (K, D), frame k centred at ``first_centre_s + k * hop_s`` seconds -> (n_frames, D) float32."""
    if features.ndim != 2 or features.shape[0] == 0:
        raise ValueError(f"expected analysis features of shape (K >= 1, D), got {features.shape}")
    count = features.shape[0]
    if mode == "linear":
        position = (np.arange(n_frames) / fps - first_centre_s) / hop_s  # fractional analysis-frame index
        position = np.clip(position, 0, count - 1)
        below = np.floor(position).astype(np.int64)
        above = np.minimum(below + 1, count - 1)
        weight = (position - below)[:, None]
        out = (1 - weight) * features[below] + weight * features[above]
    elif mode == "mean":
        edges = ((np.arange(n_frames + 1) - 0.5) / fps - first_centre_s) / hop_s  # box edges in frame units
        bounds = np.clip(np.ceil(edges - 1e-9).astype(np.int64), 0, count)
        low, high = bounds[:-1], bounds[1:]
        centre = np.clip(np.rint((np.arange(n_frames) / fps - first_centre_s) / hop_s).astype(np.int64), 0, count - 1)
        empty = high <= low
        low, high = np.where(empty, centre, low), np.where(empty, centre + 1, high)
        cumulative = np.concatenate([np.zeros((1, features.shape[1])), np.cumsum(features, axis=0, dtype=np.float64)])
        out = (cumulative[high] - cumulative[low]) / (high - low)[:, None]
    else:
        raise ValueError(f"mode must be 'mean' or 'linear', got {mode!r}")
    return out.astype(np.float32)
