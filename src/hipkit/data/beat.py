"""BEAT v1 files: discovery, name parsing and per-file preprocessing to 15 fps arrays (docs/FORMATS.md §1, 3-5).

``discover(root, speakers)`` finds ``<root>/<spk>/<spk>_<name>_<type>_<a>_<b>.bvh`` with its companions
(``.json`` face, ``.wav``/``.flac``/``.mp3`` audio, ``.TextGrid``, ``.csv`` emotion, ``.txt`` semantic).
``read_beat_pose(path, fps)`` reads a BEAT BVH's 141 pose values at ``fps`` (also ``hipkit evaluate``'s BVH reader);
``preprocess(file, audio_encoder)`` turns one take into the arrays the cache stores:

| key | shape | dtype | content |
|---|---|---|---|
| pose | (N, 141) | float32 | raw BEAT-141 Euler angles (degrees), picked by joint **name** |
| positions | (N, 47, 3) | float32 | FK positions (cm) of the 47 joints, root translation removed |
| face / face_names | (N, C) / (C,) | float32 / str | all ARKit blendshapes of the file (selection happens later) |
| audio / audio_features | (S,) / (N, D) | float32 | 16 kHz mono wave; the encoder's per-frame features |
| transcript / word_interval | (K,) / (N,) | str / int32 | word-tier marks; per frame the first interval holding it, -1 none |
| emotion / semantic | (N,) | int64 / float32 | class of the containing emotion interval (0 default); semantic score |
| speaker | () | int64 | BEAT id - 1 |

Rules (BEAT): motion 120 -> 15 fps keeps file lines ``i % 8 == 0`` (rows 1, 9, 17 with its 431-line header); face
60 -> 15 fps keeps frames ``index % 4 == 0``; frame i has time ``i / 15`` plus the ``_b`` half offset; every modality
is trimmed to s = min(pose_frames // 15, samples // 16000, face_frames // 15) whole seconds, with a warning when the
durations differ by more than ``DURATION_TOLERANCE_S``. Word ids are resolved later (they need the corpus
vocabulary), so entries do not depend on other files.
"""
from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hipkit.audio.base import AudioEncoder
from hipkit.data import annotations
from hipkit.data.bvh import BvhMotion, read_bvh
from hipkit.data.bvh_hierarchy import parse_hierarchy
from hipkit.data.kinematics import joint_positions
from hipkit.data.skeleton import BEAT141_JOINTS
from hipkit.data.splits import Split, half_offset, split_of
from hipkit.data.wav import load_wave

POSE_FPS, AUDIO_RATE, MOTION_FPS = 15, 16000, 120
MOTION_EVERY = MOTION_FPS // POSE_FPS  # 8
FACE_EVERY = annotations.FACE_FPS // POSE_FPS  # 4
DURATION_TOLERANCE_S = 1.0
AUDIO_EXTENSIONS = (".wav", ".flac", ".mp3")
COMPANIONS = {"face": ".json", "words": ".TextGrid", "emotion": ".csv", "semantic": ".txt"}
_NAME = re.compile(r"^(\d+)_([A-Za-z]+)_(\d+)_(\d+)_(\d+)(?:_([ab]))?$")


@dataclass(frozen=True)
class BeatName:
    """``<speaker>_<name>_<kind>_<first>_<last>[_a|_b]``; ``kind`` 0 speech, 1 conversation, ..."""

    speaker: int
    person: str
    kind: int
    first: int
    last: int
    half: str | None = None

    @classmethod
    def parse(cls, stem: str) -> BeatName:
        match = _NAME.match(stem)
        if not match:
            raise ValueError(f"{stem!r} is not a BEAT file name '<speaker>_<name>_<type>_<a>_<b>' "
                             "(e.g. '2_scott_0_1_1', optionally ending in _a or _b)")
        speaker, person, kind, first, last, half = match.groups()
        if int(first) > int(last):
            raise ValueError(f"{stem!r}: take range {first}..{last} is reversed")
        return cls(int(speaker), person, int(kind), int(first), int(last), half)

    @property
    def speaker_index(self) -> int:
        return self.speaker - 1

    @property
    def split(self) -> Split:
        return split_of(self.speaker, self.kind, self.first, self.last, self.half)

    @property
    def time_offset(self) -> float:
        """Seconds added to frame times when reading TextGrid/emotion/semantic (the ``_b`` half rule)."""
        return half_offset(self.kind, self.half)


@dataclass(frozen=True)
class BeatFile:
    """One take: its parsed name and the path of each modality (bvh, audio, face, words, emotion, semantic)."""

    stem: str
    name: BeatName
    paths: dict[str, Path]


def discover(root: Path, speakers: list[int]) -> tuple[list[BeatFile], dict[str, str]]:
    """Takes of ``speakers`` under ``root`` sorted by (speaker, type, take) -> (files, {stem: problem})."""
    root = Path(root)
    files, problems = [], {}
    for speaker in speakers:
        folder = root / str(speaker)
        if not folder.is_dir():
            raise FileNotFoundError(f"{folder}: no folder for speaker {speaker} (expected <root>/<speaker id>/)")
        for bvh in sorted(folder.glob("*.bvh")):
            try:
                name = BeatName.parse(bvh.stem)
                if name.speaker != speaker:
                    raise ValueError(f"file of speaker {name.speaker} inside the folder of speaker {speaker}")
                split_of(name.speaker, name.kind, name.first, name.last, name.half)  # takes outside the table
            except ValueError as error:
                problems[bvh.stem] = f"{bvh}: {error}"
                continue
            paths = {"bvh": bvh} | {k: bvh.with_suffix(ext) for k, ext in COMPANIONS.items()}
            audio = [bvh.with_suffix(ext) for ext in AUDIO_EXTENSIONS if bvh.with_suffix(ext).is_file()]
            missing = [p.name for p in paths.values() if not p.is_file()] + ([] if audio else [f"{bvh.stem}.wav"])
            if missing:
                problems[bvh.stem] = f"{bvh}: missing companion file(s) {missing}"
                continue
            files.append(BeatFile(bvh.stem, name, paths | {"audio": audio[0]}))
    files.sort(key=lambda f: (f.name.speaker, f.name.kind, f.name.first, f.name.half or ""))
    return files, problems


def read_beat_pose(path: Path, fps: float = POSE_FPS, source_fps: float | None = None) -> tuple[np.ndarray, BvhMotion]:
    """BEAT BVH -> (pose (N, 141) float64 degrees, the kept rows as a ``BvhMotion``) at ``fps``.

    Rows are BEAT's: file lines ``i % every == 0``, ``every`` = file rate / ``fps`` (must be whole, e.g. 120 -> 15:
    8; a 15 fps export: 1). ``source_fps`` (BEAT's 120) also requires that file rate. The 141 values are the
    rotation channels of ``BEAT141_JOINTS``, picked by joint name. Errors name ``path``.
    """
    with open(path, "rb") as handle:
        lines = (raw.decode("utf-8", errors="replace").rstrip("\r\n") for raw in handle)
        _, _, frame_time, _ = parse_hierarchy(lines, str(path))
    if source_fps is not None and abs(frame_time * source_fps - 1.0) > 1e-3:
        raise ValueError(f"{path}: Frame Time {frame_time:.6g} s; BEAT motion is {source_fps} fps "
                         f"(Frame Time {1 / source_fps:.6g} s)")
    every = round(1.0 / (fps * frame_time)) if frame_time > 0 else 0
    if every < 1 or abs(every * frame_time * fps - 1.0) > 1e-3:
        raise ValueError(f"{path}: Frame Time {frame_time} s is not a whole multiple of 1/{fps} s")
    motion = read_bvh(path, every=every, offset="beat")
    try:
        columns = motion.skeleton.rotation_columns(BEAT141_JOINTS)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None
    return motion.motion[:, columns], motion


def _read_pose(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """BVH -> (pose (N, 141) float32 degrees, positions (N, 47, 3) float32 cm) at 15 fps from 120 fps motion."""
    pose, motion = read_beat_pose(path, source_fps=MOTION_FPS)
    try:
        positions = joint_positions(motion, joints=BEAT141_JOINTS, root_translation=False)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None
    return pose.astype(np.float32), np.asarray(positions, dtype=np.float32)


def _trim_seconds(file: BeatFile, pose_frames: int, samples: int, face_frames_60: int) -> int:
    """BEAT's whole-second length; warns when the modalities' durations disagree."""
    durations = {"bvh": pose_frames / POSE_FPS, "audio": samples / AUDIO_RATE,
                 "face": face_frames_60 / annotations.FACE_FPS}
    seconds = min(pose_frames // POSE_FPS, samples // AUDIO_RATE, -(-face_frames_60 // FACE_EVERY) // POSE_FPS)
    found = ", ".join(f"{k} {v:.2f} s" for k, v in durations.items())
    if seconds < 1:
        raise ValueError(f"{file.paths['bvh'].parent / file.stem}: shorter than one second after aligning "
                         f"the modalities ({found})")
    if max(durations.values()) - min(durations.values()) > DURATION_TOLERANCE_S:
        warnings.warn(f"{file.stem}: modality durations differ ({found}); trimmed to {seconds} s as BEAT does",
                      stacklevel=3)
    return seconds


def preprocess(file: BeatFile, audio_encoder: AudioEncoder) -> dict[str, np.ndarray]:
    """One take -> the arrays of the module table; ValueError naming the file on any bad input."""
    pose, positions = _read_pose(file.paths["bvh"])
    face = annotations.read_face_json(file.paths["face"])
    audio = load_wave(file.paths["audio"], AUDIO_RATE)
    seconds = _trim_seconds(file, len(pose), len(audio), len(face.weights))
    n = seconds * POSE_FPS
    times = np.arange(n) / POSE_FPS + file.name.time_offset
    words = annotations.read_textgrid_words(file.paths["words"])
    emotion = annotations.read_emotion_csv(file.paths["emotion"])
    semantic = annotations.read_semantic_txt(file.paths["semantic"])
    audio = audio[: seconds * AUDIO_RATE]
    features = audio_encoder.frames(audio, n, file.paths["audio"])
    return {
        "pose": pose[:n], "positions": positions[:n],
        "face": face.weights[::FACE_EVERY][:n], "face_names": np.array(face.names, dtype=str),
        "audio": audio, "audio_features": features,
        "transcript": np.array(words.labels.tolist(), dtype=str),
        "word_interval": annotations.first_containing(words.starts, words.ends, times).astype(np.int32),
        "emotion": annotations.frame_values(emotion, times, 0, np.int64),
        "semantic": annotations.frame_values(semantic, times, 0.0, np.float32),
        "speaker": np.array(file.name.speaker_index, dtype=np.int64),
    }
