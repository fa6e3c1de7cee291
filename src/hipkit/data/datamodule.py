"""``BeatDataModule``: BEAT v1 (or the embedded BEAT-format corpus) as batches of docs/ARCHITECTURE.md.

``prepare_data`` synthesises a missing root (when allowed) and fills the preprocessing cache (``hipkit.data.prepare``);
``setup`` and the loaders are ``CachedCorpusDataModule``'s: 34-frame windows, stride 10, static windows dropped
(``check_pose_diff``), whole test files.

Batch keys: pose (B, T, 141) normalised, positions (B, T, 47, 3) cm, face (B, T, F) normalised ARKit blendshapes,
and the shared keys of ``hipkit.data.corpus_datamodule``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Literal

from hipkit.audio.base import AudioEncoder
from hipkit.data.annotations import face_names_for
from hipkit.data.corpus_datamodule import CachedCorpusDataModule
from hipkit.data.layout import BEAT
from hipkit.data.prepare import BEAT_4_ENGLISH, POSE_FPS, PreparedCorpus, default_audio_encoder, prepare
from hipkit.data.synth import DEFAULT_MINUTES


class BeatDataModule(CachedCorpusDataModule):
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

    layout, drop_static = BEAT, True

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
        if face_dims not in (51, 52):
            raise ValueError(f"face_dims must be 51 (without tongueOut) or 52, got {face_dims}")
        super().__init__(root, cache_dir, speakers, audio_encoder or default_audio_encoder(), pose_length, stride,
                         batch_size, num_workers, norm, skip_bad, max_files, word_vectors)
        self.synthesize_if_missing, self.synth_minutes, self.seed = synthesize_if_missing, synth_minutes, seed
        self.face_dims = face_dims

    def _prepare(self, progress: bool) -> PreparedCorpus:
        return prepare(self.root, self.cache_dir, self.speakers, self.audio_encoder, skip_bad=self.skip_bad,
                       max_files=self.max_files, synthesize_if_missing=self.synthesize_if_missing,
                       synth_minutes=self.synth_minutes, seed=self.seed, progress=progress)

    def _select_face_names(self, file_names: list[str]) -> list[str]:
        return face_names_for(file_names, self.face_dims)

    @property
    def pose_fps(self) -> int:
        return POSE_FPS
