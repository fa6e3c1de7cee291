"""Overlapping chunks over a long take and their smooth joins.

``chunk_spans(n_frames, chunk, overlap, align)``: [start, end) frame spans of at most ``chunk`` frames; consecutive
spans share at least ``overlap`` frames; every start is a multiple of ``align`` (so that a chunk's first audio
sample is an integer: 3 frames = 3200 samples at 15 fps and 16 kHz). The last span ends at ``n_frames`` and starts
as early as needed to be (nearly, up to align - 1 frames) full length, so it shares ``overlap`` frames or more.

``Crossfade``: writes each chunk's (L, D) output into a preallocated (n_frames, D) array; on the frames shared with
the previous chunk the result is ``(1 - w) * previous + w * new`` with ``w`` rising linearly from 1 / (K + 1) to
K / (K + 1) over the K shared frames, so the join is continuous. Memory: the output plus one chunk.
"""
from __future__ import annotations

import numpy as np


def chunk_spans(n_frames: int, chunk: int, overlap: int, align: int = 1) -> list[tuple[int, int]]:
    """[start, end) spans covering ``range(n_frames)``; see the module docstring."""
    if n_frames < 1:
        raise ValueError(f"n_frames must be >= 1, got {n_frames}")
    if align < 1 or overlap < 0 or chunk - overlap < align:
        raise ValueError(f"need chunk - overlap >= align >= 1 and overlap >= 0 (frames), got chunk={chunk}, "
                         f"overlap={overlap}, align={align}")
    if n_frames <= chunk:
        return [(0, n_frames)]
    hop = (chunk - overlap) // align * align
    spans, start = [], 0
    while start + chunk < n_frames:
        spans.append((start, start + chunk))
        start += hop
    last = (n_frames - chunk + align - 1) // align * align  # first aligned start whose span fits in ``chunk``
    spans.append((last, n_frames))  # last <= start, so it shares >= chunk - hop >= overlap frames
    return spans


class Crossfade:
    """Accumulates chunk outputs into ``(n_frames, dim)`` with linear crossfades over the shared frames."""

    def __init__(self, n_frames: int, dim: int) -> None:
        self.out = np.zeros((n_frames, dim), dtype=np.float32)
        self.filled = 0  # frames [0, filled) are written

    def add(self, start: int, values: np.ndarray) -> None:
        """Write ``values`` (L, dim) for frames [start, start + L); ``start`` must not leave a gap."""
        values = np.asarray(values, dtype=np.float32)
        end = start + len(values)
        if start > self.filled or end > len(self.out) or end <= self.filled:
            raise ValueError(f"Crossfade: chunk [{start}, {end}) must overlap or touch the written frames "
                             f"[0, {self.filled}) and end after them, within {len(self.out)} frames")
        shared = self.filled - start
        if shared:
            weight = (np.arange(1, shared + 1, dtype=np.float32) / (shared + 1))[:, None]
            self.out[start:self.filled] = (1 - weight) * self.out[start:self.filled] + weight * values[:shared]
        self.out[self.filled:end] = values[shared:]
        self.filled = end
