"""Every recipe runs under Lightning's DDP strategy: 2 CPU processes (gloo) train the gesture stage, and the test
metrics they log equal a single-process evaluation of the same checkpoint."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from shrink import tiny_args

RECIPE = Path(__file__).parents[1] / "recipes" / "hip_full.yaml"


def hipkit(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "WANDB_MODE": "disabled", "HIPKIT_RUNS": str(cwd / "runs")}
    return subprocess.run([sys.executable, "-m", "hipkit", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=600)


@pytest.mark.slow
def test_ddp_fit_metrics_equal_single_process_test(tmp_path):
    common = ["--config", str(RECIPE), *tiny_args(tmp_path)]
    ddp = hipkit("fit", *common, "--run_name", "ddp", "--trainer.strategy", "ddp", "--trainer.devices", "2",
                 "--trainer.accelerator", "cpu", cwd=tmp_path)
    assert ddp.returncode == 0, ddp.stderr[-3000:]
    assert "distributed_backend=gloo" in ddp.stderr and "All distributed processes registered" in ddp.stderr
    checkpoint = tmp_path / "runs" / "ddp" / "checkpoints" / "last.ckpt"
    single = hipkit("test", *common, "--run_name", "single", "--ckpt_path", str(checkpoint), cwd=tmp_path)
    assert single.returncode == 0, single.stderr[-3000:]
    ddp_metrics = json.loads((tmp_path / "runs" / "ddp" / "test_metrics.json").read_text())
    single_metrics = json.loads((tmp_path / "runs" / "single" / "test_metrics.json").read_text())
    assert {"test/FGD", "test/SRGR", "test/Diversity", "test/BeatAlign", "test/LAD", "test/FAD"} <= set(ddp_metrics)
    assert ddp_metrics.keys() == single_metrics.keys()
    for name, value in single_metrics.items():
        assert abs(ddp_metrics[name] - value) <= 1e-5 * max(1.0, abs(value)), name
