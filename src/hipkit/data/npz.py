"""Opening a user's ``.npz`` archive (BEAT2 motion, SMPL-X model files) with errors that name the file."""
from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np


def open_npz(path: Path, expected: str) -> np.lib.npyio.NpzFile:
    """The archive at ``path`` (no pickles), to be used as a context manager; ``expected`` says what it should be
    in the error when it is unreadable or a single ``.npy`` array."""
    try:
        npz = np.load(path, allow_pickle=False)
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as error:
        raise ValueError(f"{path}: cannot read as npz ({error}); expected {expected}") from error
    if not isinstance(npz, np.lib.npyio.NpzFile):
        raise ValueError(f"{path}: a single .npy array, expected {expected}")
    return npz
