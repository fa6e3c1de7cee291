"""Where a run writes: ``runs/<name>/`` holds its config, checkpoints, metrics CSV and wandb files.

wandb never needs the network: the mode comes from ``WANDB_MODE`` (``offline`` unless the user sets it; tests and
CI use ``disabled``). ``WandbLogger(offline=True)`` is never used because it overrides ``WANDB_MODE``.
"""
from __future__ import annotations

import os
from pathlib import Path

from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.loggers import Logger, WandbLogger

from hipkit.csv_logger import AppendingCSVLogger


def runs_root() -> Path:
    """``$HIPKIT_RUNS`` or ``runs/`` in the working directory."""
    return Path(os.environ.get("HIPKIT_RUNS", "runs"))


def run_dir(name: str) -> Path:
    return runs_root() / name


def run_loggers(name: str, group: str | None = None, job_type: str | None = None) -> list[Logger]:
    """CSV metrics in ``runs/<name>/metrics.csv`` (first, so ``trainer.log_dir`` is the run folder; kept and
    appended to when the run resumes) and wandb."""
    os.environ.setdefault("WANDB_MODE", "offline")
    folder = run_dir(name)
    folder.mkdir(parents=True, exist_ok=True)
    wandb_kwargs = {k: v for k, v in {"group": group, "job_type": job_type}.items() if v}
    return [
        AppendingCSVLogger(save_dir=str(runs_root()), name=name, version=""),
        WandbLogger(project=os.environ.get("WANDB_PROJECT", "hipkit"), name=name, save_dir=str(folder), **wandb_kwargs),
    ]


def resumable_checkpoint(folder: Path) -> ModelCheckpoint:
    """Keeps the latest epoch and ``last.ckpt`` (for resuming) in ``folder``.

    (Lightning writes ``last.ckpt`` only when it also saved a regular checkpoint, so ``save_top_k`` stays 1.)
    """
    return ModelCheckpoint(dirpath=str(folder), save_last=True, save_top_k=1)


def run_checkpoint(name: str) -> ModelCheckpoint:
    return resumable_checkpoint(run_dir(name) / "checkpoints")
