"""BVH files: read (optionally downsampled, BEAT-style) and write, values kept as in the file (degrees, cm).

- ``read_bvh(path, every, offset)`` -> ``BvhMotion``: header parsed line by line (``bvh_hierarchy``), motion rows in
  one compiled/vectorised pass (``motion_rows``), no Python loop over frames. ``motion`` is (F, C) float64.
- ``beat_frame_offset(header_lines, every)``: BEAT keeps the motion lines whose 0-based *file* line index ``i`` has
  ``i % every == 0`` (docs/FORMATS.md §5.1): 431 header lines and ``every = 8`` keep rows 1, 9, 17, ...
- ``write_bvh(path, skeleton, motion, frame_time)``: standard HIERARCHY / MOTION text, tab-separated ``%.6f`` values,
  written to a temp file in the same folder then ``os.replace``d (atomic).

Conventions:
- ``BvhMotion.frame_time`` is the time between the *kept* rows: the file's ``Frame Time`` times ``every``.
- Blank lines after the last motion row are ignored; a blank line between rows is a row with 0 values (an error).
- ``Frames:`` must equal the number of rows in the file (a mismatch is reported as a truncated file).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hipkit.atomic import atomic_path
from hipkit.data.bvh_hierarchy import BvhSkeleton, format_hierarchy, parse_hierarchy
from hipkit.data.motion_rows import RowValueError, parse_rows

__all__ = ["BvhMotion", "BvhSkeleton", "beat_frame_offset", "read_bvh", "write_bvh", "extract_channels"]


@dataclass
class BvhMotion:
    """A BVH file in memory: ``motion`` (F, C) channel values in file units (degrees, cm).

    ``header_lines``: lines of the file before its first motion row (431 for BEAT).
    """

    skeleton: BvhSkeleton
    frame_time: float
    motion: np.ndarray
    header_lines: int


def beat_frame_offset(header_lines: int, every: int) -> int:
    """First kept motion row when BEAT keeps file lines ``i % every == 0`` (431 header lines, every 8 -> row 1)."""
    if every < 1:
        raise ValueError(f"beat_frame_offset: every must be >= 1, got {every}")
    return (-header_lines) % every


def extract_channels(motion: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """(F, C) motion, (K,) columns -> (F, K) float64 copy (e.g. ``skeleton.rotation_columns(BEAT141_JOINTS)``)."""
    return np.ascontiguousarray(motion[:, columns])


def read_bvh(path: str | os.PathLike, every: int = 1, offset: int | str = 0) -> BvhMotion:
    """Read a BVH file keeping motion rows ``offset, offset + every, ...`` -> ``BvhMotion`` with motion (F, C).

    ``offset="beat"`` uses ``beat_frame_offset(header_lines, every)`` (BEAT's phase; row 1 for 431 lines, every 8).

    Every row must hold exactly the header's channel total, ``Frames:`` must equal the row count, and the kept rows
    must be finite numbers. Errors name the file and the row (0-based) with its 1-based file line.
    """
    path = Path(path)
    if every < 1 or not (offset == "beat" or (isinstance(offset, (int, np.integer)) and offset >= 0)):
        raise ValueError(f"read_bvh({path}): expected every >= 1 and offset an int >= 0 or 'beat', got "
                         f"every={every}, offset={offset!r}")
    data = path.read_bytes()
    line_ends: list[int] = []

    def header_text():
        start = 0
        while start < len(data):
            end = data.find(b"\n", start)
            end = len(data) if end < 0 else end
            line_ends.append(end + 1)
            yield data[start:end].decode("utf-8", errors="replace")
            start = end + 1

    skeleton, frames, frame_time, header_lines = parse_hierarchy(header_text(), str(path))
    width = skeleton.num_channels
    if offset == "beat":
        offset = beat_frame_offset(header_lines, every)

    def row_error(row: int, problem: str) -> ValueError:
        return ValueError(f"{path}: motion row {row} (file line {header_lines + row + 1}) {problem}")

    try:
        parsed = parse_rows(data, width, every, offset, start=line_ends[header_lines - 1])
    except RowValueError as error:
        raise row_error(error.row, f"has a {error}") from None
    wrong = np.flatnonzero(parsed.counts != width)
    if len(wrong):
        raise row_error(int(wrong[0]), f"has {parsed.counts[wrong[0]]} values; the header declares {width} "
                        f"channels ({len(wrong)} such row(s))")
    if frames != len(parsed.counts):
        raise ValueError(f"{path}: 'Frames: {frames}' but the file has {len(parsed.counts)} motion rows "
                         "(truncated or edited file?)")
    finite = np.isfinite(parsed.values).all(axis=1)
    if not finite.all():
        raise row_error(offset + every * int(np.flatnonzero(~finite)[0]), "has NaN or infinite values")
    return BvhMotion(skeleton, frame_time * every, parsed.values, header_lines)


def write_bvh(path: str | os.PathLike, skeleton: BvhSkeleton, motion: np.ndarray, frame_time: float) -> None:
    """Write ``motion`` (F, C) channel values (degrees, cm) under ``skeleton``'s hierarchy; atomic (temp + replace)."""
    path = Path(path)
    motion = np.asarray(motion, dtype=np.float64)
    if motion.ndim != 2 or motion.shape[1] != skeleton.num_channels:
        raise ValueError(f"write_bvh({path}): motion must be (frames, {skeleton.num_channels}), got {motion.shape}")
    if not np.isfinite(motion).all():
        raise ValueError(f"write_bvh({path}): motion has NaN or infinite values")
    if not frame_time > 0:
        raise ValueError(f"write_bvh({path}): frame_time must be > 0 seconds, got {frame_time}")
    header = format_hierarchy(skeleton) + ["MOTION", f"Frames: {len(motion)}", f"Frame Time: {frame_time:.9g}", ""]
    row = "\t".join(["%.6f"] * motion.shape[1]) + "\n"
    with atomic_path(path) as temp, open(temp, "w", newline="\n") as file:
        file.write("\n".join(header))
        file.write((row * len(motion)) % tuple(motion.ravel()))
