"""Per-file metric states of a test: a run's test metrics recomputed on any list of its test files (for the paired
bootstrap of ``hipkit.ablation.stats``).

Every metric of ``GestureEvaluation`` accumulates sums (FGD: float64 feature sums, outer-product sums and window
counts; the others a float64 numerator and denominator), so the value of a list of files is the metric's
``compute`` on the sums of the files' states. ``hipkit fit|test`` writes them next to ``test_metrics.json`` as
``runs/<run>/test_file_states.pt``, loadable with ``torch.load(path, weights_only=True)``::

    {"format": 2,
     "metrics": {"test/FGD": {"kind": "fgd", "mode": "official"}, "test/SRGR": {"kind": "ratio"}, ...},
     "files": {"<file name>": {"test/FGD": {"real_sum": (D,), "real_outer": (D, D), "real_n": (),
                                           "fake_sum": (D,), "fake_outer": (D, D), "fake_n": ()},
                               "test/SRGR": {"numerator": (), "denominator": ()}, ...}, ...},
     "samples": [{"<file name>": {...}, ...}, ...]}   # samples 1..K-1 of a --test_samples K test; [] for K = 1

``files`` is in test order (dataset order) and holds what each file alone added (float64 CPU tensors): summing
every file's states in that order reproduces the logged totals bit for bit. Kept are the metrics whose value is
known from their states: ``ratio`` = a ``SumRatio`` (numerator / denominator), ``fgd`` = ``FGD`` (mean and
covariance from the sums, then the Fréchet distance in ``mode``), ``speech_motion`` = ``SpeechMotionCorrelation``
(per-lag sums; one key per value it logs, ``test/SpeechMotionCorr`` and ``test/SpeechMotionLag``, each with the
metric's states and ``{"output": ..., "fps": ...}`` in its spec). A file is one test batch holding one dataset item
(BEAT's whole-file test batches), named by the dataset's ``tracks[i].name`` (``item<i>`` without one).

A test over K samples per file (``--test_samples K``) keeps ``files`` for sample 0 and ``samples`` for samples
1..K-1, each with the same files: the value on a list of files is then the mean over the K samples of the metric on
those files, as the test logs it, so a resample draws a file with all its samples. Format 1 files (no ``samples``)
still load.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import torch
from torch import nn
from torch.utils.data import DataLoader, IterableDataset
from torchmetrics import Metric

from hipkit.atomic import atomic_path
from hipkit.metrics.fgd import FGD
from hipkit.metrics.ratio import SumRatio
from hipkit.metrics.speech_motion import SpeechMotionCorrelation, speech_motion_values

FILE_NAME = "test_file_states.pt"
FORMAT = 2
READABLE_FORMATS = (1, 2)  # format 1: one sample per file, no "samples"
SAMPLE_DIVERSITY_KEY = "test/SampleDiversity"  # logged only by a test over several samples per file
States = dict[str, torch.Tensor]  # {state name: tensor} of one metric
Files = dict[str, dict[str, States]]  # {file name: {metric key: states}}


def recompute_specs(name: str, metric: Metric) -> dict[str, dict]:
    """{logged name: how its value follows from ``metric``'s summed states}; {} when that is not known."""
    if type(metric).compute is FGD.compute:
        return {name: {"kind": "fgd", "mode": metric.mode}}
    if type(metric).compute is SumRatio.compute:
        return {name: {"kind": "ratio"}}
    if type(metric).compute is SpeechMotionCorrelation.compute:
        return {output: {"kind": "speech_motion", "output": output, "fps": float(metric.fps)}
                for output in ("SpeechMotionCorr", "SpeechMotionLag")}
    return {}


class _StatesOnly(nn.Module):
    """Stands in for the FGD encoder when only ``compute`` (from states) is called."""

    def __init__(self, num_features: int) -> None:
        super().__init__()
        self.num_features = num_features


class _Ratio(SumRatio):
    """A ``SumRatio`` that only computes from given states."""

    nothing_scored = "the files give it no data (denominator 0)"

    def update(self) -> None:
        raise NotImplementedError("_Ratio only computes from summed states")


def metric_value(spec: dict, states: States) -> float:
    """The metric's value from its summed states, by the metric's own ``compute``; ValueError when undefined."""
    if spec["kind"] == "fgd":
        metric: Metric = FGD(_StatesOnly(int(states["real_sum"].shape[0])), mode=spec["mode"])
    elif spec["kind"] == "ratio":
        metric = _Ratio()
    elif spec["kind"] == "speech_motion":
        return float(speech_motion_values(states["products"], states["pairs"], spec["fps"])[spec["output"]])
    else:
        raise ValueError(f"unknown metric kind {spec['kind']!r}; known: fgd, ratio, speech_motion")
    for name, value in states.items():
        setattr(metric, name, value)
    return float(type(metric).compute(metric))  # the class's compute: torchmetrics' wrapper wants an update first


def summed(files: Files, key: str, names: Sequence[str]) -> States:
    """The states of metric ``key`` summed over ``names`` in order (a name may repeat: a resample)."""
    total: States | None = None
    for name in names:
        states = files[name].get(key)
        if states is not None:
            total = dict(states) if total is None else {s: total[s] + v for s, v in states.items()}
    if total is None:
        raise ValueError(f"no file of the {len(names)} given has states of {key}")
    return total


@dataclass
class FileStates:
    """{metric key: recompute spec}, {file name: {metric key: states}} of sample 0 and the same of samples 1..K-1
    (format in the module docstring)."""

    metrics: dict[str, dict]
    files: Files
    samples: list[Files] = field(default_factory=list)  # samples 1..K-1, each over the same files

    @classmethod
    def from_evaluation(cls, metrics: dict[str, Metric], files: dict[str, dict[str, States]],
                        prefix: str, samples: Sequence[dict[str, dict[str, States]]] = ()) -> FileStates:
        """From ``files`` = {file name: {metric name: states}} of the evaluation's ``metrics`` (and ``samples``, the
        same of samples 1..K-1); keys get ``prefix`` (the logged name, e.g. ``test/FGD``); metrics without a
        recompute spec are left out."""
        outputs = {prefix + key: (name, spec) for name, metric in metrics.items()
                   for key, spec in recompute_specs(name, metric).items()}

        def keyed(per_file: dict[str, dict[str, States]]) -> Files:
            return {file: {key: per_metric[name] for key, (name, _) in outputs.items() if name in per_metric}
                    for file, per_metric in per_file.items()}

        return cls({key: spec for key, (_, spec) in outputs.items()}, keyed(files), [keyed(s) for s in samples])

    def value(self, key: str, names: Sequence[str]) -> float:
        """The metric on ``names``: with several samples per file, its mean over the samples (as the test logs it)."""
        values = [metric_value(self.metrics[key], summed(files, key, names))
                  for files in (self.files, *self.samples)]
        return values[0] if len(values) == 1 else float(torch.tensor(values, dtype=torch.float64).mean())

    def values(self) -> dict[str, float]:
        """Every metric on all files: the logged test metrics."""
        return {key: self.value(key, list(self.files)) for key in self.metrics}

    def save(self, path: Path) -> None:
        with atomic_path(path) as temp:
            torch.save({"format": FORMAT, "metrics": self.metrics, "files": self.files, "samples": self.samples},
                       temp)

    @classmethod
    def load(cls, path: Path) -> FileStates:
        """Read and check a saved file; ValueError naming the file and the field when it does not fit."""
        try:
            raw = torch.load(path, weights_only=True)
        except Exception as error:  # noqa: BLE001 - any unreadable file is reported the same way
            raise ValueError(f"{path}: cannot read per-file states: {error}") from error
        if not isinstance(raw, dict) or raw.get("format") not in READABLE_FORMATS:
            raise ValueError(f"{path}: expected a dict with format {' or '.join(map(str, READABLE_FORMATS))}, got "
                             f"{raw.get('format') if isinstance(raw, dict) else type(raw).__name__}")
        metrics, files, samples = raw.get("metrics"), raw.get("files"), raw.get("samples", [])
        if not isinstance(metrics, dict) or not all(isinstance(s, dict) and "kind" in s for s in metrics.values()):
            raise ValueError(f"{path}: metrics: expected {{metric key: {{kind: ...}}}}")
        if not isinstance(files, dict) or not files:
            raise ValueError(f"{path}: files: expected a non-empty {{file name: {{metric key: states}}}}")
        if not isinstance(samples, list):
            raise ValueError(f"{path}: samples: expected a list of {{file name: {{metric key: states}}}}")
        for where, per_file in [("files", files), *((f"samples[{i}]", s) for i, s in enumerate(samples))]:
            if not isinstance(per_file, dict) or set(per_file) != set(files):
                raise ValueError(f"{path}: {where}: expected the files of 'files' ({len(files)})")
            for name, per_metric in per_file.items():
                if not isinstance(per_metric, dict) or not all(isinstance(v, dict) for v in per_metric.values()):
                    raise ValueError(f"{path}: {where}.{name}: expected {{metric key: {{state: tensor}}}}")
                for key, states in per_metric.items():
                    if key not in metrics or not all(isinstance(v, torch.Tensor) for v in states.values()):
                        raise ValueError(f"{path}: {where}.{name}.{key}: expected tensors of a metric listed in "
                                         "metrics")
        return cls(metrics, files, samples)


def write(folder: Path, states: FileStates | None) -> None:
    """Save ``states`` as ``<folder>/test_file_states.pt``; with None remove an older file (it would belong to
    another test)."""
    path = Path(folder) / FILE_NAME
    if states is None:
        path.unlink(missing_ok=True)
    else:
        states.save(path)


def batch_files(loaders: object) -> list[tuple[int, str]] | None:
    """(dataset index, file name) of each batch of a test loader, or None when the test is not one dataset item
    per batch of a single map-style loader in a fixed order (then no per-file states are kept)."""
    if not isinstance(loaders, DataLoader) or isinstance(loaders.dataset, IterableDataset):
        return None

    def order() -> list[list[int]]:
        if loaders.batch_sampler is None:  # batch_size=None: every dataset item is a batch
            return [[i] for i in loaders.sampler]
        return [list(indices) for indices in loaders.batch_sampler]

    batches = order()
    if any(len(indices) != 1 for indices in batches) or order() != batches:  # a shuffled order changes per pass
        return None
    tracks = getattr(loaders.dataset, "tracks", None)
    return [(i, str(tracks[i].name) if tracks is not None else f"item{i}") for [i] in batches]


def gather(files: dict[tuple[int, str], dict]) -> dict[str, dict]:
    """{(dataset index, name): states} of this process -> {name: states} of all processes, in dataset order."""
    if torch.distributed.is_available() and torch.distributed.is_initialized():
        parts: list = [None] * torch.distributed.get_world_size()
        torch.distributed.all_gather_object(parts, files)
        files = {k: v for part in parts for k, v in part.items()}
    return {name: states for (_, name), states in sorted(files.items(), key=lambda item: item[0][0])}
