"""A computed metric as named floats: ``metric_values(name, metric) -> {name: value}``."""
from __future__ import annotations

from torchmetrics import Metric


def metric_values(name: str, metric: Metric) -> dict[str, float]:
    """``{name: value}``, or the metric's own ``{name: value}`` when it computes several values
    (``SpeechMotionCorrelation``: SpeechMotionCorr and SpeechMotionLag)."""
    value = metric.compute()
    return {k: float(v) for k, v in value.items()} if isinstance(value, dict) else {name: float(value)}
