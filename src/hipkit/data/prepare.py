"""``prepare``: discover a BEAT-format corpus, preprocess every take into the cache, report bad files.

The plain function behind ``hipkit data prepare`` and ``BeatDataModule.prepare_data``. With
``synthesize_if_missing`` a missing ``root`` is filled with the embedded synthetic corpus first
(``hipkit.data.synth.synthesize``, progress bar). ``max_files`` keeps the first N takes of each (speaker, split)
(in type, take order) for tiny runs. Bad takes raise a ``ValueError`` naming each file and problem, or with
``skip_bad`` are left out and listed in ``PreparedCorpus.skipped`` (and the manifest, and one warning).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Hashable, TypeVar

from tqdm import tqdm

from hipkit.audio.base import AudioEncoder
from hipkit.data.beat import AUDIO_RATE, POSE_FPS, discover, preprocess
from hipkit.data.cache import PreprocessCache
from hipkit.data.synth import DEFAULT_MINUTES, MANIFEST, synthesize

BEAT_4_ENGLISH = [2, 4, 6, 8]
T = TypeVar("T")


@dataclass(frozen=True)
class CachedTake:
    """One preprocessed take: ``path`` of its cache entry."""

    stem: str
    split: str
    speaker: int  # BEAT id
    path: Path


@dataclass
class PreparedCorpus:
    cache: PreprocessCache
    takes: list[CachedTake]
    skipped: dict[str, str]


def default_audio_encoder() -> AudioEncoder:
    from hipkit.audio.librosa_features import LibrosaFeatures

    return LibrosaFeatures(fps=POSE_FPS)


def cache_settings(audio_encoder: AudioEncoder) -> dict:
    """Every value that changes a cache entry (the cache folder's key)."""
    return {"pose_fps": POSE_FPS, "audio_rate": AUDIO_RATE, "pose": "beat141-by-name", "motion_offset": "beat-line-%8",
            "positions": "fk-47-cm-no-root-translation", "face": "all-names-index%4", "audio_encoder":
            audio_encoder.settings()}


def first_per_key(items: list[T], key: Callable[[T], Hashable], max_files: int | None) -> list[T]:
    """The first ``max_files`` items of each ``key`` (e.g. (speaker, split)), in the items' order (all when None)."""
    if max_files is None:
        return items
    seen: dict[Hashable, int] = {}
    kept = []
    for item in items:
        seen[key(item)] = seen.get(key(item), 0) + 1
        if seen[key(item)] <= max_files:
            kept.append(item)
    return kept


def ensure_corpus(root: Path, synthesize_if_missing: bool, synth_minutes: float, seed: int) -> None:
    """Synthesise the embedded corpus into a missing ``root``, or explain what to do. An existing embedded corpus
    (``synth.json`` in ``root``) is completed (e.g. with ``word_vectors.vec``, which earlier hipkit versions did not
    write; ``synthesize`` does nothing when every file is there) and refused when it has another size or seed."""
    if Path(root).exists():
        if synthesize_if_missing and (Path(root) / MANIFEST).is_file():
            synthesize(Path(root), minutes=synth_minutes, seed=seed, progress=True)  # refuses another size or seed
        return
    if not synthesize_if_missing:
        raise FileNotFoundError(f"data root {root} does not exist; point `root` at a BEAT v0.2.1 folder "
                                "(<root>/<speaker>/<speaker>_<name>_<type>_<a>_<b>.bvh, ...) or set "
                                "synthesize_if_missing: true to generate the embedded corpus there")
    synthesize(Path(root), minutes=synth_minutes, seed=seed, progress=True)


def prepare(root: Path = Path("data/embedded"), cache_dir: Path = Path("data/cache"),
            speakers: list[int] = BEAT_4_ENGLISH, audio_encoder: AudioEncoder | None = None, skip_bad: bool = False,
            max_files: int | None = None, synthesize_if_missing: bool = True, synth_minutes: float = DEFAULT_MINUTES,
            seed: int = 0, progress: bool = True) -> PreparedCorpus:
    """Preprocess the takes of ``speakers`` under ``root`` into ``cache_dir`` (reusing cached takes).

    Args:
        root: corpus folder ``<root>/<speaker>/<speaker>_<name>_<type>_<a>_<b>.*``.
        cache_dir: cache root; entries go to ``<cache_dir>/beat-<settings key>/``.
        speakers: BEAT speaker ids.
        audio_encoder: per-frame audio features; None = ``LibrosaFeatures()``.
        skip_bad: skip and report bad takes instead of stopping at the first.
        max_files: keep only the first N takes of each (speaker, split).
        synthesize_if_missing: generate the embedded corpus into a missing ``root``.
        synth_minutes: size of that corpus in minutes of audio; seed: its seed.
        progress: show a progress bar.
    """
    ensure_corpus(root, synthesize_if_missing, synth_minutes, seed)
    audio_encoder = audio_encoder or default_audio_encoder()
    if audio_encoder.fps != POSE_FPS:
        raise ValueError(f"audio_encoder.fps is {audio_encoder.fps}; BEAT v1 poses are at {POSE_FPS} fps")
    cache = PreprocessCache(cache_dir, cache_settings(audio_encoder))
    files, skipped = discover(root, list(speakers))
    if skipped and not skip_bad:
        raise ValueError(f"{next(iter(skipped.values()))} (set skip_bad: true to skip and report bad files)")
    takes = []
    chosen = first_per_key(files, lambda file: (file.name.speaker, file.name.split), max_files)
    for file in tqdm(chosen, desc="preprocess BEAT", unit="take", disable=not progress):
        try:
            path, _ = cache.get_or_build(file.stem, file.paths, lambda: preprocess(file, audio_encoder))
        except (ValueError, OSError) as error:
            if not skip_bad:
                raise
            skipped[file.stem] = str(error)
            continue
        takes.append(CachedTake(file.stem, file.name.split, file.name.speaker, path))
    return finish(cache, takes, skipped, root, speakers)


def finish(cache: PreprocessCache, takes: list[CachedTake], skipped: dict[str, str], root: Path,
           speakers: list[int]) -> PreparedCorpus:
    """Warn about the skipped files, refuse an empty corpus, write the cache's manifest (last)."""
    if skipped:
        report = "\n".join(f"  {problem}" for problem in skipped.values())
        warnings.warn(f"skipped {len(skipped)} bad file(s) under {root}:\n{report}", stacklevel=3)
    if not takes:
        raise ValueError(f"no usable takes of speakers {list(speakers)} under {root}")
    cache.write_manifest([{"stem": t.stem, "split": t.split, "speaker": t.speaker, "file": t.path.name}
                          for t in takes], skipped)
    return PreparedCorpus(cache, takes, skipped)
