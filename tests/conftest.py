"""Test defaults: wandb off, runs and caches in temporary folders."""
import os

os.environ["WANDB_MODE"] = "disabled"
os.environ.setdefault("JSONARGPARSE_DEPRECATION_WARNINGS", "off")
os.environ.setdefault("HF_HUB_OFFLINE", "1")

import pytest  # noqa: E402


@pytest.fixture(autouse=True)
def _isolated_runs(tmp_path, monkeypatch):
    monkeypatch.setenv("HIPKIT_RUNS", str(tmp_path / "runs"))


@pytest.fixture
def wandb_offline(monkeypatch):
    """wandb in offline mode for one test (read its runs back with ``wandb_records``); wandb reads its environment
    when it sets up, once per process, so it is torn down before and after, and a run an earlier in-process fit left
    open (Lightning's ``WandbLogger`` never finishes its run; a new one would reuse it) is finished first."""
    import wandb

    def reset() -> None:
        if wandb.run is not None:
            wandb.finish()
        wandb.teardown()

    monkeypatch.setenv("WANDB_MODE", "offline")
    monkeypatch.setenv("WANDB_SILENT", "true")
    for name in ("WANDB_RUN_GROUP", "WANDB_JOB_TYPE", "WANDB_TAGS", "WANDB_PROJECT"):
        monkeypatch.delenv(name, raising=False)
    reset()
    yield
    reset()
