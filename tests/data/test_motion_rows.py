"""The motion-row parser converts exactly like float() and counts values on every row, with both engines."""
import numpy as np
import pytest

from hipkit.data.motion_rows import RowValueError, parse_rows

TOKENS = ["0", "-0.000000", "12.5", "+3", ".5", "5.", "-179.999999", "1e-3", "-2.5E+02", "123456789.1234567",
          "0.1234567890123456789", "nan", "inf", "7"]


def test_values_equal_python_float(engine):
    rng = np.random.default_rng(0)
    rows = [" \t".join(rng.permutation(TOKENS)) for _ in range(12)]
    rows += ["\t".join(f"{v:.6f}" for v in rng.normal(0, 100, len(TOKENS))) + "\r"]  # CRLF line end
    parsed = parse_rows("\n".join(rows).encode(), len(TOKENS), every=3, offset=1)
    expected = np.array([[float(t) for t in row.split()] for row in rows[1::3]])
    np.testing.assert_array_equal(parsed.values, expected)  # exact, NaN in the same places
    assert parsed.counts.tolist() == [len(TOKENS)] * len(rows)


def test_counts_every_row_and_reports_bad_tokens(engine):
    parsed = parse_rows(b"1 2 3\n4 5\n\n6 7 8 9", 3, every=2)
    assert parsed.counts.tolist() == [3, 2, 0, 4]
    with pytest.raises(RowValueError, match="'x1'") as caught:
        parse_rows(b"1 2 3\n4 5 6\n1 x1 3", 3)
    assert caught.value.row == 2


def test_empty_block(engine):
    parsed = parse_rows(b"", 5)
    assert parsed.values.shape == (0, 5) and parsed.counts.shape == (0,)


def test_counts_match_python_on_ragged_text(engine):
    rng = np.random.default_rng(1)
    pieces = [b" ", b"\t", b"  ", b"1.5", b"-20", b"\r", b"\n", b"7"]
    block = b"".join(rng.choice(pieces, 5000, p=[0.2, 0.1, 0.1, 0.2, 0.15, 0.02, 0.03, 0.2])).strip()
    parsed = parse_rows(block, 4)
    assert parsed.counts.tolist() == [len(line.split()) for line in block.split(b"\n")]
