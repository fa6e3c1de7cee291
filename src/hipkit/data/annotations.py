"""BEAT v1 annotation readers: ARKit face JSON, Praat TextGrid words, emotion CSV, semantic TXT.

Formats (docs/FORMATS.md §4):
- face ``.json``: ``{"names": [52 ARKit names], "frames": [{"time": t, "weights": [...]}, ...]}`` at 60 fps.
- ``.TextGrid``: Praat text file, long ("xmin = 0") or short (values only) format; the word tier is the
  IntervalTier named ``words`` (any case) if there is one, else tier 0 as BEAT reads it (with a warning naming it).
- emotion ``.csv``: no header, ``name,start_time,end_time,duration,score``; score = class 0..7.
- semantic ``.txt``: tab-separated, no header, ``name start end duration score keywords``; score in [0, 1].

``first_containing(starts, ends, times)`` gives each frame time the index of the first interval with
``start <= t <= end`` (closed interval, first match wins, -1 when none), exactly BEAT's per-frame loop.
Every error names the file and the line/frame that is wrong.
"""
from __future__ import annotations

import json
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FACE_FPS = 60
NUM_EMOTIONS = 8
TONGUE = "tongueOut"


@dataclass
class FaceTrack:
    """ARKit blendshapes: ``names`` (C,), ``weights`` (F, C) float32 at 60 fps."""

    names: list[str]
    weights: np.ndarray

    def select(self, names: list[str], path: Path | str = "face") -> np.ndarray:
        """(F, len(names)) columns picked by blendshape name; missing names raise ValueError."""
        lookup = {n: i for i, n in enumerate(self.names)}
        missing = [n for n in names if n not in lookup]
        if missing:
            raise ValueError(f"{path}: face JSON has no blendshape(s) {missing}; it has {self.names}")
        return self.weights[:, [lookup[n] for n in names]]


def face_names_for(names: list[str], dims: int) -> list[str]:
    """The kept blendshape names: 52 = all, 51 = all but ``tongueOut`` (BEAT/CaMN), in file order."""
    if dims == len(names):
        return list(names)
    if dims == len(names) - 1 and TONGUE in names:
        return [n for n in names if n != TONGUE]
    raise ValueError(f"face_dims={dims} cannot be selected from {len(names)} blendshapes "
                     f"(expected 52 names, or 51 = without {TONGUE!r})")


def read_face_json(path: Path) -> FaceTrack:
    """Face JSON -> ``FaceTrack``; every frame must have ``len(names)`` finite weights."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"{path}: not a readable face JSON file ({error})") from None
    if not isinstance(data, dict) or not isinstance(data.get("names"), list) or not isinstance(data.get("frames"), list):
        raise ValueError(f"{path}: face JSON must be an object with lists 'names' and 'frames'")
    names = [str(n) for n in data["names"]]
    if not data["frames"]:
        raise ValueError(f"{path}: face JSON has no frames")
    rows = []
    for k, frame in enumerate(data["frames"]):
        weights = frame.get("weights") if isinstance(frame, dict) else None
        if not isinstance(weights, list) or len(weights) != len(names):
            width = len(weights) if isinstance(weights, list) else "no"
            raise ValueError(f"{path}: frame {k} has {width} weights, expected {len(names)} (one per name)")
        rows.append(weights)
    try:
        values = np.asarray(rows, dtype=np.float32)
    except (TypeError, ValueError):
        raise ValueError(f"{path}: face weights must be numbers") from None
    _check_finite(values, path, "face weights")
    return FaceTrack(names, values)


@dataclass
class Intervals:
    """Labelled time intervals in seconds: ``starts``/``ends`` (K,) float64, ``labels`` (K,) str or number."""

    starts: np.ndarray
    ends: np.ndarray
    labels: np.ndarray


def first_containing(starts: np.ndarray, ends: np.ndarray, times: np.ndarray) -> np.ndarray:
    """(N,) int64: for each time (ascending), index of the first interval with start <= t <= end, else -1."""
    index = np.full(len(times), -1, dtype=np.int64)
    for k in range(len(starts) - 1, -1, -1):  # later intervals first, so the first match is written last
        lo, hi = np.searchsorted(times, starts[k], "left"), np.searchsorted(times, ends[k], "right")
        index[lo:hi] = k
    return index


def frame_values(intervals: Intervals, times: np.ndarray, default: float, dtype) -> np.ndarray:
    """(N,) value of the first interval containing each frame time, ``default`` where none does."""
    index = first_containing(intervals.starts, intervals.ends, times)
    values = np.full(len(times), default, dtype=dtype)
    found = index >= 0
    values[found] = intervals.labels[index[found]].astype(dtype)
    return values


_TOKEN = re.compile(r'"((?:[^"]|"")*)"|(?<![\[\w.])(-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)(?![\]\w])')


def _decode(raw: bytes) -> str:
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        return raw.decode("utf-16")
    return raw.decode("utf-8-sig")


def read_textgrid_words(path: Path) -> Intervals:
    """The word tier of a Praat TextGrid (long or short text format) as ``Intervals`` with str labels."""
    try:
        text = _decode(Path(path).read_bytes())
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"{path}: not a readable TextGrid ({error})") from None
    tokens = [m.group(1).replace('""', '"') if m.group(1) is not None else float(m.group(2))
              for m in _TOKEN.finditer(text)]
    if len(tokens) < 2 or tokens[:2] != ["ooTextFile", "TextGrid"]:
        raise ValueError(f"{path}: expected a Praat text TextGrid ('File type = \"ooTextFile\"', "
                         "'Object class = \"TextGrid\"')")
    stream = iter(tokens[2:])

    def take(kind: type, what: str):
        value = next(stream, None)
        if not isinstance(value, float if kind is float else str):
            raise ValueError(f"{path}: malformed TextGrid, expected {what}, got {value!r}")
        return value

    take(float, "xmin"), take(float, "xmax")
    tiers = []
    for _ in range(int(take(float, "the number of tiers"))):
        tier_class, name = take(str, "a tier class"), take(str, "a tier name")
        take(float, "tier xmin"), take(float, "tier xmax")
        count = int(take(float, "the number of intervals/points"))
        if tier_class == "IntervalTier":
            rows = [(take(float, "interval xmin"), take(float, "interval xmax"), take(str, "interval text"))
                    for _ in range(count)]
        elif tier_class == "TextTier":
            rows = [(take(float, "point time"), take(str, "point mark")) for _ in range(count)]
        else:
            raise ValueError(f"{path}: unknown tier class {tier_class!r} (expected IntervalTier or TextTier)")
        tiers.append((tier_class, name, rows))
    named = [t for t in tiers if t[1].lower() == "words" and t[0] == "IntervalTier"]
    chosen = named[0] if named else (tiers[0] if tiers and tiers[0][0] == "IntervalTier" else None)
    if chosen is None:
        found = [(t[1], t[0]) for t in tiers]
        raise ValueError(f"{path}: no word tier; expected an IntervalTier named 'words' or as tier 0, found {found}")
    if not named:
        warnings.warn(f"{path}: no IntervalTier named 'words'; reading tier 0 ({chosen[1]!r}) as the words, as BEAT "
                      "does", stacklevel=2)
    rows = chosen[2]
    starts = np.array([r[0] for r in rows], dtype=np.float64)
    ends = np.array([r[1] for r in rows], dtype=np.float64)
    _check_finite(np.concatenate([starts, ends]), path, "word interval times")
    return Intervals(starts, ends, np.array([r[2] for r in rows], dtype=object))


def _read_table(path: Path, separator: str | None, what: str) -> list[tuple[int, list[str]]]:
    try:
        lines = Path(path).read_text(encoding="utf-8-sig").splitlines()
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"{path}: not a readable {what} file ({error})") from None
    rows = []
    for number, line in enumerate(lines, start=1):
        if line.strip():
            fields = line.split(",") if separator == "," else line.split(maxsplit=5)
            if len(fields) < 5:
                raise ValueError(f"{path}:{number}: expected 5 fields (name, start, end, duration, score), "
                                 f"got {line!r}")
            rows.append((number, fields))
    return rows


def _intervals(path: Path, rows, parse_score) -> Intervals:
    starts, ends, scores = [], [], []
    for number, fields in rows:
        try:
            start, end, score = float(fields[1]), float(fields[2]), parse_score(fields[4].strip())
        except ValueError as error:
            raise ValueError(f"{path}:{number}: {error}") from None
        if not (np.isfinite(start) and np.isfinite(end)):
            raise ValueError(f"{path}:{number}: start/end times must be finite, got {fields[1]!r}, {fields[2]!r}")
        starts.append(start), ends.append(end), scores.append(score)
    return Intervals(np.array(starts, dtype=np.float64), np.array(ends, dtype=np.float64), np.array(scores))


def _emotion_score(text: str) -> int:
    value = float(text)
    if value != int(value) or not 0 <= value < NUM_EMOTIONS:
        raise ValueError(f"emotion score must be an integer class 0..{NUM_EMOTIONS - 1}, got {text!r}")
    return int(value)


def _semantic_score(text: str) -> float:
    value = float(text)
    if not 0.0 <= value <= 1.0:  # also rejects NaN
        raise ValueError(f"semantic score must be in [0, 1], got {text!r}")
    return value


def read_emotion_csv(path: Path) -> Intervals:
    """Emotion ``.csv`` -> ``Intervals`` with int labels 0..7 (an empty file = no intervals)."""
    return _intervals(path, _read_table(path, ",", "emotion CSV"), _emotion_score)


def read_semantic_txt(path: Path) -> Intervals:
    """Semantic ``.txt`` (tab/whitespace separated) -> ``Intervals`` with float labels in [0, 1]."""
    return _intervals(path, _read_table(path, None, "semantic TXT"), _semantic_score)


def _check_finite(values: np.ndarray, path: Path, what: str) -> None:
    bad = ~np.isfinite(values)
    if bad.any():
        first = np.argwhere(bad)[0].tolist()
        raise ValueError(f"{path}: {what} contain {int(bad.sum())} NaN/inf value(s), first at index {first}")
