"""The controllable inputs of generation, per frame: word ids, emotion class, speaker index.

- Words from a TextGrid: BEAT's per-frame rule (``first_containing`` at frame times t / fps; blank mark -> PAD, a
  frame outside every interval -> UNK, an unknown word -> UNK), the same code path as training
  (``hipkit.data.datamodule.word_ids``).
- Words from a plain transcript: its words spread evenly over the clip, word k of K on frames
  [floor(k T / K), floor((k + 1) T / K)) (fidelity note: no forced alignment, so timing is approximate).
- No text: every frame PAD (0), what the model saw on untranscribed/silent frames.
- Emotion: one of ``EMOTIONS`` (BEAT's 8 class names), constant over the clip. Speaker: a BEAT id of the speakers
  the system was trained on; its index is id - 1 (the batch contract).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from hipkit.audio.text import PAD, Vocabulary
from hipkit.data.annotations import first_containing, read_textgrid_words
from hipkit.data.corpus_datamodule import word_ids
from hipkit.data.synth.styles import EMOTIONS


def textgrid_words(path: Path, n_frames: int, fps: float, vocab: Vocabulary) -> np.ndarray:
    """(n_frames,) int64 word ids from a TextGrid's word tier."""
    intervals = read_textgrid_words(Path(path))
    index = first_containing(intervals.starts, intervals.ends, np.arange(n_frames) / fps)
    return word_ids(intervals.labels.astype(str), index, vocab)


def transcript_words(path: Path, n_frames: int, vocab: Vocabulary) -> np.ndarray:
    """(n_frames,) int64 ids of a plain-text transcript's words, spread evenly over the frames."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"{path}: not a readable UTF-8 transcript ({error})") from None
    words = [w for w in (Vocabulary.normalize(token) for token in text.split()) if w]
    if not words:
        raise ValueError(f"{path}: the transcript holds no words")
    ids = np.array([vocab.index(word) for word in words], dtype=np.int64)
    return ids[np.arange(n_frames) * len(ids) // n_frames]


def frame_words(n_frames: int, fps: float, vocab: Vocabulary, text: Path | None = None,
                textgrid: Path | None = None) -> np.ndarray:
    """(n_frames,) int64 word ids from a TextGrid, a plain transcript, or all PAD without text."""
    if text is not None and textgrid is not None:
        raise ValueError("give a plain transcript (text) or a TextGrid (textgrid), not both")
    if textgrid is not None:
        return textgrid_words(textgrid, n_frames, fps, vocab)
    if text is not None:
        return transcript_words(text, n_frames, vocab)
    return np.full(n_frames, PAD, dtype=np.int64)


def emotion_index(name: str) -> int:
    """Class 0..7 of an emotion name (case-insensitive)."""
    lookup = {emotion.lower(): i for i, emotion in enumerate(EMOTIONS)}
    if str(name).lower() not in lookup:
        raise ValueError(f"unknown emotion {name!r}; valid emotions: {', '.join(EMOTIONS)}")
    return lookup[str(name).lower()]


def speaker_index(speaker: int | None, speaker_ids: list[int]) -> int:
    """Speaker index (BEAT id - 1) of ``speaker``, a BEAT id the system was trained on (None: the first)."""
    valid = [int(s) for s in speaker_ids]
    if speaker is None:
        return valid[0] - 1
    if int(speaker) not in valid:
        raise ValueError(f"unknown speaker {speaker}; this checkpoint was trained on BEAT speaker ids "
                         f"{', '.join(map(str, valid))}")
    return int(speaker) - 1
