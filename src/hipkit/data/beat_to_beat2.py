"""``beat_to_beat2``: write a BEAT v1-format corpus (the embedded one, or BEAT v0.2.1) in BEAT2's on-disk format.

Out: ``smplxflame_30/<stem>.npz`` (betas (300,) zeros, poses (T, 165) axis-angle, expressions (T, 100), trans
(T, 3) metres, mocap_frame_rate 30), ``wave16k/<stem>.wav``, ``textgrid/<stem>.TextGrid``, ``sem/<stem>.txt``,
``emo/<stem>.csv``, ``train_test_split.csv`` (BEAT v1's split of each take) and the source's ``word_vectors.vec``
when it has one, so that ``Beat2DataModule`` and every BEAT2 recipe run on a fresh machine.

Retargeting (hipkit's own; BEAT has no SMPL-X release): BEAT's BVH and SMPL-X share the frame (y up, facing +z,
the character's left at +x) and a rest pose whose joints carry no rotation, so a BEAT joint's local rotation is the
corresponding SMPL-X joint's (``JOINT_MAP``); where SMPL-X has one joint for several of BEAT's (Spine2 + Spine3,
Neck1 + Head, a finger's metacarpal + its first phalanx, ForeFoot + ToeBase), their rotations are composed in
chain order. Jaw and eyes stay at rest. ``trans`` = Hips' position channels in metres. The motion keeps every 4th
of BEAT's 120 fps rows (from BEAT's line phase), the face every 2nd of its 60 fps frames; the face's C blendshape
weights fill expressions ``0 .. C - 1`` (the rest 0): a stand-in carrying the corpus' face channels, not FLAME
expression semantics. Annotations are copied. Takes with BEAT's ``_b`` time offset are refused (their annotation
times would need shifting). Every file is written atomically; complete takes of the same source are kept.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import soundfile as sf
import torch

from hipkit.atomic import atomic_path, atomic_write_text
from hipkit.data import annotations
from hipkit.data.beat import AUDIO_RATE, BeatFile, discover
from hipkit.data.bvh import read_bvh
from hipkit.data.kinematics import local_rotations
from hipkit.data.rotations import matrix_to_axis_angle
from hipkit.data.synth import MANIFEST, WORD_VECTORS
from hipkit.data.smplx_layout import NUM_SMPLX_JOINTS, SMPLX_JOINTS
from hipkit.data.wav import load_wave

BEAT_MOTION_FPS, BEAT2_FPS = 120, 30
SOURCE_FILE = "converted_from.json"  # in a converted folder: what it was converted from (``source_of``)

_SIDE = {"left": "Left", "right": "Right"}
_FINGERS = {"index": "Index", "middle": "Middle", "pinky": "Pinky", "ring": "Ring", "thumb": "Thumb"}


def _joint_map() -> dict[str, tuple[str, ...]]:
    """SMPL-X joint -> the BEAT joints whose local rotations compose into it (chain order)."""
    mapping = {"pelvis": ("Hips",), "spine1": ("Spine",), "spine2": ("Spine1",), "spine3": ("Spine2", "Spine3"),
               "neck": ("Neck",), "head": ("Neck1", "Head")}
    for side, beat in _SIDE.items():
        mapping |= {f"{side}_hip": (f"{beat}UpLeg",), f"{side}_knee": (f"{beat}Leg",),
                    f"{side}_ankle": (f"{beat}Foot",), f"{side}_foot": (f"{beat}ForeFoot", f"{beat}ToeBase"),
                    f"{side}_collar": (f"{beat}Shoulder",), f"{side}_shoulder": (f"{beat}Arm",),
                    f"{side}_elbow": (f"{beat}ForeArm",), f"{side}_wrist": (f"{beat}Hand",)}
        for finger, name in _FINGERS.items():
            hand = f"{beat}Hand{name}"
            # Index, Ring and Pinky have a metacarpal joint (no number) that SMPL-X folds into the first phalanx.
            first = (f"{hand}1",) if name in ("Middle", "Thumb") else (hand, f"{hand}1")
            mapping |= {f"{side}_{finger}1": first, f"{side}_{finger}2": (f"{hand}2",),
                        f"{side}_{finger}3": (f"{hand}3",)}
    return mapping


JOINT_MAP: dict[str, tuple[str, ...]] = _joint_map()  # jaw and eyes absent: at rest


def smplx_poses(rotations: np.ndarray, names: list[str]) -> np.ndarray:
    """BEAT local rotations (F, J, 3, 3) of joints ``names`` -> SMPL-X axis-angle poses (F, 165) float32."""
    index = {name: i for i, name in enumerate(names)}
    missing = sorted({b for beat in JOINT_MAP.values() for b in beat} - set(index))
    if missing:
        raise ValueError(f"the BVH lacks BEAT joints {missing} needed for SMPL-X")
    out = np.tile(np.eye(3), (len(rotations), NUM_SMPLX_JOINTS, 1, 1))
    for j, name in enumerate(SMPLX_JOINTS):
        for beat in JOINT_MAP.get(name, ()):
            out[:, j] = out[:, j] @ rotations[:, index[beat]]
    return matrix_to_axis_angle(torch.from_numpy(out)).reshape(len(rotations), -1).numpy().astype(np.float32)


def convert_take(file: BeatFile, out: Path) -> None:
    """Write one BEAT take's BEAT2 files under ``out`` (wav, TextGrid, sem, emo, then the npz last: a take whose npz
    exists is complete); errors name the file."""
    if file.name.time_offset:
        raise ValueError(f"{file.paths['bvh']}: takes with BEAT's _b time offset are not converted")
    every = BEAT_MOTION_FPS // BEAT2_FPS
    bvh = read_bvh(file.paths["bvh"], every=every, offset="beat")
    if abs(bvh.frame_time * BEAT2_FPS - 1) > 1e-6:
        raise ValueError(f"{file.paths['bvh']}: motion must be {BEAT_MOTION_FPS} fps (file frame time "
                         f"{bvh.frame_time / every:.6f} s)")
    poses = smplx_poses(local_rotations(bvh), bvh.skeleton.names)
    root_channels = bvh.skeleton.channels[0]  # the root's channels come first in a row
    trans = np.zeros((len(poses), 3), dtype=np.float32)
    if all(f"{axis}position" in root_channels for axis in "XYZ"):
        trans = bvh.motion[:, [root_channels.index(f"{axis}position") for axis in "XYZ"]] / 100.0  # cm -> m
    face = annotations.read_face_json(file.paths["face"])
    weights = face.weights[:: annotations.FACE_FPS // BEAT2_FPS][: len(poses)]
    frames = min(len(poses), len(weights))
    expressions = np.zeros((frames, 100), dtype=np.float32)
    expressions[:, : min(100, weights.shape[1])] = weights[:frames, :100]
    with atomic_path(out / "wave16k" / f"{file.stem}.wav") as temp:
        sf.write(temp, load_wave(file.paths["audio"], AUDIO_RATE), AUDIO_RATE, subtype="FLOAT", format="WAV")
    for kind, folder, suffix in (("words", "textgrid", ".TextGrid"), ("semantic", "sem", ".txt"),
                                 ("emotion", "emo", ".csv")):
        with atomic_path(out / folder / f"{file.stem}{suffix}") as temp:
            shutil.copyfile(file.paths[kind], temp)
    with atomic_path(out / "smplxflame_30" / f"{file.stem}.npz") as temp, open(temp, "wb") as handle:
        np.savez(handle, betas=np.zeros(300, dtype=np.float32), poses=poses[:frames], expressions=expressions,
                 trans=np.asarray(trans, dtype=np.float32)[:frames], mocap_frame_rate=np.array(BEAT2_FPS),
                 model=np.array("smplx2020"), gender=np.array("neutral"))


def source_of(beat_root: Path) -> dict:
    """What a conversion of ``beat_root`` is made from: the folder and, for the embedded corpus, its manifest."""
    manifest = Path(beat_root) / MANIFEST
    return {"source": str(Path(beat_root).resolve()),
            "manifest": json.loads(manifest.read_text(encoding="utf-8")) if manifest.is_file() else None}


def beat_to_beat2(beat_root: Path, out: Path, speakers: list[int]) -> Path:
    """Convert the takes of ``speakers`` under ``beat_root`` into a BEAT2-format folder ``out``; returns ``out``.

    Takes whose npz already exists are kept (an interrupted conversion resumes) unless ``out``'s ``SOURCE_FILE``
    names another source (e.g. the embedded corpus regenerated by a newer hipkit): then every take is converted
    again. ``SOURCE_FILE`` and ``train_test_split.csv`` are written last.
    """
    files, problems = discover(Path(beat_root), list(speakers))
    if problems:
        raise ValueError(f"{next(iter(problems.values()))} (the BEAT corpus to convert has bad files)")
    out, source = Path(out), source_of(beat_root)
    marker = out / SOURCE_FILE
    stale = marker.is_file() and json.loads(marker.read_text(encoding="utf-8")) != source
    for file in files:
        if stale or not (out / "smplxflame_30" / f"{file.stem}.npz").is_file():
            convert_take(file, out)
    vectors = Path(beat_root) / WORD_VECTORS  # the embedded corpus' fastText file serves the same words
    if vectors.is_file() and (stale or not (out / WORD_VECTORS).is_file()):
        with atomic_path(out / WORD_VECTORS) as temp:
            shutil.copyfile(vectors, temp)
    atomic_write_text(marker, json.dumps(source, indent=1) + "\n")
    atomic_write_text(out / "train_test_split.csv",
                      "id,type\n" + "".join(f"{f.stem},{f.name.split}\n" for f in files))
    return out
