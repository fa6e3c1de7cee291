"""``VideoLoggingCallback``: every N epochs, render the system's output for the first validation clip and log it.

On the first validation batch of every ``every_n_epochs``-th epoch (not during the sanity check, rank 0 only)
the callback runs ``pl_module(batch)`` (a system's forward: ``{"pose": (B, T, 141)}`` normalised, optionally
``"face"`` (B, T, F)), takes clip 0, de-normalises it with ``trainer.datamodule.stats``, poses the skeleton of
``template_bvh`` (default: the embedded corpus' BEAT skeleton, ``hipkit.data.synth.rest_pose``) by forward
kinematics (root rotation 0, root at the origin) and writes to ``<log_dir>/media/``:
``<name>_epoch<E>.mp4`` (``render_video``, with the clip's ``batch["audio"]``), the Fig. 2 split of ``joint``'s
height and, when the system has a ``pd`` stage, the Fig. 7 PD phase manifold of the generated clip (its PD input).
The files are logged to every logger of the trainer that has ``log_video`` / ``log_image`` (``WandbLogger``: the
video as ``<key>``, the pictures as ``<key>/periodicity`` and ``<key>/manifold``, at the trainer's global step; no
``fps``: wandb ignores it for a file path and warns); the others (CSV, TensorBoard) only get the files on disk.

Audio is passed as the batch holds it (``render_video`` rescales a waveform whose peak exceeds 1). The PD of the
Fig. 7 picture sees positions of the template's bone lengths, which differ from the data's unless
``template_bvh`` is a BVH of the training corpus.
"""
from __future__ import annotations

import re
from pathlib import Path

import lightning as L
import numpy as np
import torch

from hipkit.data.bvh import BvhMotion, read_bvh
from hipkit.data.kinematics import joint_positions
from hipkit.data.skeleton import BEAT141_JOINTS
from hipkit.data.synth.rest_pose import beat_skeleton
from hipkit.export.bvh_export import pose_motion
from hipkit.export.plots import plot_periodicity, plot_phase_manifold
from hipkit.export.render import render_video


class VideoLoggingCallback(L.Callback):
    """Render and log one validation clip every ``every_n_epochs`` epochs (see the module docstring)."""

    def __init__(self, every_n_epochs: int = 10, key: str = "val/clip", joint: str = "RightHand", bases: int = 4,
                 template_bvh: Path | None = None) -> None:
        if every_n_epochs < 1:
            raise ValueError(f"VideoLoggingCallback: every_n_epochs must be >= 1, got {every_n_epochs}")
        self.every_n_epochs, self.key, self.joint, self.bases = every_n_epochs, key, joint, bases
        self.template = beat_skeleton() if template_bvh is None else read_bvh(template_bvh).skeleton
        self.joint_index = int(self.template.index([joint])[0])

    def on_validation_batch_end(self, trainer, pl_module, outputs, batch, batch_idx: int,
                                dataloader_idx: int = 0) -> None:
        due = (trainer.current_epoch + 1) % self.every_n_epochs == 0
        if batch_idx != 0 or dataloader_idx != 0 or not due or trainer.sanity_checking or not trainer.is_global_zero:
            return
        with torch.no_grad():
            out = pl_module(batch)
        folder = Path(trainer.log_dir or trainer.default_root_dir) / "media"
        pd = getattr(pl_module, "pd", None)
        paths = self.render(out, batch, trainer.datamodule, folder, trainer.current_epoch, pd)
        for logger in trainer.loggers:
            if not hasattr(logger, "log_video"):
                continue
            logger.log_video(self.key, [str(paths["video"])], step=trainer.global_step, format=["mp4"])
            for name in ("periodicity", "manifold"):
                if name in paths:
                    logger.log_image(f"{self.key}/{name}", [str(paths[name])], step=trainer.global_step)

    def render(self, out: dict, batch: dict, datamodule, folder: Path, epoch: int, pd=None) -> dict[str, Path]:
        """Write the MP4 and figures of clip 0 of ``out`` into ``folder``; returns {"video", "periodicity", ...}."""
        stats, fps = datamodule.stats, float(datamodule.pose_fps)
        pose = stats.denormalize_pose(out["pose"][0].detach().float().cpu()).numpy()
        bvh = BvhMotion(self.template, 1.0 / fps, pose_motion(pose, self.template, where=self.key), 0)
        positions = joint_positions(bvh)  # (T, 75, 3) cm, root at the origin
        face = out.get("face")
        face = None if face is None else stats.denormalize_face(face[0].detach().float().cpu()).numpy()
        audio = batch.get("audio")
        audio = None if audio is None else audio[0].detach().float().cpu().numpy()
        stem = f"{re.sub(r'[^A-Za-z0-9]+', '_', self.key).strip('_')}_epoch{epoch:04d}"
        paths = {"video": folder / f"{stem}.mp4", "periodicity": folder / f"{stem}_periodicity.png"}
        render_video(paths["video"], positions, self.template.parents, fps, audio=audio, face=face,
                     face_names=datamodule.face_names if face is not None else None, title=f"epoch {epoch}")
        height = positions[:, self.joint_index, 1]
        plot_periodicity(height, fps, min(self.bases, len(height) // 2), paths["periodicity"],
                         title=f"generated {self.joint} height (cm), epoch {epoch}")
        if pd is not None:
            index = self.template.index(list(BEAT141_JOINTS))
            device = next(pd.parameters()).device
            clip = {"positions": torch.as_tensor(positions[None, :, index], dtype=torch.float32, device=device),
                    "pose": out["pose"][:1].detach().float()}
            with torch.no_grad():
                features = pd.manifold(clip)[0].cpu().numpy()
            paths["manifold"] = folder / f"{stem}_manifold.png"
            plot_phase_manifold(features, None, paths["manifold"], title=f"PD phase manifold, epoch {epoch}")
        return paths
