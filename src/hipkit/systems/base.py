"""Base class of hipkit's systems (HIP and the baselines): stages, freezing and the shared evaluation."""
from __future__ import annotations

from pathlib import Path

import lightning as L
import numpy as np
import torch
from lightning.pytorch.utilities import rank_zero_warn
from torch import nn

from hipkit.components.base import load_word_vectors
from hipkit.components.emage_fgd_autoencoder import EmageFGDAutoencoder
from hipkit.components.fgd_autoencoder import FGDAutoencoder
from hipkit.data.layout import BEAT, BEAT2, PoseLayout
from hipkit.metrics.diversity import SampleDiversity
from hipkit.systems import file_states
from hipkit.systems.beat2_evaluation import Beat2Evaluation
from hipkit.systems.evaluation import GestureEvaluation


FGDEncoder = FGDAutoencoder | EmageFGDAutoencoder  # BEAT's (Table 1) or EMAGE's (BEAT2) FGD feature extractor
FGD_OF_LAYOUT = {BEAT: FGDAutoencoder, BEAT2: EmageFGDAutoencoder}


def sample_seed(run_seed: int, index: int, sample: int) -> int:
    """The torch seed of test sample ``sample`` of dataset item ``index``: the first 64-bit word of
    ``numpy.random.SeedSequence([run_seed, index, sample])`` (distinct triples give unrelated seeds)."""
    return int(np.random.SeedSequence([run_seed, index, sample]).generate_state(1, np.uint64)[0])


def check_data_dims(model: nn.Module, datamodule: L.LightningDataModule) -> None:
    """Fail early, naming the setting, when a model's vocabulary, audio width or pose layout does not fit the data."""
    vocab, audio = getattr(datamodule, "vocab_size", None), getattr(datamodule, "audio_dim", None)
    layout = getattr(datamodule, "layout", None)
    for name, module in model.named_modules():
        where = name or type(model).__name__
        own = getattr(module, "layout", None)
        if isinstance(layout, PoseLayout) and isinstance(own, PoseLayout) and own is not layout:
            raise ValueError(f"{where}.layout={own.name!r} but the data's poses have layout {layout.name!r}: "
                             "build the model from components of the data's layout (their `layout:` argument)")
        if vocab is not None and getattr(module, "vocab_size", vocab) < vocab:
            raise ValueError(f"{where}.vocab_size={module.vocab_size} is smaller than the corpus vocabulary "
                             f"({vocab} words): raise vocab_size in the recipe")
        if audio is not None and getattr(module, "audio_dim", audio) != audio:
            raise ValueError(f"{where}.audio_dim={module.audio_dim} but the data's audio encoder gives {audio} "
                             "features per frame: set audio_dim to match")


class System(L.LightningModule):
    """A full speech-to-motion model assembled from components; trained by ``hipkit fit``.

    Args:
        fgd: the FGD feature extractor (a stage trained on the training windows): ``FGDAutoencoder`` on BEAT,
            ``EmageFGDAutoencoder`` on BEAT2; None = no FGD.
        metrics_mode: ``official`` reproduces the official evaluation code and its quirks; ``corrected`` fixes them.

    Subclasses' ``validation_step``/``test_step`` return ``{"pose": (B, T, D), "face": (B, T, F)}`` (normalised);
    the base scores them with the evaluation of the data's layout (``GestureEvaluation`` on BEAT,
    ``Beat2Evaluation`` on BEAT2) and logs ``val/<metric>`` and ``test/<metric>``. When each test
    batch is one dataset item (a whole file), a test also keeps every file's metric states in
    ``test_file_states`` (``hipkit.systems.file_states``; ``hipkit fit|test`` saves them in the run folder).

    Sampling systems (``stochastic``) are tested over ``test_samples`` = K generations of every test file (``hipkit
    fit|test --test_samples K``). With K > 1, sample k of the file of dataset index i (the batch index when test
    batches are not single files) is generated with torch's global RNG seeded to ``sample_seed(test_seed, i, k)``:
    sample 0 is ``test_step``'s output, samples 1..K-1 are ``predict_step(batch)``, each scored by an evaluation of
    its own (``evaluations["test_sample<k>"]`` during the test). Logged: ``test/<metric>`` the mean over the K
    samples, ``test/<metric>_std`` their sample std (n - 1) and ``test/SampleDiversity`` (``SampleDiversity`` of the
    K samples in the Diversity's representation). ``test_file_states`` then hold every sample's states of every
    file, and their values are the logged means (the ablation's one-run bootstrap resamples a file with all its
    samples). With K = 1 the test is a single unseeded pass, as for deterministic systems.
    """

    stochastic: bool = False  # True: every forward draws new noise from torch's global RNG (the system samples)
    test_samples: int = 1  # K generations of each test file (set by the CLI's --test_samples; > 1 needs stochastic)
    test_seed: int = 0  # the run's seed, from which the test samples' seeds follow (set by the CLI)

    def __init__(self, fgd: FGDEncoder | None = None, metrics_mode: str = "official") -> None:
        super().__init__()
        self.fgd, self.metrics_mode = fgd, metrics_mode
        self.evaluations: nn.ModuleDict | None = None
        self.stage_checkpoints: dict[str, Path] = {}  # stages whose weights the user gave (not trained by fit)
        if fgd is not None and fgd.official_weights is not None:
            self.stage_checkpoints["fgd"] = Path(fgd.official_weights)
        self.data_info: dict | None = None  # set from the DataModule in setup, saved in checkpoints
        self.test_file_states: file_states.FileStates | None = None  # of the last test
        self._test_files: list[tuple[int, str]] | None = None  # (dataset index, file name) per test batch
        self._file_states: dict[tuple[int, str], dict] = {}
        self._sample_file_states: list[dict[tuple[int, str], dict]] = []  # samples 1..K-1 of a sampled test
        self._sample_diversity: SampleDiversity | None = None  # during a test of K > 1 samples

    def stages(self) -> dict[str, L.LightningModule]:
        """Components trained before the system, by the name of their constructor argument (e.g. ``pd``, ``face``).

        ``hipkit fit`` trains each one alone (or loads it from the stage cache) before fitting the system, then
        calls ``freeze_stages``.
        """
        return {"fgd": self.fgd} if self.fgd is not None else {}

    def freeze_stages(self) -> None:
        """Freeze every pre-trained stage: no gradients, kept in eval mode."""
        for module in self.stages().values():
            module.eval()
            module.requires_grad_(False)

    def train(self, mode: bool = True):
        super().train(mode)
        for module in self.stages().values():
            if not any(p.requires_grad for p in module.parameters()):
                module.eval()
        return self

    def check_fgd_layout(self, layout: PoseLayout) -> None:
        """Refuse an FGD autoencoder made for another layout's poses (``FGD_OF_LAYOUT``)."""
        expected = FGD_OF_LAYOUT.get(layout)
        if self.fgd is not None and expected is not None and not isinstance(self.fgd, expected):
            raise ValueError(f"fgd is a {type(self.fgd).__name__}, but layout {layout.name!r} is scored with a "
                             f"{expected.__name__} (set model.init_args.fgd.class_path: {expected.__name__})")

    def setup(self, stage: str) -> None:
        datamodule = self.trainer.datamodule if self._trainer is not None else None
        if datamodule is None or not hasattr(datamodule, "stats"):
            return
        check_data_dims(self, datamodule)
        load_word_vectors(self, stage)
        stats, names = datamodule.stats, datamodule.face_names
        feature_mean, feature_std = datamodule.audio_feature_stats
        self.data_info = {
            "pose_mean": stats.pose_mean, "pose_std": stats.pose_std, "face_mean": stats.face_mean,
            "face_std": stats.face_std, "audio_mean": float(stats.audio_mean), "audio_std": float(stats.audio_std),
            "norm_mode": stats.mode, "face_names": list(names), "vocab": list(datamodule.vocab.words),
            "speaker_ids": list(datamodule.speaker_ids), "pose_fps": float(datamodule.pose_fps),
            "audio_feature_mean": torch.from_numpy(feature_mean), "audio_feature_std": torch.from_numpy(feature_std),
        }
        layout = getattr(datamodule, "layout", BEAT)
        self.check_fgd_layout(layout)
        if layout is BEAT:
            self.evaluations = nn.ModuleDict({
                "val": GestureEvaluation(stats, names, self.fgd, beat_align=False, mode=self.metrics_mode),
                "test": GestureEvaluation(stats, names, self.fgd, beat_align=True, mode=self.metrics_mode),
            })
        elif layout is BEAT2:
            bodies = datamodule.bodies
            self.evaluations = nn.ModuleDict({
                "val": Beat2Evaluation(stats, bodies, self.fgd, test=False, mode=self.metrics_mode),
                "test": Beat2Evaluation(stats, bodies, self.fgd, test=True, mode=self.metrics_mode),
            })
        else:
            rank_zero_warn(f"{type(datamodule).__name__} serves layout {layout.name!r}, which no hipkit evaluation "
                           "scores: only the losses are logged")

    def log_losses(self, stage: str, losses: dict[str, torch.Tensor], size: int) -> None:
        """Log ``<stage>/<term>`` for every loss term (synced across processes outside training)."""
        for key, value in losses.items():
            self.log(f"{stage}/{key}", value, prog_bar=key == "loss", batch_size=size, sync_dist=stage != "train")

    @staticmethod
    def scored_outputs(loss: torch.Tensor, out: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """What validation_step/test_step return: {"loss", "pose"[, "face"]} for the shared evaluation."""
        return {"loss": loss, **{k: v.detach() for k, v in out.items() if k in ("pose", "face")}}

    def predict_step(self, batch: dict[str, torch.Tensor], batch_idx: int = 0) -> dict[str, torch.Tensor]:
        """{"pose": (B, T, 141)} and, with a face output, {"face": (B, T, F)}; both normalised."""
        out = self(batch)
        return {key: out[key] for key in ("pose", "face") if key in out}

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        """Keep what generation needs without the corpus: normalisation statistics, vocabulary words, face names,
        speaker ids and the pose rate (tensors, floats, strings: loadable with ``weights_only=True``)."""
        if self.data_info is not None:
            checkpoint["hipkit_data"] = self.data_info

    def on_load_checkpoint(self, checkpoint: dict) -> None:
        self.data_info = checkpoint.get("hipkit_data")

    def _score(self, loop: str, outputs: dict, batch: dict, file: tuple[int, str] | None = None,
               kept: dict | None = None) -> None:
        """Update the loop's evaluation; with ``file`` (dataset index, name) keep that file's own states too, in
        ``kept`` (default: the test's, sample 0's)."""
        if self.evaluations is None or not isinstance(outputs, dict) or "pose" not in outputs:
            return
        if file is None:
            self.evaluations[loop].update(outputs, batch)
        else:
            (self._file_states if kept is None else kept)[file] = self.evaluations[loop].update_file(outputs, batch)

    def on_validation_batch_end(self, outputs, batch, batch_idx, dataloader_idx=0) -> None:
        self._score("val", outputs, batch)

    def check_test_samples(self) -> None:
        """ValueError unless ``test_samples`` is an int >= 1, and 1 for a deterministic system."""
        k = self.test_samples
        if isinstance(k, bool) or not isinstance(k, int) or k < 1:
            raise ValueError(f"test_samples must be an integer >= 1, got {k!r}")
        if k > 1 and not self.stochastic:
            raise ValueError(f"test_samples={k}, but {type(self).__name__} is deterministic (stochastic = False): "
                             "every sample would be the same; test it with test_samples=1")

    def _sampling(self) -> bool:
        return self.test_samples > 1 and self.evaluations is not None

    def _seed_sample(self, batch_idx: int, sample: int) -> None:
        index = batch_idx if self._test_files is None else self._test_files[batch_idx][0]
        torch.manual_seed(sample_seed(self.test_seed, index, sample))

    def on_test_epoch_start(self) -> None:
        self.check_test_samples()
        self._test_files, self._file_states = file_states.batch_files(self.trainer.test_dataloaders), {}
        self._sample_file_states = [{} for _ in range(1, self.test_samples)] if self._sampling() else []
        self.test_file_states = None
        if self._sampling():
            for k in range(1, self.test_samples):
                self.evaluations[f"test_sample{k}"] = self.evaluations["test"].fresh().to(self.device)
            self._sample_diversity = SampleDiversity().to(self.device)

    def on_test_batch_start(self, batch, batch_idx, dataloader_idx=0) -> None:
        if self._sampling():
            self._seed_sample(batch_idx, 0)

    def on_test_batch_end(self, outputs, batch, batch_idx, dataloader_idx=0) -> None:
        file = None if self._test_files is None else self._test_files[batch_idx]
        self._score("test", outputs, batch, file)
        if self._sampling() and isinstance(outputs, dict) and "pose" in outputs:
            self._score_samples(outputs, batch, batch_idx, file)

    def _score_samples(self, outputs: dict, batch: dict, batch_idx: int, file: tuple[int, str] | None) -> None:
        """Generate and score samples 1..K-1 of the batch (sample 0 = ``outputs``; with ``file``, keep each
        sample's states of it); update ``SampleDiversity``."""
        test = self.evaluations["test"]
        samples = [test.diversity_input(outputs, batch)]
        for k in range(1, self.test_samples):
            self._seed_sample(batch_idx, k)
            with torch.no_grad():
                out = self.predict_step(batch)
            self._score(f"test_sample{k}", out, batch, file, self._sample_file_states[k - 1])
            samples.append(test.diversity_input(out, batch))
        self._sample_diversity.update(torch.stack(samples))

    def _log_samples(self) -> None:
        """Log the mean, the std over the K samples' evaluations and SampleDiversity; drop the sample evaluations."""
        loops = ["test", *(f"test_sample{k}" for k in range(1, self.test_samples))]
        values = [self.evaluations[loop].compute() for loop in loops]
        logged = {file_states.SAMPLE_DIVERSITY_KEY: float(self._sample_diversity.compute())}
        for name in values[0]:
            per_sample = torch.tensor([v[name] for v in values], dtype=torch.float64)
            logged |= {f"test/{name}": float(per_sample.mean()), f"test/{name}_std": float(per_sample.std())}
        self.log_dict(logged, sync_dist=False)
        self.evaluations["test"].reset()
        for loop in loops[1:]:
            del self.evaluations[loop]
        self._sample_diversity = None

    def _log_evaluation(self, loop: str) -> None:
        if self.evaluations is None or self.trainer.sanity_checking:
            if self.evaluations is not None:
                self.evaluations[loop].reset()
            return
        values = self.evaluations[loop].compute()
        self.log_dict({f"{loop}/{name}": value for name, value in values.items()}, sync_dist=False)
        self.evaluations[loop].reset()

    def on_validation_epoch_end(self) -> None:
        self._log_evaluation("val")

    def on_test_epoch_end(self) -> None:
        if self._test_files is not None and self.evaluations is not None:
            files = file_states.gather(self._file_states)
            samples = [file_states.gather(states) for states in self._sample_file_states]
            self.test_file_states = file_states.FileStates.from_evaluation(
                self.evaluations["test"].metrics, files, "test/", samples) if files else None
        if self._sampling():
            self._log_samples()
        else:
            self._log_evaluation("test")
