import numpy as np
import pytest

from hipkit.audio.text import PAD, UNK, Vocabulary
from hipkit.data.synth.styles import EMOTIONS
from hipkit.generation.conditions import emotion_index, frame_words, speaker_index

VOCAB = Vocabulary(["hello", "world"])  # ids 4, 5

TEXTGRID = """File type = "ooTextFile"
Object class = "TextGrid"

xmin = 0
xmax = 1
tiers? <exists>
size = 1
item []:
    item [1]:
        class = "IntervalTier"
        name = "words"
        xmin = 0
        xmax = 0.5
        intervals: size = 2
        intervals [1]:
            xmin = 0
            xmax = 0.2
            text = "hello,"
        intervals [2]:
            xmin = 0.2
            xmax = 0.5
            text = ""
"""


def test_plain_transcript_is_spread_evenly(tmp_path):
    (tmp_path / "t.txt").write_text("hello, world\nHello")  # case is kept (BEAT): Hello is UNK
    words = frame_words(7, 15, VOCAB, text=tmp_path / "t.txt")
    np.testing.assert_array_equal(words, [4, 4, 4, 5, 5, UNK, UNK])  # 3 words over 7 frames: k * 3 // 7


def test_textgrid_words_follow_beat_frame_rule(tmp_path):
    (tmp_path / "w.TextGrid").write_text(TEXTGRID)
    words = frame_words(10, 10, VOCAB, textgrid=tmp_path / "w.TextGrid")
    # frame times 0.0 .. 0.9: [0, 0.2] hello (closed, first match wins), (0.2, 0.5] blank -> PAD, later -> UNK
    np.testing.assert_array_equal(words, [4, 4, 4, PAD, PAD, PAD, UNK, UNK, UNK, UNK])


def test_no_text_is_all_pad_and_both_is_an_error(tmp_path):
    np.testing.assert_array_equal(frame_words(4, 15, VOCAB), [PAD] * 4)
    with pytest.raises(ValueError, match="not both"):
        frame_words(4, 15, VOCAB, text=tmp_path / "a", textgrid=tmp_path / "b")


def test_empty_transcript(tmp_path):
    (tmp_path / "t.txt").write_text(" , . \n")
    with pytest.raises(ValueError, match="t.txt: the transcript holds no words"):
        frame_words(4, 15, VOCAB, text=tmp_path / "t.txt")


def test_emotion_and_speaker_lookups_list_the_valid_values():
    assert emotion_index("Sadness") == EMOTIONS.index("sadness") == 3
    with pytest.raises(ValueError, match="valid emotions: neutral, happiness, anger"):
        emotion_index("bored")
    assert speaker_index(None, [2, 4]) == 1 and speaker_index(4, [2, 4]) == 3
    with pytest.raises(ValueError, match="unknown speaker 3.*2, 4"):
        speaker_index(3, [2, 4])
