"""A run that another plan has already made is reused, not retrained: Table 3's ``hip`` row is Table 1's ``hip``
when both resolve to the same config, seed and thread limit.

A run's identity (``run_key``) is the SHA-256 of its resolved config without the ``run_name`` line and the
``# lightning.pytorch`` header, with the seed the run trains under (``--seed_everything k``, else the recipe's; its
stages always train under the recipe's seed, which the config holds) and its CPU thread limit (threads change float
summation order). The runner writes it to ``run_key.json`` when a run starts. A finished run (``test_metrics.json``)
with the same key, anywhere in the same runs folder, gives its result files to the new run folder, which records
where they came from (``reused_from`` in ``run_key.json``).
Twins are looked up in one runs folder only, since recipes' relative data paths are read from the working directory.
"""
from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

from hipkit.atomic import atomic_path, atomic_write_text

KEY_FILE = "run_key.json"
RESULT_FILES = ("test_metrics.json", "test_file_states.pt", "evaluator.json")  # what a table reads of a run


def run_key(config: str, seed: int | None, recipe_seed: int | None, threads: int | None) -> dict:
    """{"config_sha256", "seed", "threads"}: ``seed`` None means the recipe's own ``recipe_seed``; ``threads`` None
    means torch's default."""
    lines = [line for line in config.splitlines() if not line.startswith(("#", "run_name:"))]
    digest = hashlib.sha256("\n".join(lines).encode()).hexdigest()
    return {"config_sha256": digest, "seed": recipe_seed if seed is None else seed, "threads": threads}


def _same(saved: dict, key: dict) -> bool:
    return all(saved.get(name) == value for name, value in key.items())


def find_twin(root: Path, key: dict, run_dir: Path) -> Path | None:
    """A finished run under ``root`` (other than ``run_dir``) with this key, made from scratch (not itself reused)."""
    for path in sorted(Path(root).glob(f"**/{KEY_FILE}")):
        twin = path.parent
        if twin == run_dir or not (twin / RESULT_FILES[0]).is_file():
            continue
        try:
            saved = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(saved, dict) and "reused_from" not in saved and _same(saved, key):
            return twin
    return None


def write_key(run_dir: Path, key: dict) -> None:
    atomic_write_text(Path(run_dir) / KEY_FILE, json.dumps(key, indent=2) + "\n")


def reuse(twin: Path, run_dir: Path, key: dict) -> None:
    """Record the twin in ``run_key.json``, then copy its result files into ``run_dir`` (each atomically; the metrics
    file last, since it marks the run finished)."""
    write_key(run_dir, {**key, "reused_from": str(twin)})
    for name in (*RESULT_FILES[1:], RESULT_FILES[0]):
        if (twin / name).is_file():
            with atomic_path(Path(run_dir) / name) as target:
                shutil.copyfile(twin / name, target)
