import numpy as np
import pytest

from hipkit.generation.chunking import Crossfade, chunk_spans


@pytest.mark.parametrize("frames, chunk, overlap, align", [(100, 30, 6, 3), (31, 30, 6, 3), (9001, 900, 60, 3),
                                                          (50, 10, 0, 1), (47, 12, 5, 1)])
def test_spans_cover_every_frame_overlap_and_stay_aligned(frames, chunk, overlap, align):
    spans = chunk_spans(frames, chunk, overlap, align)
    assert spans[0][0] == 0 and spans[-1][1] == frames
    assert all(end - start <= chunk for start, end in spans)
    assert all(start % align == 0 for start, _ in spans)
    for (_, previous_end), (start, _) in zip(spans, spans[1:]):
        assert previous_end - start >= overlap and start < previous_end or (overlap == 0 and start == previous_end)


def test_spans_by_hand():
    assert chunk_spans(100, 30, 6, 3) == [(0, 30), (24, 54), (48, 78), (72, 100)]
    assert chunk_spans(30, 30, 6, 3) == [(0, 30)]
    assert chunk_spans(31, 30, 6, 3) == [(0, 30), (3, 31)]  # the last span moved back to (nearly) full length


def test_bad_span_settings():
    with pytest.raises(ValueError, match="chunk - overlap >= align"):
        chunk_spans(100, 10, 10)
    with pytest.raises(ValueError, match="n_frames must be >= 1"):
        chunk_spans(0, 10, 2)


def test_crossfade_weights_by_hand():
    fade = Crossfade(6, 1)
    fade.add(0, np.zeros((4, 1)))
    fade.add(1, np.full((5, 1), 4.0))  # 3 shared frames: weights 1/4, 2/4, 3/4 of the new chunk
    np.testing.assert_allclose(fade.out[:, 0], [0, 1, 2, 3, 4, 4])


def test_crossfade_keeps_a_common_signal_exactly():
    signal = np.sin(np.arange(100.0))[:, None] * [1.0, -2.0]
    fade = Crossfade(100, 2)
    for start, end in chunk_spans(100, 30, 9, 3):
        fade.add(start, signal[start:end])
    np.testing.assert_allclose(fade.out, signal, atol=1e-6)


def test_crossfade_rejects_gaps():
    fade = Crossfade(10, 1)
    fade.add(0, np.zeros((4, 1)))
    with pytest.raises(ValueError, match="must overlap or touch"):
        fade.add(5, np.zeros((3, 1)))
