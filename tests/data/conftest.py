"""Data-test fixtures: ``engine`` runs a test with the compiled motion-row parser and with the NumPy fallback."""
import pytest

from hipkit.data import motion_rows


@pytest.fixture(params=["numba", "numpy"])
def engine(request, monkeypatch):
    """Run each test with the compiled row parser and with the NumPy fallback."""
    if request.param == "numpy":
        monkeypatch.setattr(motion_rows, "_numba_kernels", lambda: None)
    return request.param
