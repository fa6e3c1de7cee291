"""BEAT2 (SMPL-X + FLAME, 30 fps) reader and windowed dataset (docs/FORMATS.md section 6).

Root layout: ``smplxflame_30/<id>.npz``, ``wave16k/<id>.wav``, ``train_test_split.csv`` (columns ``id,type``,
type in train / val / test / additional). An id listed in the CSV whose npz or wav is missing is skipped with a
warning (PantoMatrix #108: ``22_luqi_0_9_9.npz`` is listed but absent).

``Beat2Dataset`` items (T = ``length`` frames at ``fps``, S = floor(T / fps * 16000) samples):
``pose`` (T, 330) rot6d row form, ``expressions`` (T, 100), ``trans`` (T, 3) metres, ``audio`` (S,) float32,
``speaker`` () int64 = BEAT id - 1. Windows of ``length`` 64 / ``stride`` 20 at 30 fps are EMAGE's defaults.

Fidelity notes: window i starts at sample floor(start * 16000 / fps) (exact); [new] uses ``start * 533``
(int(16000 / 30)), which drifts by 0.33 samples per frame (37 ms after a minute). ``fps`` below 30 keeps every
(30 / fps)-th frame, as [new] does. Windows cover only frames that the audio also covers. The static-window filter
of BEAT v1 is not applied (EMAGE does not use it on BEAT2).
"""
from __future__ import annotations

import csv
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import soundfile as sf
import torch
from torch.utils.data import Dataset

from hipkit.data.npz import open_npz
from hipkit.data.rotations import axis_angle_to_rot6d
from hipkit.data.smplx_layout import POSE_DIM
from hipkit.data.windows import AUDIO_RATE, audio_length, audio_start, window_count

MOCAP_FPS = 30
SPLIT_TYPES = ("train", "val", "test", "additional")
_FIELDS = {"betas": (300,), "poses": (None, POSE_DIM), "expressions": (None, 100), "trans": (None, 3)}


@dataclass
class Beat2Motion:
    """One ``smplxflame_30`` file: betas (300,), poses (T, 165) axis-angle, expressions (T, 100), trans (T, 3)."""

    betas: np.ndarray
    poses: np.ndarray
    expressions: np.ndarray
    trans: np.ndarray
    mocap_frame_rate: float


def read_beat2_npz(path: str | Path) -> Beat2Motion:
    """Read and validate a BEAT2 npz; errors name the file and the field."""
    path = Path(path)
    with open_npz(path, f"an npz archive with fields {list(_FIELDS)}") as npz:
        missing = [f for f in (*_FIELDS, "mocap_frame_rate") if f not in npz.files]
        if missing:
            raise ValueError(f"{path}: missing field(s) {missing} (BEAT2 smplxflame_30 npz has {list(_FIELDS)} "
                             f"and mocap_frame_rate); found {npz.files}")
        arrays = {}
        for name in (*_FIELDS, "mocap_frame_rate"):
            try:
                arrays[name] = npz[name]
            except ValueError as error:  # object arrays need pickle, which is refused
                raise ValueError(f"{path}: field {name!r} cannot be read ({error})") from error
    frames = len(arrays["poses"]) if arrays["poses"].ndim == 2 else None
    for name, shape in _FIELDS.items():
        value = arrays[name]
        expected = tuple(frames if s is None else s for s in shape)
        if value.shape != expected or (shape[0] is None and frames == 0):
            shown = tuple("T" if s is None else s for s in shape)
            raise ValueError(f"{path}: field {name!r} has shape {value.shape}, expected {shown} with T >= 1 "
                             f"shared by poses, expressions and trans (here T = {frames})")
        if not np.issubdtype(value.dtype, np.number) or not np.isfinite(value).all():
            raise ValueError(f"{path}: field {name!r} must hold finite numbers (dtype {value.dtype})")
    rate = arrays["mocap_frame_rate"]
    if rate.size != 1 or not np.issubdtype(rate.dtype, np.number) or not rate.item() > 0:
        raise ValueError(f"{path}: field 'mocap_frame_rate' must be one positive number, got {rate!r}")
    return Beat2Motion(*(arrays[n].astype(np.float32) for n in _FIELDS), mocap_frame_rate=float(rate.item()))


def to_rot6d(poses: np.ndarray) -> np.ndarray:
    """(T, 165) axis-angle -> (T, 330) float32 rot6d (row form, joint by joint)."""
    if poses.ndim != 2 or poses.shape[1] != POSE_DIM:
        raise ValueError(f"poses must have shape (T, {POSE_DIM}), got {poses.shape}")
    return axis_angle_to_rot6d(torch.from_numpy(np.asarray(poses, dtype=np.float32))).numpy()


def read_split_csv(path: str | Path) -> dict[str, str]:
    """``train_test_split.csv`` -> {id: type}; errors name the file and line."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"BEAT2 split file {path} not found")
    with path.open(newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames is None or not {"id", "type"} <= set(reader.fieldnames):
            raise ValueError(f"{path}: header must have columns 'id,type', got {reader.fieldnames}")
        splits: dict[str, str] = {}
        for row in reader:
            name, kind = (row["id"] or "").strip(), (row["type"] or "").strip()
            if not name or kind not in SPLIT_TYPES:
                raise ValueError(f"{path}:{reader.line_num}: need an id and a type in {SPLIT_TYPES}, got {row}")
            if name in splits:
                raise ValueError(f"{path}:{reader.line_num}: id {name!r} listed twice")
            splits[name] = kind
    return splits


def speaker_of(file_id: str) -> int:
    """BEAT id (1-based) from a ``<spk>_<name>_<type>_<a>_<b>`` file id."""
    head = file_id.split("_", 1)[0]
    if not head.isdigit():
        raise ValueError(f"BEAT2 id {file_id!r} does not start with a speaker number")
    return int(head)


# BEAT's emotion of an English speech take by its number (conversations are neutral): classes in
# ``hipkit.data.annotations`` order (neutral, happiness, anger, sadness, contempt, surprise, fear, disgust).
_SPEECH_EMOTION_STARTS = (1, 65, 73, 81, 87, 95, 103, 111)


def emotion_of(file_id: str) -> int:
    """Emotion class of a ``<spk>_<name>_<type>_<a>_<b>`` take from BEAT's naming rule (type 0 = speech: takes
    1-64 neutral, 65-72 happiness, 73-80 anger, 81-86 sadness, 87-94 contempt, 95-102 surprise, 103-110 fear,
    111-118 disgust; other types neutral). EMAGE's loader reads the type from the wrong field and always gets 0
    (PantoMatrix #112)."""
    fields = file_id.split("_")
    if len(fields) < 5 or not (fields[2].isdigit() and fields[3].isdigit()):
        raise ValueError(f"BEAT2 id {file_id!r} is not '<speaker>_<name>_<type>_<first>_<last>'")
    if int(fields[2]) != 0:
        return 0
    return sum(int(fields[3]) >= start for start in _SPEECH_EMOTION_STARTS) - 1


@dataclass
class _Take:
    file_id: str
    wav: Path
    pose: np.ndarray  # (N, 165) at the dataset fps
    expressions: np.ndarray  # (N, 100)
    trans: np.ndarray  # (N, 3)


class Beat2Dataset(Dataset):
    """Windows over the BEAT2 files of one split (motion held in memory, audio read per window).

    Args:
        root: folder with ``smplxflame_30/``, ``wave16k/``, ``train_test_split.csv``.
        split: train, val, test or additional.
        speakers: BEAT speaker ids to keep (the standard benchmark is ``[2]``); None keeps all.
        length, stride: window length and stride in frames at ``fps`` (EMAGE 64 / 20 at 30 fps).
        fps: output frame rate, a divisor of 30.
    """

    def __init__(self, root: Path, split: str = "train", speakers: list[int] | None = None, length: int = 64,
                 stride: int = 20, fps: int = MOCAP_FPS) -> None:
        if split not in SPLIT_TYPES:
            raise ValueError(f"split must be one of {SPLIT_TYPES}, got {split!r}")
        if fps <= 0 or MOCAP_FPS % fps:
            raise ValueError(f"fps must divide {MOCAP_FPS}, got {fps}")
        if length < 1 or stride < 1:
            raise ValueError(f"length and stride must be >= 1, got {length}, {stride}")
        self.root, self.length, self.fps = Path(root), length, fps
        ids = [i for i, kind in read_split_csv(self.root / "train_test_split.csv").items()
               if kind == split and (speakers is None or speaker_of(i) in speakers)]
        self.takes = [take for i in sorted(ids) if (take := self._load(i)) is not None]
        rows = [(t, s * stride) for t, take in enumerate(self.takes)
                for s in range(window_count(len(take.pose), length, stride))]
        self.index = np.array(rows, dtype=np.int64).reshape(-1, 2)

    def _load(self, file_id: str) -> _Take | None:
        npz, wav = self.root / "smplxflame_30" / f"{file_id}.npz", self.root / "wave16k" / f"{file_id}.wav"
        absent = [str(p) for p in (npz, wav) if not p.is_file()]
        if absent:
            warnings.warn(f"BEAT2 id {file_id} is in train_test_split.csv but {absent} missing; skipped", stacklevel=3)
            return None
        motion = read_beat2_npz(npz)
        if round(motion.mocap_frame_rate) != MOCAP_FPS:
            raise ValueError(f"{npz}: mocap_frame_rate is {motion.mocap_frame_rate}, expected {MOCAP_FPS}")
        try:
            info = sf.info(str(wav))
        except (sf.LibsndfileError, RuntimeError) as error:
            raise ValueError(f"{wav}: cannot read audio ({error})") from None
        if info.samplerate != AUDIO_RATE:
            raise ValueError(f"{wav}: sample rate {info.samplerate}, wave16k files must be {AUDIO_RATE} Hz")
        every = MOCAP_FPS // self.fps
        frames = min(len(motion.poses[::every]), info.frames * self.fps // AUDIO_RATE)  # frames covered by audio
        keep = slice(0, frames * every, every)
        return _Take(file_id, wav, motion.poses[keep], motion.expressions[keep], motion.trans[keep])

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        take_index, start = (int(v) for v in self.index[i])
        take, stop = self.takes[take_index], start + self.length
        first = audio_start(start, self.fps)
        audio, _ = sf.read(str(take.wav), start=first, stop=first + audio_length(self.length, self.fps),
                           dtype="float32", always_2d=True)
        if not np.isfinite(audio).all():
            raise ValueError(f"{take.wav}: NaN or infinite samples in frames {start}..{stop} at {self.fps} fps")
        return {
            "pose": torch.from_numpy(to_rot6d(take.pose[start:stop])),
            "expressions": torch.from_numpy(np.ascontiguousarray(take.expressions[start:stop])),
            "trans": torch.from_numpy(np.ascontiguousarray(take.trans[start:stop])),
            "audio": torch.from_numpy(np.ascontiguousarray(audio.mean(axis=1))),
            "speaker": torch.tensor(speaker_of(take.file_id) - 1, dtype=torch.int64),
        }
