"""Writers of BEAT v1's annotation and media files (docs/FORMATS.md 4.1-4.4); every write is atomic.

- ``write_face_json``: ``{"names": [...], "frames": [{"time": t, "weights": [...]}, ...]}``, times i / fps.
- ``write_textgrid``: Praat long text format, one IntervalTier ``"words"`` (tier 0) whose intervals tile
  [0, duration]; pauses are empty marks ``""``.
- ``write_emotion_csv``: one row ``<emotion name>,start,end,duration,<class>`` for the whole file, no header.
  (**Assumption**: the first column holds the emotion's name; the format only fixes that the score is the class.)
- ``write_semantic_txt``: tab-separated ``<code> start end duration score keyword`` per gesture, no header.
- ``write_wav``: 16-bit PCM mono WAV via soundfile.
- ``write_word_vectors``: fastText ``.vec`` text (first line ``<count> <dim>``, then ``word v1 ... v_dim``).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

import numpy as np
import soundfile

from hipkit.atomic import atomic_path, atomic_write_text

from .timeline import SEMANTIC_SCORES, GestureEvent


def write_face_json(path: Path, names: Sequence[str], weights: np.ndarray, fps: float) -> None:
    """``weights`` (F, len(names)) -> BEAT face JSON, weights rounded to 4 decimals."""
    if weights.ndim != 2 or weights.shape[1] != len(names):
        raise ValueError(f"write_face_json({path}): weights must be (frames, {len(names)}), got {weights.shape}")
    frames = [{"time": round(i / fps, 6), "weights": row}
              for i, row in enumerate(np.round(weights, 4).tolist())]
    atomic_write_text(path, json.dumps({"names": list(names), "frames": frames}, separators=(",", ":")))


def write_textgrid(path: Path, words: Sequence[tuple[str, float, float]], duration: float) -> None:
    """Word intervals (text, start, end) tiling [0, duration] -> long-format TextGrid with tier ``"words"``."""
    bounds = [0.0] + [end for _, _, end in words]
    if abs(words[0][1]) > 1e-9 or abs(words[-1][2] - duration) > 1e-9 or any(
            abs(w[1] - b) > 1e-9 for w, b in zip(words, bounds)):
        raise ValueError(f"write_textgrid({path}): intervals must tile [0, {duration}] without gaps")
    lines = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "", "xmin = 0 ", f"xmax = {duration:.4f} ",
             "tiers? <exists> ", "size = 1 ", "item []: ", "    item [1]:", '        class = "IntervalTier" ',
             '        name = "words" ', "        xmin = 0 ", f"        xmax = {duration:.4f} ",
             f"        intervals: size = {len(words)} "]
    for number, (text, start, end) in enumerate(words, start=1):
        lines += [f"        intervals [{number}]:", f"            xmin = {start:.4f} ",
                  f"            xmax = {end:.4f} ", f'            text = "{text}" ']
    atomic_write_text(path, "\n".join(lines) + "\n")


def write_emotion_csv(path: Path, emotion_name: str, emotion_class: int, duration: float) -> None:
    """One emotion interval over the whole file."""
    atomic_write_text(path, f"{emotion_name},0.000,{duration:.3f},{duration:.3f},{emotion_class}\n")


def write_semantic_txt(path: Path, events: Sequence[GestureEvent]) -> None:
    """One tab-separated line per gesture event (type code, times, score, keyword)."""
    lines = [f"{e.code}\t{e.start:.3f}\t{e.end:.3f}\t{e.end - e.start:.3f}\t{SEMANTIC_SCORES[e.code]:.1f}\t{e.keyword}"
             for e in events]
    atomic_write_text(path, "".join(line + "\n" for line in lines))


def write_wav(path: Path, audio: np.ndarray, sample_rate: int) -> None:
    """(N,) float audio in [-1, 1] -> 16-bit PCM mono WAV."""
    with atomic_path(path) as temp:
        soundfile.write(temp, audio, sample_rate, subtype="PCM_16", format="WAV")


def write_word_vectors(path: Path, vectors: dict[str, np.ndarray]) -> None:
    """``{word: (dim,)}`` -> a fastText ``.vec`` file, values with 5 decimals."""
    dims = {len(v) for v in vectors.values()}
    if len(dims) != 1:
        raise ValueError(f"write_word_vectors({path}): vectors of different lengths {sorted(dims)}")
    lines = [f"{word} " + " ".join(f"{x:.5f}" for x in vector) for word, vector in vectors.items()]
    atomic_write_text(path, f"{len(lines)} {dims.pop()}\n" + "\n".join(lines) + "\n")
