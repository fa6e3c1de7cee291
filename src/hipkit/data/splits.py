"""BEAT v1 train/val/test split rules (docs/FORMATS.md §5.2).

4-hour speakers (ids 1, 2, 3, 4, 6, 7, 8, 9, 11, 21), by take index:

| split | speech takes ``0_k`` | conversation ``1_k`` |
|---|---|---|
| test | 1-8, 65, 73, 81, 87, 95, 103, 111 | 1 |
| val | 57-64, 72, 80, 86, 94, 102, 110, 118 | 12 |
| train | every other take of 1..118 | 2-11 |

1-hour speakers: a file halved at 30 s (speech) / 300 s (conversation) carries a ``_a`` (test) or ``_b`` (val)
suffix; reading its TextGrid/emotion/semantic for ``_b`` adds the 30 s / 300 s offset (``half_offset``).
**Uncertain:** the reference does not say which 1-hour files are halved, so an un-suffixed 1-hour-speaker file is
train and the suffix found in the file name decides the rest.

A file name ``<spk>_<name>_<type>_<a>_<b>`` covers takes a..b; v0.2.x names have a == b. A multi-take name is
accepted only when all its takes fall in the same split.
"""
from __future__ import annotations

from typing import Literal

Split = Literal["train", "val", "test"]
SPLITS: tuple[Split, ...] = ("train", "val", "test")
FOUR_HOUR_SPEAKERS = frozenset({1, 2, 3, 4, 6, 7, 8, 9, 11, 21})
SPEECH_TAKES, CONVERSATION_TAKES = 118, 12
_EMOTION_BLOCKS = [(65, 72), (73, 80), (81, 86), (87, 94), (95, 102), (103, 110), (111, 118)]
SPEECH_TEST = frozenset(range(1, 9)) | {first for first, _ in _EMOTION_BLOCKS}
SPEECH_VAL = frozenset(range(57, 65)) | {last for _, last in _EMOTION_BLOCKS}
HALF_OFFSET_SECONDS = {0: 30.0, 1: 300.0}  # speech, conversation


def four_hour_split(kind: int, take: int) -> Split:
    """Split of take ``take`` of type ``kind`` (0 speech, 1 conversation) for a 4-hour speaker."""
    if kind == 0 and 1 <= take <= SPEECH_TAKES:
        return "test" if take in SPEECH_TEST else "val" if take in SPEECH_VAL else "train"
    if kind == 1 and 1 <= take <= CONVERSATION_TAKES:
        return "test" if take == 1 else "val" if take == CONVERSATION_TAKES else "train"
    raise ValueError(f"no BEAT split for type {kind} take {take}: speech (type 0) takes are 1..{SPEECH_TAKES}, "
                     f"conversation (type 1) takes 1..{CONVERSATION_TAKES}")


def split_of(speaker: int, kind: int, first: int, last: int, half: str | None = None) -> Split:
    """Split of the file covering takes ``first..last`` (``half`` = "a"/"b" for halved 1-hour files)."""
    if speaker not in FOUR_HOUR_SPEAKERS:
        return {"a": "test", "b": "val", None: "train"}[half]
    if half is not None:
        raise ValueError(f"speaker {speaker} is a 4-hour speaker; its files are not halved (got suffix _{half})")
    splits = {four_hour_split(kind, take) for take in range(first, last + 1)}
    if len(splits) != 1:
        raise ValueError(f"takes {first}..{last} of type {kind} span several splits {sorted(splits)}")
    return splits.pop()


def half_offset(kind: int, half: str | None) -> float:
    """Seconds added to frame times when reading annotations of a ``_b`` half (30 speech, 300 conversation)."""
    if half != "b":
        return 0.0
    if kind not in HALF_OFFSET_SECONDS:
        raise ValueError(f"halved files exist for speech (0) and conversation (1) only, got type {kind}")
    return HALF_OFFSET_SECONDS[kind]
