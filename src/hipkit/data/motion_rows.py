"""Fast text -> float64 parsing of BVH motion rows (the part of ``read_bvh`` that touches every byte).

``parse_rows(data, width, every, offset, start)`` reads the rows in ``data[start:]``: it counts the values on *every*
row (so a malformed row is found even when it is not kept) and converts only the kept rows ``offset, offset + every,
...``. Values of rows that are not kept are counted, not converted (so a NaN there goes unnoticed).

Two engines, same results:
- numba (a hard dependency of librosa, hence of hipkit): a SIMD-friendly counting pass over 64-byte blocks, then a
  compiled conversion of the kept rows. Plain decimals (``[-+]digits[.digits]``, at most 15 digits) are converted
  exactly (integer mantissa / power of ten, both exact in float64, so the result is the correctly rounded value
  ``float()`` gives); any other token (exponent, nan, inf, longer numbers, garbage) sends its row to ``float()``.
  Compiled code is cached next to this file (first call in a fresh environment compiles for ~2-3 s).
- NumPy fallback when numba is missing: vectorised token count + ``np.fromstring`` (about 10x slower).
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


def parse_rows(data: bytes, width: int, every: int = 1, offset: int = 0, start: int = 0) -> ParsedRows:
    """Rows of whitespace-separated numbers in ``data[start:]`` (one per ``\\n``, trailing whitespace ignored)
    -> the kept rows ``offset, offset + every, ...`` as (K, width), and the value count of every row."""
    end = len(data)
    while end > start and data[end - 1] <= 32:
        end -= 1
    kernels = _numba_kernels()
    if kernels is None:
        return _parse_numpy(data[start:end], width, offset, every)
    count_tokens, convert_rows = kernels
    array = np.frombuffer(data, dtype=np.uint8, count=end - start, offset=start)
    counts, ends = count_tokens(array) if end > start else (np.zeros(0, np.int64), np.zeros(0, np.int64))
    kept = np.arange(offset, len(counts), every)
    values = np.full((len(kept), width), np.nan)
    if np.any(counts != width):  # the caller reports the malformed row from counts
        return ParsedRows(values, counts)
    redo = np.zeros(len(kept), dtype=np.bool_)
    convert_rows(array, ends, kept, values, redo)
    if redo.any():
        lines = data[start:end].split(b"\n")
        for k in np.flatnonzero(redo):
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


def _parse_numpy(block: bytes, width: int, offset: int, every: int) -> ParsedRows:
    data = np.frombuffer(block, dtype=np.uint8)
    space = data <= 32  # ASCII whitespace and control bytes separate tokens
    starts = np.flatnonzero(~space & np.concatenate(([True], space[:-1])))
    newlines = np.flatnonzero(data == ord("\n"))
    counts = np.bincount(np.searchsorted(newlines, starts), minlength=len(newlines) + 1 if block else 0)
    kept = np.arange(offset, len(counts), every)
    lines = block.split(b"\n")
    rows = [lines[r] for r in kept]
    if np.any(counts != width):  # the caller reports the malformed row from counts
        return ParsedRows(np.full((len(kept), width), np.nan), counts)
    try:
        values = np.fromstring(b"\n".join(rows), sep=" ") if rows else np.zeros(0)
    except ValueError:
        for row, line in zip(kept, rows):
            _floats_or_raise(line, int(row))
        raise
    return ParsedRows(values.reshape(len(kept), width), counts)


@functools.cache
def _numba_kernels():
    """The compiled (count, convert) pair, or None when numba is not installed."""
    try:
        import numba
    except ImportError:
        return None
    try:
        return numba.njit(cache=True, nogil=True)(_count_tokens), numba.njit(cache=True, nogil=True)(_convert_rows)
    except RuntimeError:  # no writable cache location
        return numba.njit(nogil=True)(_count_tokens), numba.njit(nogil=True)(_convert_rows)


def _count_tokens(data):
    """-> (values per row, byte index of each row's end). A SIMD-friendly pass counts token starts and newlines
    per 64-byte block; only the first and last blocks and those holding a newline are walked byte by byte."""
    n, size = data.size, 64
    blocks = n // size
    starts, newlines = np.zeros(blocks, np.int64), np.zeros(blocks, np.int64)
    for b in range(1, blocks):
        first, found, breaks = b * size, 0, 0
        for k in range(size):  # a token starts where a non-space follows a space
            found += np.uint8(data[first + k] > 32) & np.uint8(data[first + k - 1] <= 32)
            breaks += np.uint8(data[first + k] == 10)
        starts[b], newlines[b] = found, breaks

    def walked(b):
        return b == 0 or b >= blocks or newlines[b] > 0

    rows = 1 + newlines.sum()
    for i in range(min(n, size)):
        rows += data[i] == 10
    for i in range(max(blocks * size, size), n):
        rows += data[i] == 10
    counts, ends = np.zeros(rows, np.int64), np.zeros(rows, np.int64)
    row, token = 0, 0
    for b in range(blocks + 1):
        if not walked(b):
            token += starts[b]
            continue
        for i in range(b * size, min(n, b * size + size)):
            if data[i] == 10:
                counts[row], ends[row] = token, i
                row, token = row + 1, 0
            elif data[i] > 32 and (i == 0 or data[i - 1] <= 32):
                token += 1
    counts[row], ends[row] = token, n
    return counts, ends


def _convert_rows(data, ends, rows, values, redo):
    """Convert the tokens of the given rows (each already counted to hold ``values.shape[1]``) into ``values``."""
    powers = 10.0 ** np.arange(16)
    for k in range(rows.size):
        row = rows[k]
        i, end, token = (ends[row - 1] + 1 if row > 0 else 0), ends[row], 0
        while i < end:
            byte = data[i]
            if byte <= 32:
                i += 1
                continue
            negative = byte == 45
            if byte == 45 or byte == 43:
                i += 1
            mantissa, digits, decimals, plain = 0, 0, -1, True
            while i < end and data[i] > 32:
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
            if plain and 0 < digits <= 15:
                value = mantissa / powers[max(decimals, 0)]
                values[k, token] = -value if negative else value
            else:
                redo[k] = True
            token += 1
