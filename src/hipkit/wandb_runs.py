"""hipkit's wandb runs: one group per job, a run of its own per trained stage, and ``hipkit generate``'s run.

- A run's group is ``$WANDB_RUN_GROUP`` (``hipkit ablate`` sets it to the plan's name) or else its run name; its job
  type is ``$WANDB_JOB_TYPE`` (``ablation``) or else the subcommand (``fit``, ``test``).
- A stage that a run trains gets its own run in the same project, group and ``wandb/`` folder, job type ``stage``,
  named ``<run name>/<stage>``; the stage's ``stage.json`` keeps that run's id. The system's run config holds
  ``stages``: per stage its folder, key, seed and the id of the wandb run that trained it, so a stage reused from
  an earlier job is linked to the run that trained it, not retrained.
- ``hipkit generate --wandb true`` logs its preview video and face curves to a run of job type ``generate``.
- The mode is ``$WANDB_MODE`` (offline unless set, ``hipkit.runs``); nothing here needs the network.
"""
from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
from lightning.pytorch.loggers import Logger, WandbLogger
from lightning.pytorch.utilities import rank_zero_only

from hipkit.export.render import shown_curves

PROJECT = "hipkit"


def project() -> str:
    """``$WANDB_PROJECT`` or ``hipkit``."""
    return os.environ.get("WANDB_PROJECT", PROJECT)


def group(run_name: str) -> str:
    """The wandb group of a run: ``$WANDB_RUN_GROUP`` or the run name."""
    return os.environ.get("WANDB_RUN_GROUP") or run_name


def job_type(default: str | None) -> str | None:
    """The wandb job type of a run: ``$WANDB_JOB_TYPE`` or ``default`` (the subcommand)."""
    return os.environ.get("WANDB_JOB_TYPE") or default


def find_wandb(loggers: Iterable[Logger]) -> WandbLogger | None:
    """The first ``WandbLogger`` among a trainer's loggers (None: the run logs nothing to wandb)."""
    return next((logger for logger in loggers if isinstance(logger, WandbLogger)), None)


def stage_logger(parent: WandbLogger, name: str, run_group: str, config: dict) -> WandbLogger:
    """A logger of a new run ``name`` (job type ``stage``) in ``parent``'s project (``WandbLogger.name``) and folder.

    ``reinit="create_new"`` keeps it from becoming wandb's global run, which a later ``WandbLogger`` would reuse.
    """
    return WandbLogger(name=name, project=parent.name, save_dir=parent.save_dir, group=run_group, job_type="stage",
                       config=config, reinit="create_new")


@rank_zero_only
def link_stages(parent: WandbLogger, stages: dict[str, dict]) -> None:
    """Put ``{"stages": {name: link}}`` into the config of ``parent``'s run (rank 0)."""
    parent.experiment.config.update({"stages": stages}, allow_val_change=True)


def log_take(folder: Path, name: str, config: dict, video: Path | None, face: np.ndarray | None,
             face_names: Sequence[str] | None, fps: float) -> str:
    """Log one generated take to a new run (job type ``generate``, files in ``folder/wandb/``); returns its id.

    ``generate/video``: the MP4 (with its audio); ``generate/face``: a line chart of the main blendshape curves
    of ``face`` (T, F) over time in seconds, the curves ``render_video`` draws.
    """
    import wandb

    os.environ.setdefault("WANDB_MODE", "offline")
    folder.mkdir(parents=True, exist_ok=True)
    with wandb.init(project=project(), name=name, job_type="generate", dir=str(folder), config=config,
                    reinit="create_new") as run:
        media = {} if video is None else {"generate/video": wandb.Video(str(video), format="mp4")}
        if face is not None:
            shown = shown_curves(face_names)
            columns = [list(face_names).index(n) for n in shown]
            media["generate/face"] = wandb.plot.line_series(
                xs=(np.arange(len(face)) / fps).tolist(), ys=face[:, columns].T.tolist(), keys=shown,
                title="face blendshapes", xname="time (s)")
        run.log(media)
        return run.id
