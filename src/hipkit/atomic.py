"""Atomic file writes: ``with atomic_path(path) as temp:`` write ``temp``; it replaces ``path`` only on success.

The temp file lies in ``path``'s folder (so ``os.replace`` is atomic), is made readable like a normal file
(mode 0o644) before the replace, and is deleted when the block raises: a reader sees the old file or the whole
new one, never a partial one. A process killed inside the block (kill -9, power loss) leaves its temp file behind:
``remove_leftovers(folder)`` deletes those of a folder (``.<name>.<random>.tmp``), for a rerun to call first.
"""
from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator


@contextmanager
def atomic_path(path: str | os.PathLike, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temp path in ``path``'s folder; on normal exit ``os.replace`` it onto ``path``, else delete it.

    ``suffix`` lets tools that pick a format from the file name (ffmpeg, matplotlib) see the right extension.
    The parent folder is created if missing.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(handle)
    try:
        yield Path(temp)
        os.chmod(temp, 0o644)
        os.replace(temp, path)
    except BaseException:
        Path(temp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` atomically as UTF-8 with ``\\n`` line ends."""
    with atomic_path(path) as temp:
        temp.write_text(text, encoding="utf-8", newline="\n")


def remove_leftovers(folder: str | os.PathLike) -> None:
    """Delete the temp files that ``atomic_path`` (default suffix) left in ``folder`` when its process was killed."""
    for temp in Path(folder).glob(".*.tmp"):
        if temp.is_file():
            temp.unlink(missing_ok=True)
