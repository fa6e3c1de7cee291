"""Tiny BEAT-format takes for the data tests (a few seconds each), with knobs to make each modality bad.

Motion rows encode their index: channel 6 (Spine's first rotation) of 120 fps row r is ``r / 100`` degrees, so
tests can see which rows were kept. Other rotations are slow sines (never a static window).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import soundfile as sf

from hipkit.audio.base import AudioEncoder
from hipkit.data.bvh import write_bvh
from hipkit.data.bvh_hierarchy import BvhSkeleton
from hipkit.data.skeleton import JOINTS, NUM_CHANNELS, PARENTS

FACE_NAMES = [f"shape{i:02d}" for i in range(51)] + ["tongueOut"]
WORDS = [(0.0, 0.5, "hello"), (0.5, 1.0, " "), (1.0, 1.6, "big,"), (1.7, 2.5, "world")]


def beat_skeleton(joints: list[str] = JOINTS) -> BvhSkeleton:
    """BEAT's 75-joint hierarchy with unit-ish offsets and an End Site on every leaf (431 header lines)."""
    index = {n: i for i, n in enumerate(JOINTS)}
    keep = [index[n] for n in joints]
    parents = [keep.index(PARENTS[j]) if PARENTS[j] >= 0 else -1 for j in keep]
    channels = [["Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"] if p < 0
                else ["Xrotation", "Yrotation", "Zrotation"] for p in parents]
    offsets = np.array([[0.0, 0.0, 0.0] if p < 0 else [1.0 + 0.1 * k % 3, 2.0, 0.5] for k, p in enumerate(parents)])
    leaves = set(range(len(keep))) - set(parents)
    return BvhSkeleton(list(joints), parents, offsets, channels, {j: np.array([0.0, 1.0, 0.0]) for j in leaves})


def motion_rows(rows: int, width: int = NUM_CHANNELS) -> np.ndarray:
    """(rows, width) degrees: column 6 = row / 100, others smooth sines (root position column 0..2 move too)."""
    t = np.arange(rows)[:, None] / 120.0
    motion = 10.0 * np.sin(2 * np.pi * 0.7 * t + np.arange(width)[None] * 0.3)
    motion[:, 6] = np.arange(rows) / 100.0
    return np.round(motion, 6)


def write_take(folder: Path, stem: str, seconds: float = 4.0, *, pose_seconds: float | None = None,
               face_seconds: float | None = None, audio_seconds: float | None = None, audio_rate: int = 16000,
               audio_channels: int = 1, face_names: list[str] = FACE_NAMES, words=WORDS,
               emotion=((0.0, 2.0, 3),), semantic=((1.0, 2.0, 0.8),), joints: list[str] = JOINTS) -> Path:
    """Write ``<folder>/<stem>.{bvh,json,wav,TextGrid,csv,txt}``; returns the folder."""
    folder.mkdir(parents=True, exist_ok=True)
    pose_rows = int(round((pose_seconds or seconds) * 120)) + 1
    skeleton = beat_skeleton(joints)
    write_bvh(folder / f"{stem}.bvh", skeleton, motion_rows(pose_rows, skeleton.num_channels), 1 / 120)
    face_frames = int(round((face_seconds or seconds) * 60))
    rng = np.random.default_rng(len(stem))
    frames = [{"time": k / 60, "weights": np.round(rng.random(len(face_names)), 4).tolist()}
              for k in range(face_frames)]
    (folder / f"{stem}.json").write_text(json.dumps({"names": face_names, "frames": frames}))
    samples = int(round((audio_seconds or seconds) * audio_rate))
    t = np.arange(samples) / audio_rate
    wave = 0.3 * np.sin(2 * np.pi * 220 * t) * (1 + np.sin(2 * np.pi * 2 * t)) / 2
    sf.write(folder / f"{stem}.wav", np.repeat(wave[:, None], audio_channels, axis=1), audio_rate)
    (folder / f"{stem}.TextGrid").write_text(textgrid_long(words, seconds))
    (folder / f"{stem}.csv").write_text("".join(f"emo,{s},{e},{e - s},{c}\n" for s, e, c in emotion))
    (folder / f"{stem}.txt").write_text("".join(f"08_metaphoric\t{s}\t{e}\t{e - s}\t{c}\tlove\n"
                                                for s, e, c in semantic))
    return folder


def textgrid_long(words, xmax: float, tier: str = "words", extra_point_tier: bool = False) -> str:
    """A Praat long-format TextGrid with one IntervalTier (and optionally a TextTier first)."""
    lines = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "", "xmin = 0", f"xmax = {xmax}",
             "tiers? <exists>", f"size = {1 + extra_point_tier}", "item []:"]
    number = 1
    if extra_point_tier:
        lines += [f"    item [{number}]:", '        class = "TextTier"', '        name = "beats"', "        xmin = 0",
                  f"        xmax = {xmax}", "        points: size = 1", "        points [1]:",
                  "            number = 0.5", '            mark = "x"']
        number += 1
    lines += [f"    item [{number}]:", '        class = "IntervalTier"', f'        name = "{tier}"', "        xmin = 0",
              f"        xmax = {xmax}", f"        intervals: size = {len(words)}"]
    for k, (start, end, mark) in enumerate(words, start=1):
        lines += [f"        intervals [{k}]:", f"            xmin = {start}", f"            xmax = {end}",
                  f'            text = "{mark}"']
    return "\n".join(lines) + "\n"


def textgrid_short(words, xmax: float, tier: str = "words") -> str:
    """The same content in Praat's short text format."""
    lines = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "", "0", str(xmax), "<exists>", "1",
             '"IntervalTier"', f'"{tier}"', "0", str(xmax), str(len(words))]
    for start, end, mark in words:
        lines += [str(start), str(end), f'"{mark}"']
    return "\n".join(lines) + "\n"


def write_corpus(root: Path, stems: list[str], seconds: float = 4.0) -> Path:
    """``<root>/<speaker>/<stem>.*`` for each stem (speaker = the stem's first field)."""
    for stem in stems:
        write_take(root / stem.split("_")[0], stem, seconds)
    return root


class FrameEnergy(AudioEncoder):
    """A fast test encoder: per pose frame, the RMS of its 1/15 s of audio (dim 1); ``calls`` counts encodes."""

    calls = 0

    def __init__(self, fps: float = 15.0, scale: float = 1.0) -> None:
        super().__init__(fps)
        self.scale = scale

    @property
    def dim(self) -> int:
        return 1

    def settings(self) -> dict:
        return super().settings() | {"scale": self.scale}

    def encode(self, wave: np.ndarray, n_frames: int) -> np.ndarray:
        FrameEnergy.calls += 1
        hop = len(wave) // n_frames
        frames = wave[: hop * n_frames].reshape(n_frames, hop)
        return (self.scale * np.sqrt((frames**2).mean(axis=1, keepdims=True))).astype(np.float32)
