"""Face JSON, TextGrid (long/short), emotion CSV and semantic TXT readers, and the per-frame interval lookup."""
import json

import numpy as np
import pytest
from beat_fixture_files import FACE_NAMES, WORDS, textgrid_long, textgrid_short

from hipkit.data.annotations import (
    face_names_for, first_containing, frame_values, read_emotion_csv, read_face_json, read_semantic_txt,
    read_textgrid_words,
)


@pytest.mark.parametrize("writer", [textgrid_long, textgrid_short])
def test_textgrid_formats_give_the_word_intervals(tmp_path, writer):
    path = tmp_path / "a.TextGrid"
    path.write_text(writer(WORDS, 2.5))
    tier = read_textgrid_words(path)
    assert tier.starts.tolist() == [w[0] for w in WORDS]
    assert tier.ends.tolist() == [w[1] for w in WORDS]
    assert tier.labels.tolist() == [w[2] for w in WORDS]


def test_textgrid_prefers_the_tier_named_words(tmp_path):
    text = textgrid_long([(0, 1, "phone")], 1, tier="phones").replace("size = 1\nitem []:", "size = 2\nitem []:")
    words_tier = textgrid_long([(0, 0.5, "yes"), (0.5, 1, "no")], 1).split("item []:\n")[1].replace("[1]", "[2]")
    path = tmp_path / "b.TextGrid"
    path.write_text(text + words_tier)
    assert read_textgrid_words(path).labels.tolist() == ["yes", "no"]


def test_textgrid_falls_back_to_tier_0_and_unescapes_quotes(tmp_path):
    path = tmp_path / "c.TextGrid"
    path.write_text(textgrid_short([(0, 1, 'say ""hi""'), (1, 2, "12")], 2, tier="transcript"))
    with pytest.warns(UserWarning, match=r"c\.TextGrid: no IntervalTier named 'words'; reading tier 0 \('transcript"):
        assert read_textgrid_words(path).labels.tolist() == ['say "hi"', "12"]


def test_textgrid_point_tier_before_words_is_skipped(tmp_path):
    path = tmp_path / "d.TextGrid"
    path.write_text(textgrid_long([(0, 2, "ok")], 2, extra_point_tier=True))
    assert read_textgrid_words(path).labels.tolist() == ["ok"]


def test_textgrid_without_word_tier_names_the_file(tmp_path):
    path = tmp_path / "e.TextGrid"
    only_points = textgrid_long([], 2, extra_point_tier=True).split("    item [2]:")[0].replace("size = 2", "size = 1")
    path.write_text(only_points)
    with pytest.raises(ValueError, match=r"e\.TextGrid: no word tier.*beats"):
        read_textgrid_words(path)


def test_not_a_textgrid_is_rejected(tmp_path):
    path = tmp_path / "f.TextGrid"
    path.write_text("hello world 1 2 3")
    with pytest.raises(ValueError, match="f.TextGrid.*ooTextFile"):
        read_textgrid_words(path)


def test_first_containing_uses_closed_intervals_and_the_first_match():
    starts, ends = np.array([0.0, 1.0, 0.5]), np.array([1.0, 2.0, 3.0])
    times = np.array([-0.1, 0.0, 1.0, 1.5, 2.5, 3.0, 3.1])
    assert first_containing(starts, ends, times).tolist() == [-1, 0, 0, 1, 2, 2, -1]


def _face(path, names, frames):
    path.write_text(json.dumps({"names": names, "frames": [{"time": k / 60, "weights": w} for k, w in
                                                           enumerate(frames)]}))
    return path


def test_face_json_selects_51_by_name_wherever_tongue_out_is(tmp_path):
    names = FACE_NAMES[:10] + ["tongueOut"] + FACE_NAMES[10:51]
    weights = np.arange(3 * 52, dtype=float).reshape(3, 52) / 1000
    track = read_face_json(_face(tmp_path / "f.json", names, weights.tolist()))
    kept = face_names_for(track.names, 51)
    assert "tongueOut" not in kept and len(kept) == 51
    np.testing.assert_allclose(track.select(kept), np.delete(weights, 10, axis=1), rtol=1e-6)
    assert face_names_for(track.names, 52) == names
    with pytest.raises(ValueError, match="face_dims=50"):
        face_names_for(track.names, 50)


def test_face_json_frame_of_wrong_width_names_file_and_frame(tmp_path):
    frames = [[0.1] * 52] * 3 + [[0.1] * 51]
    with pytest.raises(ValueError, match=r"g\.json: frame 3 has 51 weights, expected 52"):
        read_face_json(_face(tmp_path / "g.json", FACE_NAMES, frames))


def test_face_json_nan_is_rejected(tmp_path):
    frames = [[0.1] * 52, [0.1] * 51 + [float("nan")]]
    with pytest.raises(ValueError, match=r"h\.json: face weights contain 1 NaN/inf value\(s\), first at index \[1, 51\]"):
        read_face_json(_face(tmp_path / "h.json", FACE_NAMES, frames))


def test_emotion_and_semantic_frame_values(tmp_path):
    emo = tmp_path / "e.csv"
    emo.write_text("a,0.0,1.0,1.0,2\n\nb,1.0,2.0,1.0,5\n")
    sem = tmp_path / "s.txt"
    sem.write_text("08_metaphoric_l\t0.5\t1.5\t1.0\t0.8\tlove you\n01_beat  1.5  1.6  0.1  0.2\n")
    times = np.arange(8) / 4  # 0, .25, ..., 1.75
    assert frame_values(read_emotion_csv(emo), times, 0, np.int64).tolist() == [2, 2, 2, 2, 2, 5, 5, 5]
    expected = [0.0, 0.0, 0.8, 0.8, 0.8, 0.8, 0.8, 0.0]
    np.testing.assert_allclose(frame_values(read_semantic_txt(sem), times, 0.0, np.float32), expected)


@pytest.mark.parametrize("score, problem", [("9", "integer class 0..7"), ("2.5", "integer class"), ("x", "x")])
def test_bad_emotion_score_names_file_and_line(tmp_path, score, problem):
    path = tmp_path / "e.csv"
    path.write_text(f"a,0,1,1,2\nb,1,2,1,{score}\n")
    with pytest.raises(ValueError, match=rf"e\.csv:2: .*{problem}"):
        read_emotion_csv(path)


@pytest.mark.parametrize("line, problem", [("a\t0\t1\t1\t1.5", r"in \[0, 1\]"), ("a\t0\t1\t1\tnan", r"in \[0, 1\]"),
                                           ("a\t0\tinf\t1\t0.5", "finite"), ("a\t0\t1", "expected")])
def test_bad_semantic_line_names_file_and_line(tmp_path, line, problem):
    path = tmp_path / "s.txt"
    path.write_text(f"{line}\n")
    with pytest.raises(ValueError, match=rf"s\.txt:1: .*{problem}"):
        read_semantic_txt(path)
