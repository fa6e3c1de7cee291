"""``BeatDataModule``: BEAT v1 (or the embedded BEAT-format corpus) as batches of docs/ARCHITECTURE.md.

``prepare_data`` synthesises a missing root (when allowed) and fills the preprocessing cache; ``setup`` loads the
cached takes, builds the vocabulary over all splits (as BEAT), computes the normalisation statistics and serves:

- train / val: 34-frame windows, stride 10, static windows dropped (``check_pose_diff``), batches ``(B, T, ...)``;
- test: whole files, batch size 1.

Batch keys: pose (B, T, 141) normalised, positions (B, T, 47, 3) cm, face (B, T, F) normalised, audio (B, S) raw
16 kHz, audio_features (B, T, D) standardised per column (train-split ``feature_stats``), word / emotion (B, T)
int64, semantic (B, T) float32, speaker (B,) int64.

Deviations (fidelity notes): blank word marks (``""`` as well as BEAT's ``" "``) map to PAD; the train loader drops
its last partial batch (BEAT's ``drop_last``) only when at least one full batch exists, so tiny corpora still train.
"""
from __future__ import annotations

from pathlib import Path
from typing import Literal

import lightning as L
import numpy as np
from lightning.pytorch.overrides.distributed import UnrepeatedDistributedSampler
from torch.utils.data import DataLoader, Dataset

from hipkit.audio.base import AudioEncoder
from hipkit.audio.text import PAD, UNK, Vocabulary
from hipkit.data.annotations import FaceTrack, face_names_for
from hipkit.data.cache import PreprocessCache
from hipkit.data.layout import BEAT
from hipkit.data.normalization import NormStats, StatsInput, compute_norm_stats, feature_stats
from hipkit.data.prepare import BEAT_4_ENGLISH, POSE_FPS, PreparedCorpus, default_audio_encoder, prepare
from hipkit.data.synth import DEFAULT_MINUTES, WORD_VECTORS
from hipkit.data.windows import Track, Windows, WholeFiles


def word_ids(transcript: np.ndarray, word_interval: np.ndarray, vocab: Vocabulary) -> np.ndarray:
    """(N,) int64 ids: blank mark -> PAD, found word -> vocab id, no interval (-1) -> UNK (BEAT's rules)."""
    lookup = np.array([PAD if not mark.strip() else vocab.index(mark) for mark in transcript.tolist()] + [UNK],
                      dtype=np.int64)
    return lookup[word_interval]  # index -1 picks the trailing UNK


class BeatDataModule(L.LightningDataModule):
    """BEAT v1 speakers (default the 4-English benchmark 2, 4, 6, 8) at 15 fps.

    Args:
        root: corpus folder ``<root>/<speaker>/<speaker>_<name>_<type>_<a>_<b>.*``.
        synthesize_if_missing: generate the embedded synthetic corpus into a missing ``root``.
        synth_minutes: size of that corpus; seed: its random seed.
        speakers: BEAT speaker ids.
        face_dims: 51 (ARKit without ``tongueOut``, as CaMN) or 52 (all), picked by blendshape name.
        audio_encoder: per-frame audio features; None = ``LibrosaFeatures()``.
        pose_length, stride: train/val window length and hop in frames.
        batch_size, num_workers: loader settings (test batches are always 1 whole file).
        cache_dir: preprocessing cache root.
        norm: ``official`` (BEAT's pooled stats over all splits) or ``corrected`` (train only, std >= 1e-8).
        skip_bad: skip and report bad files instead of stopping at the first.
        max_files: keep only the first N takes of each (speaker, split) (tiny test runs).
        word_vectors: a fastText ``.vec`` file (e.g. BEAT's crawl-300d-2M.vec) that initialises every trainable
            word embedding whose component names no ``fasttext_path`` of its own; None = ``<root>/word_vectors.vec``
            when the root holds one (the embedded corpus does), else none.

    Its pose layout (``layout``) is ``hipkit.data.layout.BEAT``; a system built for another layout is refused.
    """

    layout = BEAT

    def __init__(
        self,
        root: Path = Path("data/embedded"),
        synthesize_if_missing: bool = True,
        synth_minutes: float = DEFAULT_MINUTES,
        seed: int = 0,
        speakers: list[int] = BEAT_4_ENGLISH,
        face_dims: int = 51,
        audio_encoder: AudioEncoder | None = None,
        pose_length: int = 34,
        stride: int = 10,
        batch_size: int = 256,
        num_workers: int = 0,
        cache_dir: Path = Path("data/cache"),
        norm: Literal["official", "corrected"] = "official",
        skip_bad: bool = False,
        max_files: int | None = None,
        word_vectors: Path | None = None,
    ) -> None:
        super().__init__()
        if face_dims not in (51, 52):
            raise ValueError(f"face_dims must be 51 (without tongueOut) or 52, got {face_dims}")
        if norm not in ("official", "corrected"):
            raise ValueError(f"norm must be 'official' or 'corrected', got {norm!r}")
        if pose_length < 1 or stride < 1 or batch_size < 1:
            raise ValueError(f"pose_length, stride and batch_size must be >= 1, got {pose_length}, {stride}, "
                             f"{batch_size}")
        self.root, self.cache_dir = Path(root), Path(cache_dir)
        self.synthesize_if_missing, self.synth_minutes, self.seed = synthesize_if_missing, synth_minutes, seed
        self.speakers = list(speakers)
        self.face_dims, self.pose_length, self.stride = face_dims, pose_length, stride
        self.batch_size, self.num_workers = batch_size, num_workers
        self.norm, self.skip_bad, self.max_files = norm, skip_bad, max_files
        self._word_vectors = None if word_vectors is None else Path(word_vectors)
        self.audio_encoder = audio_encoder or default_audio_encoder()
        self._corpus: PreparedCorpus | None = None
        self._datasets: dict[str, Dataset] = {}
        self._stats: NormStats | None = None
        self._feature_stats: tuple[np.ndarray, np.ndarray] | None = None
        self._vocab: Vocabulary | None = None
        self._face_names: list[str] | None = None

    def _prepare(self, progress: bool) -> PreparedCorpus:
        return prepare(self.root, self.cache_dir, self.speakers, self.audio_encoder, skip_bad=self.skip_bad,
                       max_files=self.max_files, synthesize_if_missing=self.synthesize_if_missing,
                       synth_minutes=self.synth_minutes, seed=self.seed, progress=progress)

    def prepare_data(self) -> None:
        self._corpus = self._prepare(progress=True)

    def setup(self, stage: str | None = None) -> None:
        if self._datasets:
            return
        corpus = self._corpus or self._prepare(progress=False)  # other ranks did not run prepare_data
        loaded = [(take, PreprocessCache.load(take.path)) for take in corpus.takes]
        file_names = [str(n) for n in loaded[0][1]["face_names"]]
        self._face_names = face_names_for(file_names, self.face_dims)
        faces = [FaceTrack(list(map(str, arrays["face_names"])), arrays["face"]).select(self._face_names, take.path)
                 for take, arrays in loaded]
        self._vocab = Vocabulary.build(arrays["transcript"].tolist() for _, arrays in loaded)
        self._stats = compute_norm_stats(
            (StatsInput(take.speaker, take.split, arrays["pose"], face, arrays["audio"])
             for (take, arrays), face in zip(loaded, faces)), self.norm)
        zero = self._stats.zero_std_channels()
        if self.norm == "official" and zero:
            raise ValueError(f"official normalisation statistics have std 0 at {zero} (constant channels would give "
                             "inf/NaN, as in BEAT); use norm: corrected, which clamps std to >= 1e-8")
        stats = {k: getattr(self._stats, k).numpy() for k in ("pose_mean", "pose_std", "face_mean", "face_std")}
        self._feature_stats = feature_stats(arrays["audio_features"] for take, arrays in loaded
                                            if take.split == "train")
        feature_mean, feature_std = self._feature_stats
        tracks: dict[str, list[tuple[Track, np.ndarray]]] = {"train": [], "val": [], "test": []}
        for (take, arrays), face in zip(loaded, faces):
            frames = {
                "pose": ((arrays["pose"] - stats["pose_mean"]) / stats["pose_std"]).astype(np.float32),
                "positions": arrays["positions"],
                "face": ((face - stats["face_mean"]) / stats["face_std"]).astype(np.float32),
                "audio_features": ((arrays["audio_features"] - feature_mean) / feature_std).astype(np.float32),
                "word": word_ids(arrays["transcript"], arrays["word_interval"], self._vocab),
                "emotion": arrays["emotion"].astype(np.int64),
                "semantic": arrays["semantic"].astype(np.float32),
            }
            tracks[take.split].append((Track(take.stem, frames, arrays["audio"], int(arrays["speaker"])),
                                       arrays["pose"]))
        for split in ("train", "val"):
            items = tracks[split]
            self._datasets[split] = Windows.build([t for t, _ in items], [raw for _, raw in items],
                                                  self.pose_length, self.stride, drop_static=True)
        self._datasets["test"] = WholeFiles([t for t, _ in tracks["test"]])

    def _dataset(self, split: str) -> Dataset:
        if split not in self._datasets:
            raise RuntimeError("BeatDataModule: call setup() before asking for data or statistics")
        return self._datasets[split]

    def _loader(self, split: str, batch_size: int, shuffle: bool) -> DataLoader:
        dataset = self._dataset(split)
        return DataLoader(dataset, batch_size=batch_size, shuffle=shuffle, num_workers=self.num_workers,
                          drop_last=shuffle and len(dataset) >= batch_size, persistent_workers=self.num_workers > 0)

    def train_dataloader(self) -> DataLoader:
        if len(self._dataset("train")) == 0:
            raise ValueError(f"no train windows of {self.pose_length} frames under {self.root} (files too short or "
                             "all static)")
        return self._loader("train", self.batch_size, shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return self._loader("val", self.batch_size, shuffle=False)

    def test_dataloader(self) -> DataLoader:
        """Whole files, one per batch. Under DDP each file is scored by exactly one process (Lightning's default
        sampler would repeat files to even out the ranks and bias the metrics)."""
        loader = self._loader("test", 1, shuffle=False)
        trainer = self.trainer
        if trainer is None or trainer.world_size == 1:
            return loader
        sampler = UnrepeatedDistributedSampler(loader.dataset, num_replicas=trainer.world_size,
                                               rank=trainer.global_rank, shuffle=False)
        return DataLoader(loader.dataset, batch_size=1, sampler=sampler, num_workers=self.num_workers)

    @property
    def stats(self) -> NormStats:
        self._dataset("train")
        return self._stats

    @property
    def word_vectors(self) -> Path | None:
        """The fastText ``.vec`` file for word embeddings (see the ``word_vectors`` argument), or None."""
        if self._word_vectors is not None:
            if not self._word_vectors.is_file():
                raise FileNotFoundError(f"word_vectors {self._word_vectors} not found (a fastText .vec text file)")
            return self._word_vectors
        shipped = self.root / WORD_VECTORS
        return shipped if shipped.is_file() else None

    @property
    def audio_feature_stats(self) -> tuple[np.ndarray, np.ndarray]:
        """(mean (D,), std (D,)) of the raw audio features over the train split; batches hold (x - mean) / std."""
        self._dataset("train")
        return self._feature_stats

    @property
    def vocab(self) -> Vocabulary:
        self._dataset("train")
        return self._vocab

    @property
    def vocab_size(self) -> int:
        return len(self.vocab)

    @property
    def face_names(self) -> list[str]:
        self._dataset("train")
        return list(self._face_names)

    @property
    def audio_dim(self) -> int:
        return self.audio_encoder.dim

    @property
    def pose_fps(self) -> int:
        return POSE_FPS

    @property
    def speaker_ids(self) -> list[int]:
        return list(self.speakers)
