"""The paired bootstrap of one-run rows against the reference run, over their test files (``stats`` module docstring).

Each run's ``test_file_states.pt`` (``hipkit.systems.file_states``) must hold the same files as the reference's and
reproduce its ``test_metrics.json`` on all of them (else the states belong to another test). Both runs are
resampled with the same draws of the files sorted by name, and every metric is recomputed from the drawn files'
summed states. A run's resampled values are kept in ``<run>/test_bootstrap.pt`` (``torch.load(weights_only=True)``:
``{"meta": {states_sha256, seed, resamples, files}, "values": {metric key: (resamples,) float64}}``) and reused
while the states file, the seed, the number of resamples and the files are unchanged: an FGD value costs one
``sqrtm`` of a D x D matrix (D = 300; slower when fewer windows than D make it singular), so 2000 resamples cost
minutes per run. A run tested over K samples per file (``--test_samples K``) logs means over the samples and keeps
every sample's states: a resample draws a file with all its samples, and the value is the mean over the samples of
the metric on the drawn files (K Fréchet distances per resample). The resampling runs with one BLAS thread: on a
busy 2-core machine several threads per ``sqrtm`` were many times slower.
"""
from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from threadpoolctl import threadpool_limits

from hipkit.ablation import stats
from hipkit.ablation.stats import BOOTSTRAP, PValue
from hipkit.atomic import atomic_path
from hipkit.systems.file_states import FILE_NAME as STATES_FILE
from hipkit.systems.file_states import SAMPLE_DIVERSITY_KEY, FileStates

CACHE_FILE = "test_bootstrap.pt"
REPRODUCE_TOLERANCE = 1e-6  # relative: test_metrics.json holds float32 roundings of the float64 values


@dataclass
class _Run:
    folder: Path
    states: FileStates
    sha256: str  # of its test_file_states.pt


def _load(folder: Path) -> _Run | str:
    """The run's per-file states, or why there are none."""
    path = folder / STATES_FILE
    if not path.is_file():
        return f"no {STATES_FILE} in {folder}"
    try:
        states = FileStates.load(path)
    except ValueError as error:
        return str(error)
    logged = folder / "test_metrics.json"
    if not states.samples and logged.is_file() and SAMPLE_DIVERSITY_KEY in json.loads(logged.read_text()):
        return (f"{path} holds one sample's states, but the run was tested over several samples per file "
                f"({SAMPLE_DIVERSITY_KEY} logged): a file written before every sample's states were kept; test it "
                "again")
    return _Run(folder, states, hashlib.sha256(path.read_bytes()).hexdigest())


def _whole(run: _Run, key: str, logged: float) -> float | str:
    """The metric on all files (in test order: bit for bit the logged total), or why it cannot be used."""
    where = run.folder / STATES_FILE
    if key not in run.states.metrics:
        return f"no per-file states of {key} in {where}"
    try:
        value = run.states.value(key, list(run.states.files))
    except ValueError as error:
        return f"{where}: {key}: {error}"
    if not (math.isclose(value, logged, rel_tol=REPRODUCE_TOLERANCE, abs_tol=1e-12)
            or math.isnan(value) and math.isnan(logged)):
        return f"{where} gives {key} = {value:.6g}, test_metrics.json {logged:.6g}: not this test's"
    return value


def _read_cache(path: Path, meta: dict) -> dict[str, torch.Tensor]:
    """The cached values of the run if they were drawn as ``meta`` says, else {}."""
    try:
        cache = torch.load(path, weights_only=True) if path.is_file() else None
    except Exception:  # noqa: BLE001 - an unreadable cache is recomputed
        cache = None
    return dict(cache["values"]) if isinstance(cache, dict) and cache.get("meta") == meta else {}


class PairedFiles:
    """Paired bootstraps of runs against one reference run; states and resampled values are loaded once."""

    def __init__(self, reference: Path) -> None:
        self.reference = reference
        self._runs: dict[Path, _Run | str] = {}
        self._values: dict[tuple[Path, str], np.ndarray] = {}

    def _run(self, folder: Path) -> _Run | str:
        if folder not in self._runs:
            self._runs[folder] = _load(folder)
        return self._runs[folder]

    def _resampled(self, run: _Run, key: str, names: list[str]) -> np.ndarray:
        """(resamples,) values of ``key`` on the seeded draws of ``names``, from the cache or computed."""
        if (run.folder, key) not in self._values:
            meta = {"states_sha256": run.sha256, "seed": stats.BOOTSTRAP_SEED,
                    "resamples": stats.BOOTSTRAP_RESAMPLES, "files": names}
            path = run.folder / CACHE_FILE
            cache = _read_cache(path, meta)
            if key not in cache:
                start = time.perf_counter()
                with threadpool_limits(1):
                    cache[key] = torch.from_numpy(stats.bootstrap_values(
                        lambda indices: run.states.value(key, [names[i] for i in indices]),
                        stats.resample_indices(len(names))))
                print(f"[table] {run.folder}: {key} on {stats.BOOTSTRAP_RESAMPLES} resamples of {len(names)} files "
                      f"in {time.perf_counter() - start:.1f} s", flush=True)
                with atomic_path(path) as temp:
                    torch.save({"meta": meta, "values": cache}, temp)
            self._values[run.folder, key] = cache[key].numpy()
        return self._values[run.folder, key]

    def p(self, folder: Path, key: str, logged: float, logged_reference: float) -> PValue:
        """The p-value of the delta of ``key`` between the run in ``folder`` and the reference run; ``logged``:
        their values in test_metrics.json."""
        row, ref = self._run(folder), self._run(self.reference)
        for run in (row, ref):
            if isinstance(run, str):
                return PValue(BOOTSTRAP, None, run)
        if set(row.states.files) != set(ref.states.files):
            common = len(set(row.states.files) & set(ref.states.files))
            return PValue(BOOTSTRAP, None, f"{folder} and {self.reference} were tested on different files "
                                           f"({len(row.states.files)} and {len(ref.states.files)}, {common} in common)")
        whole = _whole(row, key, logged), _whole(ref, key, logged_reference)
        for value in whole:
            if isinstance(value, str):
                return PValue(BOOTSTRAP, None, value)
        if row.states.metrics[key] != ref.states.metrics[key]:
            return PValue(BOOTSTRAP, None, f"{key} is computed differently ({row.states.metrics[key]} vs "
                                           f"{ref.states.metrics[key]})")
        names = sorted(row.states.files)
        return stats.paired_bootstrap(self._resampled(row, key, names), self._resampled(ref, key, names),
                                      whole[0] - whole[1])


def delta_test(values: list[float], reference: list[float], dirs: list[Path], key: str,
               paired: PairedFiles | None, scale: float = 1.0) -> PValue:
    """The p-value of mean(values) - mean(reference): Welch over seeds, or, when both sides are one run (``paired``
    is the reference run's ``PairedFiles``, else None; ``dirs`` the row's run folders), the paired bootstrap over
    the test files. ``values`` are the logged values x ``scale`` (the plan metric's)."""
    if len(dirs) > 1 or paired is None:
        return stats.welch(values, reference)
    return paired.p(dirs[0], key, values[0] / scale, reference[0] / scale)
