"""Fréchet distance between two Gaussian feature distributions (as BEAT's and EMAGE's FGD code compute it).

d² = ‖μ₁ − μ₂‖² + tr Σ₁ + tr Σ₂ − 2 tr √(Σ₁Σ₂), Σ unbiased (n − 1).

Modes:
- ``"official"``: BEAT v1 / EMAGE ``FIDCalculator``: ``scipy.linalg.sqrtm(Σ₁Σ₂)``; if that is not finite, add
  1e-6·I to both covariances and retry; a complex result whose diagonal has an imaginary part > 1e-3 is an error,
  for which the official code returns 1e10 (we do the same); otherwise the real part is used.
- ``"corrected"``: float64 eigen-decomposition: tr √(Σ₁Σ₂) = Σ √λ(√Σ₁ Σ₂ √Σ₁), with the symmetric PSD form and
  negative round-off eigenvalues clipped to 0 (no eps, no failure value).
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from hipkit.metrics.modes import check_mode

OFFICIAL_EPS = 1e-6
OFFICIAL_IMAG_TOL = 1e-3
OFFICIAL_FAILURE_VALUE = 1e10


def feature_statistics(feats: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """feats (n, D) -> mean (D,), unbiased covariance (D, D), both float64. Needs n ≥ 2."""
    feats = np.asarray(feats, dtype=np.float64)
    if feats.ndim != 2:
        raise ValueError(f"features must be (n, D), got shape {feats.shape}")
    if feats.shape[0] < 2:
        raise ValueError(f"a covariance needs at least 2 feature rows, got {feats.shape[0]}")
    return feats.mean(axis=0), np.cov(feats, rowvar=False)


def _trace_sqrt_official(cov_a: np.ndarray, cov_b: np.ndarray) -> float | None:
    covmean = scipy.linalg.sqrtm(cov_a @ cov_b)
    if not np.isfinite(covmean).all():
        offset = np.eye(cov_a.shape[0]) * OFFICIAL_EPS
        covmean = scipy.linalg.sqrtm((cov_a + offset) @ (cov_b + offset))
    if np.iscomplexobj(covmean):
        if np.max(np.abs(np.diagonal(covmean).imag)) > OFFICIAL_IMAG_TOL:
            return None
        covmean = covmean.real
    return float(np.trace(covmean))


def _psd_sqrt(cov: np.ndarray) -> np.ndarray:
    values, vectors = np.linalg.eigh(cov)
    return (vectors * np.sqrt(np.clip(values, 0.0, None))) @ vectors.T


def _trace_sqrt_corrected(cov_a: np.ndarray, cov_b: np.ndarray) -> float:
    root_a = _psd_sqrt(cov_a)
    product = root_a @ cov_b @ root_a
    values = np.linalg.eigvalsh((product + product.T) / 2)
    return float(np.sqrt(np.clip(values, 0.0, None)).sum())


def frechet_distance_from_statistics(
    mean_a: np.ndarray, cov_a: np.ndarray, mean_b: np.ndarray, cov_b: np.ndarray, mode: str = "official"
) -> float:
    """Fréchet distance of N(mean_a (D,), cov_a (D, D)) and N(mean_b, cov_b)."""
    check_mode(mode)
    mean_a, mean_b = np.asarray(mean_a, np.float64), np.asarray(mean_b, np.float64)
    cov_a, cov_b = np.asarray(cov_a, np.float64), np.asarray(cov_b, np.float64)
    if mean_a.shape != mean_b.shape or cov_a.shape != cov_b.shape or cov_a.shape != mean_a.shape * 2:
        raise ValueError(
            f"feature widths differ: means {mean_a.shape} vs {mean_b.shape}, covariances {cov_a.shape} vs {cov_b.shape}"
        )
    diff = mean_a - mean_b
    if mode == "official":
        trace_sqrt = _trace_sqrt_official(cov_a, cov_b)
        if trace_sqrt is None:
            return OFFICIAL_FAILURE_VALUE
    else:
        trace_sqrt = _trace_sqrt_corrected(cov_a, cov_b)
    return float(diff @ diff + np.trace(cov_a) + np.trace(cov_b) - 2.0 * trace_sqrt)


def frechet_distance(feats_a: np.ndarray, feats_b: np.ndarray, mode: str = "official") -> float:
    """Fréchet distance between feature sets feats_a (n_a, D) and feats_b (n_b, D); n ≥ 2 each."""
    feats_a, feats_b = np.asarray(feats_a), np.asarray(feats_b)
    if feats_a.ndim != 2 or feats_b.ndim != 2 or feats_a.shape[1] != feats_b.shape[1]:
        raise ValueError(f"features must be (n, D) with the same D, got {feats_a.shape} and {feats_b.shape}")
    return frechet_distance_from_statistics(*feature_statistics(feats_a), *feature_statistics(feats_b), mode=mode)
