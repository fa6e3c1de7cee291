"""Resuming a killed ``hipkit fit`` exactly: which checkpoint to resume from, and the random state it restores.

- ``resume_checkpoint(folder)``: ``last.ckpt`` if it loads with ``torch.load(weights_only=True)``; else (a file
  half-written by a full disk or a kill) the newest other ``*.ckpt`` of the folder that loads, with a note; else an
  error naming the file and what to do. None when the folder holds no checkpoint.
- ``RandomState``: a callback that stores the random generators of torch (CPU and CUDA), numpy and Python in every
  checkpoint (``checkpoint["hipkit_random_state"]``, tensors only, so the file still loads with
  ``weights_only=True``) and puts them back in ``on_fit_start`` of a resumed fit. Lightning restores weights,
  optimisers, schedulers and loop counters, not these generators; yet they decide every later step: the train
  loader's shuffle (``RandomSampler`` and each loader iterator draw from torch's generator), dropout, the PD's
  random window pivots, Trimodal's sampled style. ``on_fit_start`` is the last hook before the first train loader
  iterator is made (Lightning makes it in ``FitLoop.setup_data``, before ``on_train_start`` and the epoch hooks;
  the sanity check in between runs under ``isolate_rng``), and it comes after what the resumed process draws before
  (stages, ``setup``), so a fit resumed at an epoch boundary takes the uninterrupted run's steps. A checkpoint
  without the entry (written before it existed) resumes as before.
"""
from __future__ import annotations

import pickle
import random
import zipfile
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
from lightning.pytorch.callbacks import Callback

KEY = "hipkit_random_state"


def _loads(path: Path) -> str | None:
    """None if ``path`` loads as a checkpoint with ``weights_only=True``, else why not."""
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError, OSError, zipfile.BadZipFile) as error:
        return str(error).splitlines()[0][:200]
    return None if isinstance(checkpoint, dict) and "state_dict" in checkpoint else "no 'state_dict' in it"


def resume_checkpoint(folder: Path) -> Path | None:
    """The checkpoint of ``folder`` to resume from (see the module docstring); None if there is none."""
    last = folder / "last.ckpt"
    if not last.is_file():
        return None
    problem = _loads(last)
    if problem is None:
        return last
    others = sorted((p for p in folder.glob("*.ckpt") if p != last), key=lambda p: p.stat().st_mtime, reverse=True)
    for other in others:
        if _loads(other) is None:
            print(f"[fit] {last} is unreadable ({problem}); resuming from {other.name} instead", flush=True)
            return other
    raise ValueError(f"{last}: unreadable checkpoint ({problem}), and no intact checkpoint beside it; delete it to "
                     f"restart the run from epoch 0, or give --ckpt_path to another checkpoint")


def _capture() -> dict[str, Any]:
    """The current states of every generator, as tensors and ints."""
    kind, keys, position, has_gauss, gauss = np.random.get_state()
    version, internal, gauss_next = random.getstate()
    state = {"torch": torch.get_rng_state(),
             "numpy": {"keys": torch.from_numpy(keys.astype(np.int64)), "position": int(position),
                       "has_gauss": int(has_gauss), "gauss": float(gauss)},
             "python": {"version": int(version), "internal": torch.tensor(internal, dtype=torch.int64),
                        "gauss_next": gauss_next}}
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def _restore(state: dict[str, Any]) -> None:
    torch.set_rng_state(state["torch"])
    numpy = state["numpy"]
    np.random.set_state(("MT19937", numpy["keys"].numpy().astype(np.uint32), numpy["position"], numpy["has_gauss"],
                         numpy["gauss"]))
    python = state["python"]
    random.setstate((python["version"], tuple(python["internal"].tolist()), python["gauss_next"]))
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


class RandomState(Callback):
    """Saves the random generators in each checkpoint; restores them when training resumes (module docstring)."""

    def __init__(self) -> None:
        self._pending: dict[str, Any] | None = None

    def on_save_checkpoint(self, trainer: L.Trainer, pl_module: L.LightningModule, checkpoint: dict) -> None:
        checkpoint[KEY] = _capture()

    def on_load_checkpoint(self, trainer: L.Trainer, pl_module: L.LightningModule, checkpoint: dict) -> None:
        self._pending = checkpoint.get(KEY)

    def on_fit_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if self._pending is not None:
            _restore(self._pending)
            self._pending = None
