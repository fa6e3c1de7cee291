"""Test defaults: wandb off, runs and caches in temporary folders."""
import os

os.environ["WANDB_MODE"] = "disabled"
os.environ.setdefault("JSONARGPARSE_DEPRECATION_WARNINGS", "off")
os.environ.setdefault("HF_HUB_OFFLINE", "1")

import pytest  # noqa: E402


@pytest.fixture(autouse=True)
def _isolated_runs(tmp_path, monkeypatch):
    monkeypatch.setenv("HIPKIT_RUNS", str(tmp_path / "runs"))
