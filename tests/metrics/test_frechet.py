import numpy as np
import pytest
import scipy.linalg

from hipkit.metrics import frechet
from hipkit.metrics.frechet import frechet_distance, frechet_distance_from_statistics


def scipy_reference(a: np.ndarray, b: np.ndarray) -> float:
    mu_a, mu_b = a.mean(0), b.mean(0)
    cov_a, cov_b = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    covmean = scipy.linalg.sqrtm(cov_a @ cov_b).real
    return float(((mu_a - mu_b) ** 2).sum() + np.trace(cov_a) + np.trace(cov_b) - 2 * np.trace(covmean))


@pytest.mark.parametrize("mode", ["official", "corrected"])
def test_matches_scipy_on_random_features(mode):
    rng = np.random.default_rng(0)
    a = rng.normal(size=(200, 8))
    b = rng.normal(loc=0.5, scale=2.0, size=(150, 8)) @ rng.normal(size=(8, 8))
    assert frechet_distance(a, b, mode) == pytest.approx(scipy_reference(a, b), rel=1e-9)


@pytest.mark.parametrize("mode", ["official", "corrected"])
def test_matches_scipy_on_near_singular_features(mode):
    rng = np.random.default_rng(1)
    basis = rng.normal(size=(3, 10))  # rank-3 features in 10 dims, plus tiny noise
    a = rng.normal(size=(60, 3)) @ basis + 1e-7 * rng.normal(size=(60, 10))
    b = rng.normal(size=(60, 3)) @ basis + 1e-7 * rng.normal(size=(60, 10))
    assert frechet_distance(a, b, mode) == pytest.approx(scipy_reference(a, b), rel=1e-5, abs=1e-6)


def test_identical_sets_give_zero_and_shift_gives_squared_norm():
    rng = np.random.default_rng(2)
    a = rng.normal(size=(100, 5))
    assert frechet_distance(a, a, "corrected") == pytest.approx(0.0, abs=1e-9)
    shift = np.array([1.0, 2.0, 0.0, 0.0, -2.0])
    assert frechet_distance(a + shift, a, "corrected") == pytest.approx(9.0, abs=1e-8)


def test_official_returns_failure_value_on_large_imaginary_part(monkeypatch):
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(20, 3)), rng.normal(size=(20, 3))
    monkeypatch.setattr(frechet.scipy.linalg, "sqrtm", lambda m: m.astype(complex) + 0.01j * np.eye(len(m)))
    assert frechet_distance(a, b, "official") == frechet.OFFICIAL_FAILURE_VALUE
    monkeypatch.setattr(frechet.scipy.linalg, "sqrtm", lambda m: m.astype(complex) + 1e-4j * np.eye(len(m)))
    assert frechet_distance(a, b, "official") != frechet.OFFICIAL_FAILURE_VALUE


def test_official_adds_eps_only_when_sqrtm_is_not_finite(monkeypatch):
    calls = []

    def fake_sqrtm(m):
        calls.append(m.copy())
        return np.full_like(m, np.nan) if len(calls) == 1 else np.eye(len(m))

    monkeypatch.setattr(frechet.scipy.linalg, "sqrtm", fake_sqrtm)
    cov = np.diag([1.0, 2.0])
    value = frechet_distance_from_statistics(np.zeros(2), cov, np.zeros(2), cov, "official")
    assert len(calls) == 2
    np.testing.assert_allclose(calls[1], (cov + 1e-6 * np.eye(2)) @ (cov + 1e-6 * np.eye(2)))
    assert value == pytest.approx(3.0 + 3.0 - 2 * 2.0)


def test_bad_input_errors():
    rng = np.random.default_rng(4)
    with pytest.raises(ValueError, match="at least 2 feature rows"):
        frechet_distance(rng.normal(size=(1, 4)), rng.normal(size=(5, 4)))
    with pytest.raises(ValueError, match="same D"):
        frechet_distance(rng.normal(size=(5, 4)), rng.normal(size=(5, 3)))
    with pytest.raises(ValueError, match="mode"):
        frechet_distance(rng.normal(size=(5, 4)), rng.normal(size=(5, 4)), mode="fast")
