from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import lightning as L
import torch
from lightning.pytorch.loggers import CSVLogger, WandbLogger

from hipkit.components.periodicity import PeriodicityDisentanglement
from hipkit.data.normalization import NormStats
from hipkit.data.bvh import BvhMotion
from hipkit.data.kinematics import joint_positions
from hipkit.export.bvh_export import pose_motion
from hipkit.export.callback import VideoLoggingCallback
from hipkit.export.render import probe_video
from wandb_records import offline_runs

T, FPS = 16, 15


class FakeLogger:
    def __init__(self):
        self.videos, self.images = [], []

    def log_video(self, key, videos, step=None, **kwargs):
        self.videos.append((key, videos, step, kwargs))

    def log_image(self, key, images, step=None, **kwargs):
        self.images.append((key, images, step))


class FakeSystem(torch.nn.Module):
    """Outputs a normalised pose that, de-normalised, raises the right arm by 40 degrees about Z."""

    def __init__(self, with_pd: bool):
        super().__init__()
        self.pd = PeriodicityDisentanglement(channels=2, window=7, hidden=8).eval() if with_pd else None

    def forward(self, batch):
        b = batch["audio"].shape[0]
        return {"pose": torch.ones(b, T, 141), "face": torch.zeros(b, T, 2)}


def _trainer(tmp_path, epoch, logger, sanity=False):
    stats = NormStats(torch.zeros(141), torch.full((141,), 2.0), torch.full((2,), 0.5), torch.ones(2), 0.0, 1.0, "x")
    datamodule = SimpleNamespace(stats=stats, face_names=["jawOpen", "eyeBlinkLeft"], pose_fps=FPS)
    return SimpleNamespace(current_epoch=epoch, global_step=7 * (epoch + 1), sanity_checking=sanity,
                           is_global_zero=True, loggers=[] if logger is None else [logger], datamodule=datamodule,
                           log_dir=str(tmp_path), default_root_dir=str(tmp_path))


def _batch():
    return {"audio": torch.randn(2, T * 16000 // FPS) * 0.1}


@pytest.mark.parametrize("with_pd", [False, True])
def test_logs_video_and_figures_on_due_epochs_only(tmp_path, with_pd):
    logger, callback = FakeLogger(), VideoLoggingCallback(every_n_epochs=2)
    system = FakeSystem(with_pd)
    for epoch in range(4):
        callback.on_validation_batch_end(_trainer(tmp_path, epoch, logger), system, None, _batch(), 0)
        callback.on_validation_batch_end(_trainer(tmp_path, epoch, logger), system, None, _batch(), 1)
    callback.on_validation_batch_end(_trainer(tmp_path, 5, logger, sanity=True), system, None, _batch(), 0)
    assert [(k, s, kw) for k, _, s, kw in logger.videos] == [("val/clip", 14, {"format": ["mp4"]}),
                                                             ("val/clip", 28, {"format": ["mp4"]})]
    video = logger.videos[-1][1][0]
    assert video == str(tmp_path / "media" / "val_clip_epoch0003.mp4")
    info = probe_video(video)
    assert (info.frames, info.audio_codec) == (T, "aac")
    names = {"val/clip/periodicity"} | ({"val/clip/manifold"} if with_pd else set())
    assert {k for k, _, _ in logger.images} == names and len(logger.images) == 2 * len(names)


def test_render_poses_the_template_with_denormalised_output(tmp_path, monkeypatch):
    captured = {}
    monkeypatch.setattr("hipkit.export.callback.render_video", lambda path, *args, **kwargs: captured.update(
        args=args, kwargs=kwargs))
    callback = VideoLoggingCallback(joint="LeftHand")
    paths = callback.render(FakeSystem(False)(_batch()), {}, _trainer(tmp_path, 0, None).datamodule, tmp_path, 0)
    assert set(paths) == {"video", "periodicity"} and paths["periodicity"].is_file()
    positions, parents, fps = captured["args"]
    motion = pose_motion(np.full((T, 141), 2.0), callback.template)  # 1 * std 2 + mean 0 = 2 degrees everywhere
    expected = joint_positions(BvhMotion(callback.template, 1 / FPS, motion, 0))
    np.testing.assert_allclose(positions, expected, atol=1e-9)
    assert parents == callback.template.parents and fps == FPS
    np.testing.assert_allclose(captured["kwargs"]["face"], 0.5)  # 0 * std 1 + mean 0.5
    assert captured["kwargs"]["audio"] is None and captured["kwargs"]["face_names"] == ["jawOpen", "eyeBlinkLeft"]


def test_bad_arguments():
    with pytest.raises(ValueError, match="every_n_epochs must be >= 1"):
        VideoLoggingCallback(every_n_epochs=0)
    with pytest.raises(ValueError, match=r"no joint\(s\) \['Wrist'\]"):
        VideoLoggingCallback(joint="Wrist")


class TinySystem(L.LightningModule):
    """A constant pose that learns one offset; with a frozen PD stage (``pd``) when ``with_pd``."""

    def __init__(self, with_pd: bool = False):
        super().__init__()
        self.weight = torch.nn.Parameter(torch.zeros(()))
        self.pd = FakeSystem(with_pd).pd
        if self.pd is not None:
            self.pd.requires_grad_(False)

    def forward(self, batch):
        return {"pose": self.weight + torch.zeros(batch["audio"].shape[0], T, 141)}

    def training_step(self, batch, batch_idx):
        loss = (self(batch)["pose"] - 1).pow(2).mean()
        self.log("train/loss", loss)
        return loss

    def validation_step(self, batch, batch_idx):
        return None

    def configure_optimizers(self):
        return torch.optim.SGD([self.weight], lr=0.1)


class TinyData(L.LightningDataModule):
    stats, face_names, pose_fps = _trainer(Path("."), 0, None).datamodule.stats, ["jawOpen", "x"], FPS

    def train_dataloader(self):
        return torch.utils.data.DataLoader([{"audio": clip} for clip in _batch()["audio"]], batch_size=2)

    val_dataloader = train_dataloader


def _fit(tmp_path, loggers, epochs=2, with_pd=False):
    trainer = L.Trainer(max_epochs=epochs, logger=loggers, callbacks=[VideoLoggingCallback(every_n_epochs=2)],
                        enable_progress_bar=False, enable_model_summary=False, enable_checkpointing=False,
                        num_sanity_val_steps=1, log_every_n_steps=1, default_root_dir=str(tmp_path))
    trainer.fit(TinySystem(with_pd), datamodule=TinyData())


def test_inside_a_real_trainer(tmp_path):
    class MediaCSVLogger(CSVLogger, FakeLogger):
        def __init__(self, **kwargs):
            CSVLogger.__init__(self, **kwargs)
            FakeLogger.__init__(self)

    logger = MediaCSVLogger(save_dir=str(tmp_path), name="run", version="")
    _fit(tmp_path, logger)
    assert [(key, Path(videos[0]).name) for key, videos, _, _ in logger.videos] == [("val/clip",
                                                                                     "val_clip_epoch0001.mp4")]
    assert probe_video(logger.videos[0][1][0]).frames == T


def test_media_reach_wandb_after_a_csv_logger(tmp_path, wandb_offline):
    """As in ``hipkit fit``: the CSV logger first (``trainer.logger``), wandb second, offline; read back by wandb."""
    wandb_logger = WandbLogger(project="test", name="tiny", save_dir=str(tmp_path))
    _fit(tmp_path, [CSVLogger(save_dir=str(tmp_path), name="run", version=""), wandb_logger], epochs=4,
         with_pd=True)
    wandb_logger.experiment.finish()
    (run,) = offline_runs(tmp_path / "wandb")
    assert run.run["display_name"] == "tiny" and run.rows_with("train/loss")
    videos = run.rows_with("val/clip")
    assert [row["trainer/global_step"] for row in videos] == [2, 4]  # epochs 1 and 3 of every_n_epochs=2
    assert [video["_type"] for row in videos for video in row["val/clip"]["videos"]] == ["video-file"] * 2
    (video,) = run.media(videos[-1]["val/clip"])
    assert (probe_video(video).frames, probe_video(video).audio_codec) == (T, "aac")
    for picture in ("val/clip/periodicity", "val/clip/manifold"):
        rows = run.rows_with(picture)
        assert [row["trainer/global_step"] for row in rows] == [2, 4]
        assert rows[-1][picture]["_type"] == "images/separated" and run.media(rows[-1][picture])[0].is_file()
