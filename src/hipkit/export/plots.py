"""The paper's analysis figures as PNGs: Fig. 2 (periodic / non-periodic split of a joint trajectory) and
Fig. 7 (the PD phase manifold in a 2D PCA projection).

Fig. 2 (HIP §III-A): a trajectory (T,) is fitted with its ``k`` strongest Fourier bases (rFFT bins 1..T/2 ranked
by magnitude); periodic part = mean + the sum of those bases, non-periodic part = trajectory - periodic part.
Fidelity notes: the paper does not say how the k bases are chosen nor whether the mean counts as one; here the
mean (DC bin) always belongs to the periodic part and is not one of the k, so the non-periodic part is centred
on 0 as the paper describes. The figure's red/blue marking of non-periodic/periodic stretches is not reproduced.

Fig. 7: features (N, 2K) (``PhaseParameters.manifold()``, per frame) projected on their first two principal
axes; consecutive points are joined by a thin line (the paper's "adjacent points and directions").
"""
from __future__ import annotations

import os
from typing import NamedTuple

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from hipkit.atomic import atomic_path


class PeriodicDecomposition(NamedTuple):
    """``signal`` (T,) = ``periodic`` + ``non_periodic``; ``periodic`` = ``mean`` + ``bases``.sum(0).

    ``bases`` (k, T) one sinusoid per kept rFFT bin, ``frequencies`` (k,) in Hz, strongest first.
    """

    signal: np.ndarray
    mean: float
    bases: np.ndarray
    frequencies: np.ndarray
    periodic: np.ndarray
    non_periodic: np.ndarray


def fourier_decomposition(signal: np.ndarray, bases: int, fps: float = 1.0) -> PeriodicDecomposition:
    """(T,) -> ``PeriodicDecomposition`` with the ``bases`` strongest non-DC rFFT components (ties: lower bin)."""
    signal = np.asarray(signal, dtype=np.float64)
    if signal.ndim != 1 or len(signal) < 2 or not np.isfinite(signal).all():
        raise ValueError(f"fourier_decomposition: signal must be (T >= 2,) finite values, got shape {signal.shape}")
    available = len(signal) // 2
    if not 1 <= bases <= available:
        raise ValueError(f"fourier_decomposition: bases must be in 1..{available} (T // 2) for T={len(signal)}, "
                         f"got {bases}")
    spectrum = np.fft.rfft(signal)
    bins = 1 + np.argsort(-np.abs(spectrum[1:]), kind="stable")[:bases]
    components = np.zeros((bases, len(spectrum)), dtype=complex)
    components[np.arange(bases), bins] = spectrum[bins]
    waves = np.fft.irfft(components, n=len(signal), axis=1)
    mean = float(spectrum[0].real / len(signal))
    periodic = mean + waves.sum(axis=0)
    return PeriodicDecomposition(signal, mean, waves, bins * fps / len(signal), periodic, signal - periodic)


def periodic_part(signal: np.ndarray, bases: int) -> np.ndarray:
    """(T,) -> (T,): mean + the ``bases`` strongest Fourier bases of ``signal``."""
    return fourier_decomposition(signal, bases).periodic


def pca_2d(features: np.ndarray) -> np.ndarray:
    """(N, D) -> (N, 2) coordinates on the first two principal axes (centred; each axis' sign fixed so that its
    largest-magnitude loading is positive)."""
    features = np.asarray(features, dtype=np.float64)
    if features.ndim != 2 or features.shape[0] < 2 or features.shape[1] < 2 or not np.isfinite(features).all():
        raise ValueError(f"pca_2d: features must be (N >= 2, D >= 2) finite values, got {features.shape}")
    centred = features - features.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    axes = vt[:2]
    axes *= np.sign(axes[np.arange(2), np.abs(axes).argmax(axis=1)])[:, None]
    return centred @ axes.T


def _save(figure: Figure, path: str | os.PathLike) -> None:
    FigureCanvasAgg(figure)
    with atomic_path(path, suffix=".png") as temp:
        figure.savefig(temp, format="png", dpi=120)


def plot_periodicity(signal: np.ndarray, fps: float, bases: int, path: str | os.PathLike,
                     title: str = "joint trajectory") -> PeriodicDecomposition:
    """Fig. 2 for ``signal`` (T,) at ``fps``: trajectory, periodic part, its bases, non-periodic part -> PNG."""
    parts = fourier_decomposition(signal, bases, fps)
    time = np.arange(len(parts.signal)) / fps
    figure = Figure(figsize=(8, 8), layout="constrained")
    rows = figure.subplots(4, 1, sharex=True)
    rows[0].plot(time, parts.signal, color="black")
    rows[0].set_title(f"(a) {title}")
    rows[1].plot(time, parts.periodic, color="tab:blue")
    rows[1].set_title(f"(b) periodic part: mean + {bases} Fourier bases")
    for wave, frequency in zip(parts.bases, parts.frequencies):
        rows[2].plot(time, wave, label=f"{frequency:.2f} Hz")
    rows[2].set_title("(c) Fourier bases")
    rows[2].legend(fontsize="small", ncols=min(bases, 4), loc="upper right")
    rows[3].plot(time, parts.non_periodic, color="tab:red")
    rows[3].axhline(0.0, color="gray", linewidth=0.5)
    rows[3].set_title("(d) non-periodic part = (a) - (b)")
    rows[3].set_xlabel("time (s)")
    _save(figure, path)
    return parts


def plot_phase_manifold(features: np.ndarray, labels: np.ndarray | None, path: str | os.PathLike,
                        title: str = "phase manifold (PCA)") -> np.ndarray:
    """Fig. 7: ``features`` (N, 2K) -> PNG of their 2D PCA; colour by ``labels`` (N,) or by order. Returns (N, 2)."""
    points = pca_2d(features)
    figure = Figure(figsize=(6, 6), layout="constrained")
    axis = figure.subplots()
    axis.plot(points[:, 0], points[:, 1], color="tab:blue", linewidth=0.5, alpha=0.6)
    if labels is None:
        dots = axis.scatter(points[:, 0], points[:, 1], c=np.arange(len(points)), cmap="viridis", s=8)
        figure.colorbar(dots, ax=axis, label="frame")
    else:
        labels = np.asarray(labels)
        if labels.shape != (len(points),):
            raise ValueError(f"plot_phase_manifold: labels must be ({len(points)},), got {labels.shape}")
        for value in np.unique(labels):
            chosen = labels == value
            axis.scatter(points[chosen, 0], points[chosen, 1], s=8, label=str(value))
        axis.legend(fontsize="small")
    axis.set(title=title, xlabel="PC 1", ylabel="PC 2", aspect="equal")
    _save(figure, path)
    return points
