"""Which takes the embedded corpus holds, how long each is, and where BEAT's split rule puts them.

``plan_corpus(minutes)`` -> list of ``TakePlan``, one per file, for the speakers 2, 4, 6, 8.

- Each speaker has a fixed pool of test, val and train takes (``_POOLS``), chosen under BEAT's 4-hour-speaker split
  rule (docs/FORMATS.md 5.2, ``hipkit.data.splits.four_hour_split``) so that the test takes are first-of-block emotion
  takes / 1..8 / conversation 1, val takes last-of-block / 57..64 / conversation 12, train takes the rest.
- Files are drawn from the pools in the slot order ``TVrrrrTrrVTrrrVTrr TTTT rVTrrrVTrrr`` (T test, V val, r train):
  with the default size (22 files per speaker) that is 8 test, 3 val, 11 train per speaker (the last four test
  takes make the test split large enough for FGD's sampling noise to be small against the differences the tables
  resolve), and all 8 emotions appear in train and in test across the four speakers. Small sizes keep at least one
  file per split.
- Files per speaker = round(total seconds / (4 * 24 s)) clipped to [3, pool size]; all files of a corpus have the
  same length, total / file count, rounded to 0.25 s and at least 4 s (so ``minutes`` below ~0.8 gives 4 s files).
"""
from __future__ import annotations

from dataclasses import dataclass

from hipkit.data.splits import four_hour_split

from .styles import SPEAKERS, emotion_of_take

TARGET_FILE_SECONDS = 24.0
MIN_FILE_SECONDS = 4.0
MIN_FILES_PER_SPEAKER = 3
_SLOT_ORDER = "TVrrrrTrrVTrrrVTrr" + "TTTT" + "rVTrrrVTrrr"

# speaker -> {"T"/"V"/"r": [(kind, take), ...]} in priority order (kind 0 speech, 1 conversation).
_POOLS: dict[int, dict[str, list[tuple[int, int]]]] = {
    2: {"T": [(0, 1), (0, 65), (1, 1), (0, 73), (0, 81), (0, 87), (0, 2), (0, 95)], "V": [(0, 57), (0, 80), (1, 12)],
        "r": [(0, 9), (0, 66), (0, 96), (1, 2), (0, 82), (0, 10), (0, 104), (0, 112), (1, 3), (0, 88), (0, 74),
              (0, 11)]},
    4: {"T": [(0, 73), (0, 81), (1, 1), (0, 2), (0, 95), (0, 103), (0, 5), (0, 65)], "V": [(0, 102), (0, 58), (1, 12)],
        "r": [(0, 12), (0, 74), (0, 104), (1, 2), (0, 88), (0, 13), (0, 112), (0, 66), (1, 3), (0, 96), (0, 82),
              (0, 14)]},
    6: {"T": [(0, 87), (0, 95), (1, 1), (0, 3), (0, 103), (0, 111), (0, 6), (0, 73)], "V": [(0, 110), (0, 59), (1, 12)],
        "r": [(0, 15), (0, 82), (0, 112), (1, 2), (0, 67), (0, 16), (0, 75), (0, 89), (1, 3), (0, 97), (0, 105),
              (0, 17)]},
    8: {"T": [(0, 103), (0, 111), (1, 1), (0, 4), (0, 65), (0, 81), (0, 7), (0, 87)], "V": [(0, 118), (0, 60), (1, 12)],
        "r": [(0, 18), (0, 89), (0, 68), (1, 2), (0, 97), (0, 19), (0, 105), (0, 76), (1, 3), (0, 83), (0, 113),
              (0, 20)]},
}


@dataclass(frozen=True)
class TakePlan:
    """One file of the corpus: ``<speaker>/<stem>.*`` with stem ``<spk>_<name>_<kind>_<take>_<take>``."""

    speaker: int
    kind: int
    take: int
    duration: float  # seconds

    @property
    def name(self) -> str:
        return SPEAKERS[self.speaker]

    @property
    def stem(self) -> str:
        return f"{self.speaker}_{self.name}_{self.kind}_{self.take}_{self.take}"

    @property
    def emotion(self) -> int:
        return emotion_of_take(self.kind, self.take)

    @property
    def split(self) -> str:
        return four_hour_split(self.kind, self.take)


def files_per_speaker(minutes: float) -> int:
    """Number of files per speaker for a corpus of ``minutes`` total audio."""
    pool_size = min(sum(len(v) for v in pools.values()) for pools in _POOLS.values())
    wanted = round(minutes * 60.0 / (len(SPEAKERS) * TARGET_FILE_SECONDS))
    return max(MIN_FILES_PER_SPEAKER, min(pool_size, wanted))


def plan_corpus(minutes: float) -> list[TakePlan]:
    """Files of a corpus of about ``minutes`` total audio minutes, speaker by speaker."""
    if not minutes > 0:
        raise ValueError(f"synth: minutes must be > 0, got {minutes}")
    count = files_per_speaker(minutes)
    seconds = minutes * 60.0 / (len(SPEAKERS) * count)
    duration = max(MIN_FILE_SECONDS, round(seconds * 4) / 4)
    plans = []
    for speaker in SPEAKERS:
        pools = {slot: list(takes) for slot, takes in _POOLS[speaker].items()}
        for slot in _SLOT_ORDER[:count]:
            pool = pools[slot] if pools[slot] else next(p for p in (pools["r"], pools["V"], pools["T"]) if p)
            kind, take = pool.pop(0)
            plans.append(TakePlan(speaker, kind, take, duration))
    return plans
