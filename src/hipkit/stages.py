"""Content-addressed stage cache: components the paper trains before the system (PD, face generator, FGD
autoencoder) are trained once per (component config, data config, stage trainer settings, seed) and reused.

A stage lives in ``<cache>/<name>-<key>/``: ``last.ckpt`` while it trains (so a killed stage resumes exactly, its
random generators included, or from its newest intact checkpoint when ``last.ckpt`` is corrupt: ``hipkit.resume``),
``weights.pt`` (a plain state dict, loaded with ``weights_only=True``) and ``stage.json`` once it is finished.
``weights.pt`` is written atomically before ``stage.json``, so a stage is either complete or resumable. The thread
count a stage trained under is recorded in ``stage.json``, not part of its key: one FGD evaluator is shared by runs
made at any ``--jobs``. Runs in parallel (``hipkit ablate --jobs``) take an exclusive lock on
``<cache>/.locks/<name>-<key>`` while they train or load a stage, so a stage two runs need is trained once and
reused by the other.

A run that logs to wandb gives ``ensure_stage`` a ``wandb_run`` factory: a stage it trains then logs to a wandb
run of its own (``hipkit.wandb_runs``), finished when the stage is, and ``stage.json`` keeps that run's id
(``wandb_run``; null when the stage was trained without wandb).

A stage's weights are a function of its key alone: it trains a fresh component, built right after every random
generator was seeded with the stage's seed, so neither the rest of the system (built before it, in an order that
depends on the system's config) nor what the process trained before changes it. A stage's Trainer leaves torch's
process-wide determinism flags as it found them.
"""
from __future__ import annotations

import fcntl
import hashlib
import json
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import lightning as L
import torch
from lightning.pytorch.loggers import WandbLogger

from hipkit.atomic import atomic_path, atomic_write_text
from hipkit.csv_logger import AppendingCSVLogger
from hipkit.resume import RandomState, resume_checkpoint
from hipkit.runs import resumable_checkpoint, runs_root

# DataModule settings that do not change what a stage learns.
_DATA_KEYS_IGNORED = {"num_workers"}
# Raised when hipkit changes what a stage learns from under an unchanged config (2: standardised audio features;
# 3: word embeddings start from the DataModule's word_vectors; 4: embedded corpus generator version 2; 5: a stage
# trains a fresh component built under its own seed, deterministic by default; it also retires the stages trained on
# a generator-version-2 corpus, which version 3 regenerates in place), so that stages cached by an earlier hipkit are
# retrained rather than reused. (An explicit ``word_vectors`` file is part of the data config; the
# embedded corpus' own file is implied by its root, size and seed.)
STAGE_FORMAT = 5


def stage_key(component: dict, data: dict, trainer: dict, seed: int | None) -> str:
    """16 hex digits of SHA-256 over the canonical JSON of everything that changes a stage's weights."""
    data = {k: v for k, v in data.items() if k not in _DATA_KEYS_IGNORED}
    payload = json.dumps({"component": component, "data": data, "trainer": trainer, "seed": seed,
                          "format": STAGE_FORMAT},
                         sort_keys=True, default=str)
    return hashlib.sha256(payload.encode()).hexdigest()[:16]


@contextmanager
def _torch_flags_kept() -> Iterator[None]:
    """Restore the process-wide flags that a Trainer's ``deterministic``/``benchmark`` settings change."""
    deterministic, benchmark = torch.are_deterministic_algorithms_enabled(), torch.backends.cudnn.benchmark
    warn_only = torch.is_deterministic_algorithms_warn_only_enabled()
    try:
        yield
    finally:
        torch.use_deterministic_algorithms(deterministic, warn_only=warn_only)
        torch.backends.cudnn.benchmark = benchmark


def ensure_stage(name: str, component: L.LightningModule, build: Callable[[], L.LightningModule],
                 datamodule: L.LightningDataModule, key: str, trainer_kwargs: dict, seed: int | None,
                 cache: Path | None = None, wandb_run: Callable[[], WandbLogger] | None = None) -> Path:
    """Load the finished stage ``name`` into ``component``, training it first if the cache lacks it.

    Training seeds every random generator with ``seed`` (None: left as it is), trains ``build()`` (a new, untrained
    component of ``component``'s config) and copies its weights into ``component``. The cache defaults to
    ``<runs>/.stages``, shared by every run and ablation variant. ``wandb_run`` makes the logger of the stage's own
    wandb run, called only if the stage is trained (and its settings name no ``logger``).
    """
    folder = (cache or runs_root() / ".stages") / f"{name}-{key}"
    locks = folder.parent / ".locks"  # outside the stage folder, which Lightning wants empty before it trains
    locks.mkdir(parents=True, exist_ok=True)
    with _exclusive(locks / folder.name):  # a concurrent run needing it waits, then reuses it
        return _train_or_load(name, component, build, datamodule, folder, key, trainer_kwargs, seed, wandb_run)


@contextmanager
def _exclusive(lock: Path) -> Iterator[None]:
    """Hold an exclusive advisory lock on ``lock`` (created if absent) for the duration of the block."""
    with lock.open("a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _train_or_load(name: str, component: L.LightningModule, build: Callable[[], L.LightningModule],
                   datamodule: L.LightningDataModule, folder: Path, key: str, trainer_kwargs: dict,
                   seed: int | None, wandb_run: Callable[[], WandbLogger] | None) -> Path:
    weights = folder / "weights.pt"
    if (folder / "stage.json").is_file():
        component.load_state_dict(torch.load(weights, map_location="cpu", weights_only=True))
        print(f"[stage {name}] reused {folder}", flush=True)
        return folder
    folder.mkdir(parents=True, exist_ok=True)
    resume = resume_checkpoint(folder)
    print(f"[stage {name}] training -> {folder}" + (" (resuming)" if resume is not None else ""), flush=True)
    start = time.perf_counter()
    if seed is not None:
        L.seed_everything(seed, workers=True, verbose=False)
    learner = build()
    run = wandb_run() if wandb_run is not None and "logger" not in trainer_kwargs else None
    loggers = [AppendingCSVLogger(save_dir=str(folder), name="", version=""), *([run] if run else [])]
    with _torch_flags_kept():
        trainer = L.Trainer(
            **{"logger": loggers, "enable_model_summary": False, **trainer_kwargs},
            default_root_dir=str(folder),
            callbacks=[resumable_checkpoint(folder), RandomState()],
        )
        try:
            trainer.fit(learner, datamodule=datamodule, ckpt_path=None if resume is None else str(resume))
        finally:
            run_id = _finish(run)
    component.load_state_dict(learner.state_dict())
    if trainer.is_global_zero:
        with atomic_path(weights) as temp:
            torch.save(learner.state_dict(), temp)
        seconds = time.perf_counter() - start
        atomic_write_text(folder / "stage.json", json.dumps({"name": name, "key": key, "seed": seed,
                                                            "threads": torch.get_num_threads(),
                                                            "seconds": seconds, "wandb_run": run_id}))
        print(f"[stage {name}] done in {seconds:.1f} s", flush=True)
    return folder


def _finish(run: WandbLogger | None) -> str | None:
    """Finish a stage's wandb run if it was started; its id (None: no run, or a disabled one)."""
    if run is None or run.version is None:  # no experiment was created
        return None
    experiment = run.experiment
    run_id = None if experiment.disabled else experiment.id
    experiment.finish()
    return run_id


def finished_stage(folder: Path) -> dict:
    """The ``stage.json`` of a finished stage: name, key, seed, ``threads`` (torch's CPU threads while it trained;
    stages from before hipkit recorded it lack it), seconds and ``wandb_run`` (its run id or null)."""
    return json.loads((folder / "stage.json").read_text())
