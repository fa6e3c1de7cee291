"""hipkit.atomic: the whole new file or the old one, never a partial one or a leftover temp."""
import stat

import pytest

from hipkit.atomic import atomic_path, atomic_write_text


def test_success_replaces_the_file_with_a_readable_one(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with atomic_path(target, suffix=".png") as temp:
        assert temp.parent == tmp_path and temp.name.startswith(".out.txt.") and temp.suffix == ".png"
        assert target.read_text() == "old"  # not replaced before the block ends
        temp.write_text("new")
    assert target.read_text() == "new"
    assert stat.S_IMODE(target.stat().st_mode) == 0o644
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_error_keeps_the_old_file_and_removes_the_temp(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError, match="disk full"), atomic_path(target) as temp:
        temp.write_text("partial")
        raise RuntimeError("disk full")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_write_text_is_utf8_with_unix_line_ends_and_creates_the_folder(tmp_path):
    target = tmp_path / "new" / "folder" / "words.txt"
    atomic_write_text(target, "grüße\nzwei\n")
    assert target.read_bytes() == "grüße\nzwei\n".encode("utf-8")
