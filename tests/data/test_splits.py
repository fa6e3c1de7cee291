"""BEAT's split rule against the table of docs/FORMATS.md 5.2, every take index."""
import pytest

from hipkit.data.splits import four_hour_split, half_offset, split_of


def _ranges(*spans):
    return {k for a, b in spans for k in range(a, b + 1)}


# docs/FORMATS.md 5.2, typed in from the table (not derived from the implementation's constants).
SPEECH = {
    "test": _ranges((1, 8)) | {65, 73, 81, 87, 95, 103, 111},
    "val": _ranges((57, 64)) | {72, 80, 86, 94, 102, 110, 118},
    "train": _ranges((9, 56), (66, 71), (74, 79), (82, 85), (88, 93), (96, 101), (104, 109), (112, 117)),
}
CONVERSATION = {"test": {1}, "val": {12}, "train": _ranges((2, 11))}


def test_table_covers_every_take_once():
    assert sorted(k for s in SPEECH.values() for k in s) == list(range(1, 119))
    assert sorted(k for s in CONVERSATION.values() for k in s) == list(range(1, 13))


@pytest.mark.parametrize("speaker", [1, 2, 3, 4, 6, 7, 8, 9, 11, 21])
def test_four_hour_speakers_follow_the_table(speaker):
    for kind, table in ((0, SPEECH), (1, CONVERSATION)):
        for split, takes in table.items():
            for take in takes:
                assert split_of(speaker, kind, take, take) == split, (speaker, kind, take)
    files = {s: len(SPEECH[s]) + len(CONVERSATION[s]) for s in SPEECH}
    assert files == {"test": 16, "val": 16, "train": 98}


@pytest.mark.parametrize("kind, take", [(0, 0), (0, 119), (1, 13), (2, 1)])
def test_takes_outside_the_table_are_rejected(kind, take):
    with pytest.raises(ValueError, match=f"type {kind} take {take}"):
        four_hour_split(kind, take)


def test_multi_take_names_must_stay_in_one_split():
    assert split_of(2, 0, 9, 56) == "train"
    with pytest.raises(ValueError, match="span several splits"):
        split_of(2, 0, 1, 9)


def test_one_hour_speakers_use_the_half_suffix():
    assert split_of(5, 0, 3, 3, "a") == "test"
    assert split_of(5, 0, 3, 3, "b") == "val"
    assert split_of(5, 1, 3, 3) == "train"
    with pytest.raises(ValueError, match="4-hour speaker"):
        split_of(2, 0, 3, 3, "b")


def test_half_offsets_are_30_s_speech_and_300_s_conversation():
    assert half_offset(0, "b") == 30.0
    assert half_offset(1, "b") == 300.0
    assert half_offset(0, "a") == half_offset(1, None) == 0.0
