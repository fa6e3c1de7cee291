"""Content-addressed preprocessing cache: one ``.npz`` per take, keyed by its sources and the settings.

Layout: ``<cache_dir>/beat-<settings key>/`` holds ``settings.json``, ``<stem>-<source key>.npz`` per take and
``manifest.json``.

- settings key = SHA-256 of the canonical JSON of every preprocessing setting (cache format version, frame rates,
  ``audio_encoder.settings()``, ...): a changed setting gives a new folder, never a silently reused one.
- source key = SHA-256 over (modality, absolute path, size, mtime in ns) of the take's source files. Metadata, not
  content: hashing gigabytes of BVH/WAV on every run would cost minutes; an edited file changes its mtime. A file
  touched without changes, or a moved corpus, is preprocessed again (safe); an edit that keeps size and mtime is
  not noticed. Entries of older versions of a take stay in the folder (delete the folder to clean up).
- Entries are written to a temp file in the same folder and ``os.replace``d: an interrupted run leaves either a
  whole entry or none, and the next run reuses the whole ones (resume). ``manifest.json`` (entries + skipped files)
  is written last, also atomically.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Callable

import numpy as np

from hipkit.atomic import atomic_path, atomic_write_text

CACHE_FORMAT = 1


def _digest(value) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True, default=str).encode()).hexdigest()[:16]


def source_key(paths: dict[str, Path]) -> str:
    """Hash of (modality, absolute path, size, mtime_ns) of each source file."""
    rows = []
    for kind, path in sorted(paths.items()):
        stat = Path(path).stat()
        rows.append([kind, str(Path(path).resolve()), stat.st_size, stat.st_mtime_ns])
    return _digest(rows)


def _write_json(path: Path, value) -> None:
    atomic_write_text(path, json.dumps(value, indent=1, sort_keys=True, default=str))


class PreprocessCache:
    """The cache folder for one set of preprocessing ``settings`` (JSON-serialisable dict)."""

    def __init__(self, cache_dir: Path, settings: dict) -> None:
        self.settings = {"cache_format": CACHE_FORMAT} | settings
        self.key = _digest(self.settings)
        self.dir = Path(cache_dir) / f"beat-{self.key}"
        self.dir.mkdir(parents=True, exist_ok=True)
        settings_file = self.dir / "settings.json"
        if not settings_file.is_file():
            _write_json(settings_file, self.settings)

    def entry_path(self, stem: str, paths: dict[str, Path]) -> Path:
        return self.dir / f"{stem}-{source_key(paths)}.npz"

    def get_or_build(self, stem: str, paths: dict[str, Path],
                     build: Callable[[], dict[str, np.ndarray]]) -> tuple[Path, bool]:
        """(entry path, built now?): reuse a whole entry, else ``build()`` and write it atomically."""
        path = self.entry_path(stem, paths)
        if path.is_file():
            return path, False
        arrays = build()
        with atomic_path(path) as temp, open(temp, "wb") as handle:
            np.savez(handle, **arrays)
        return path, True

    @staticmethod
    def load(path: Path) -> dict[str, np.ndarray]:
        """All arrays of an entry (no pickles)."""
        try:
            with np.load(path, allow_pickle=False) as data:
                return {k: data[k] for k in data.files}
        except (OSError, ValueError) as error:
            raise ValueError(f"{path}: unreadable cache entry ({error}); delete it to rebuild") from None

    def write_manifest(self, entries: list[dict], skipped: dict[str, str]) -> Path:
        """Write ``manifest.json`` (settings, entries, skipped files) last, atomically."""
        path = self.dir / "manifest.json"
        _write_json(path, {"settings": self.settings, "entries": entries, "skipped": skipped})
        return path
