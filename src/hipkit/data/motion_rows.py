"""Fast text -> float64 parsing of BVH motion rows (the part of ``read_bvh`` that touches every byte).

``parse_rows(block, width, every, offset)`` scans the motion block once: it counts the values on *every* row (so a
malformed row is found even when it is not kept) and converts the kept rows ``offset, offset + every, ...``.

Two engines, same results:
- numba (a dependency of librosa, so normally installed): one compiled pass over the bytes. Plain decimals
  (``[-+]digits[.digits]``, at most 15 digits) are converted exactly (integer mantissa / power of ten, both exact in
  float64, so the result is the correctly rounded value that ``float()`` gives); any other token (exponent, nan, inf,
  longer numbers, garbage) marks its row for ``float()`` per token.
- NumPy fallback when numba is missing: vectorised token count + ``np.fromstring``.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np


@dataclass
class ParsedRows:
    """``values`` (K, width) for the kept rows; ``counts`` (L,) values found on each of the L rows."""

    values: np.ndarray
    counts: np.ndarray


class RowValueError(ValueError):
    """A kept row holds a token that is not a number; ``row`` is its index among all rows of the block."""

    def __init__(self, row: int, token: str) -> None:
        super().__init__(f"non-numeric value {token!r}")
        self.row, self.token = row, token


def parse_rows(block: bytes, width: int, every: int = 1, offset: int = 0) -> ParsedRows:
    """Parse ``\\n``-separated rows of whitespace-separated numbers; kept rows with ``width`` values -> (K, width)."""
    num_rows = block.count(b"\n") + 1 if block else 0
    kept = np.arange(offset, num_rows, every)
    kernel = _numba_kernel()
    if kernel is None:
        return _parse_numpy(block, width, kept)
    values = np.full((len(kept), width), np.nan)
    counts = np.zeros(num_rows, dtype=np.int64)
    redo = np.zeros(len(kept), dtype=np.bool_)
    kernel(np.frombuffer(block, dtype=np.uint8), width, every, offset, values, counts, redo)
    if redo.any():
        lines = block.split(b"\n")
        for k in np.flatnonzero(redo):
            if counts[kept[k]] == width:
                values[k] = _floats_or_raise(lines[kept[k]], int(kept[k]))
    return ParsedRows(values, counts)


def _floats_or_raise(line: bytes, row: int) -> list[float]:
    tokens = line.split()
    try:
        return [float(t) for t in tokens]
    except ValueError:
        bad = next(t for t in tokens if not _is_float(t))
        raise RowValueError(row, bad.decode(errors="replace")) from None


def _is_float(token: bytes) -> bool:
    try:
        float(token)
        return True
    except ValueError:
        return False


def _parse_numpy(block: bytes, width: int, kept: np.ndarray) -> ParsedRows:
    data = np.frombuffer(block, dtype=np.uint8)
    space = data <= 32  # ASCII whitespace and control bytes separate tokens
    starts = np.flatnonzero(~space & np.concatenate(([True], space[:-1])))
    newlines = np.flatnonzero(data == ord("\n"))
    counts = np.bincount(np.searchsorted(newlines, starts), minlength=len(newlines) + 1 if block else 0)
    lines = block.split(b"\n")
    rows = [lines[r] for r in kept]
    if np.any(counts[kept] != width):  # the caller reports the bad row from counts
        return ParsedRows(np.full((len(kept), width), np.nan), counts)
    try:
        values = np.fromstring(b"\n".join(rows), sep=" ") if rows else np.zeros(0)
    except ValueError:
        for row, line in zip(kept, rows):
            _floats_or_raise(line, int(row))
        raise
    return ParsedRows(values.reshape(len(kept), width), counts)


@functools.cache
def _numba_kernel():
    """The compiled scanner, or None when numba is not installed."""
    try:
        import numba
    except ImportError:
        return None
    try:
        return numba.njit(cache=True, nogil=True)(_scan)
    except RuntimeError:  # no writable cache location
        return numba.njit(nogil=True)(_scan)


def _scan(data, width, every, offset, values, counts, redo):
    """Count tokens of every row into ``counts``; convert tokens of kept rows into ``values``; flag odd tokens."""
    powers = 10.0 ** np.arange(16)
    row, token, i, n = 0, 0, 0, data.size
    while i < n:
        byte = data[i]
        if byte == 10:
            counts[row] = token
            row, token = row + 1, 0
            i += 1
            continue
        if byte <= 32:
            i += 1
            continue
        if row < offset or (row - offset) % every != 0:
            while i < n and data[i] > 32:
                i += 1
            token += 1
            continue
        kept = (row - offset) // every
        negative = byte == 45
        if byte == 45 or byte == 43:
            i += 1
        mantissa, digits, decimals, plain = 0, 0, -1, True
        while i < n and data[i] > 32:
            byte = data[i]
            if 48 <= byte <= 57:
                mantissa = mantissa * 10 + (byte - 48)
                digits += 1
                if decimals >= 0:
                    decimals += 1
            elif byte == 46 and decimals < 0:
                decimals = 0
            else:
                plain = False
            i += 1
        if token < width:
            if plain and 0 < digits <= 15:
                value = mantissa / powers[max(decimals, 0)]
                values[kept, token] = -value if negative else value
            else:
                redo[kept] = True
        token += 1
    if n > 0:
        counts[row] = token
