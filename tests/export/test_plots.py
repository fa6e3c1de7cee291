import matplotlib.image
import numpy as np
import pytest

from hipkit.export.plots import fourier_decomposition, pca_2d, periodic_part, plot_periodicity, plot_phase_manifold

T, FPS = 60, 15.0


def _sinusoids(bins, amplitudes, phases, offset=0.0):
    t = np.arange(T)
    return offset + sum(a * np.cos(2 * np.pi * b * t / T + p) for b, a, p in zip(bins, amplitudes, phases))


def test_k_sinusoids_recovered_exactly_by_k_bases():
    signal = _sinusoids([2, 5, 9], [3.0, 1.5, 0.7], [0.3, -1.0, 2.0], offset=4.0)
    np.testing.assert_allclose(periodic_part(signal, 3), signal, atol=1e-10)
    parts = fourier_decomposition(signal, 3, FPS)
    np.testing.assert_allclose(parts.non_periodic, 0.0, atol=1e-10)
    assert parts.mean == pytest.approx(4.0)
    np.testing.assert_allclose(parts.frequencies, np.array([2, 5, 9]) * FPS / T)  # strongest first
    np.testing.assert_allclose(parts.bases[1], _sinusoids([5], [1.5], [-1.0]), atol=1e-10)


def test_fewer_bases_leave_the_weakest_sinusoid_in_the_rest():
    signal = _sinusoids([2, 5, 9], [3.0, 1.5, 0.7], [0.3, -1.0, 2.0], offset=4.0)
    parts = fourier_decomposition(signal, 2)
    np.testing.assert_allclose(parts.non_periodic, _sinusoids([9], [0.7], [2.0]), atol=1e-10)
    np.testing.assert_allclose(parts.periodic + parts.non_periodic, signal)


def test_nyquist_bin_is_a_valid_basis():
    signal = 2.0 * (-1.0) ** np.arange(T)
    np.testing.assert_allclose(periodic_part(signal, 1), signal, atol=1e-10)


def test_decomposition_errors():
    with pytest.raises(ValueError, match=r"bases must be in 1..30"):
        periodic_part(np.zeros(T), 31)
    with pytest.raises(ValueError, match=r"signal must be \(T >= 2,\)"):
        periodic_part(np.zeros((T, 2)), 1)


def test_pca_2d_matches_covariance_eigenvectors_up_to_sign():
    rng = np.random.default_rng(0)
    features = rng.normal(size=(200, 6)) @ np.diag([5.0, 3.0, 1.0, 0.5, 0.2, 0.1]) @ rng.normal(size=(6, 6)) + 7.0
    points = pca_2d(features)
    centred = features - features.mean(axis=0)
    values, vectors = np.linalg.eigh(np.cov(centred, rowvar=False))
    expected = centred @ vectors[:, ::-1][:, :2]
    for k in range(2):
        sign = np.sign(points[:, k] @ expected[:, k])
        np.testing.assert_allclose(points[:, k], sign * expected[:, k], atol=1e-8)
    np.testing.assert_allclose(points.var(axis=0, ddof=1), values[::-1][:2], rtol=1e-8)


def test_pca_2d_rejects_bad_shape():
    with pytest.raises(ValueError, match=r"pca_2d: features must be \(N >= 2, D >= 2\)"):
        pca_2d(np.zeros((5,)))


def test_plots_write_pngs(tmp_path):
    signal = _sinusoids([3, 7], [2.0, 1.0], [0.0, 1.0]) + np.random.default_rng(1).normal(0, 0.3, T)
    parts = plot_periodicity(signal, FPS, 2, tmp_path / "fig2.png", title="RightHand y")
    np.testing.assert_allclose(parts.periodic + parts.non_periodic, signal)
    assert matplotlib.image.imread(tmp_path / "fig2.png").shape[:2] == (960, 960)
    angle = np.linspace(0, 6 * np.pi, 90)
    features = np.stack([np.sin(angle), np.cos(angle), 0.1 * np.sin(2 * angle), 0.1 * np.cos(2 * angle)], axis=1)
    points = plot_phase_manifold(features, None, tmp_path / "fig7.png")
    np.testing.assert_allclose(np.hypot(points[:, 0], points[:, 1]), 1.0, atol=0.02)  # the circle survives
    assert matplotlib.image.imread(tmp_path / "fig7.png").ndim == 3
    with pytest.raises(ValueError, match=r"labels must be \(90,\)"):
        plot_phase_manifold(features, np.zeros(3), tmp_path / "bad.png")
    assert not (tmp_path / "bad.png").exists()
