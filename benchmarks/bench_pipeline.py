"""The one-command main job, timed: ``hipkit fit --config recipes/hip_full.yaml`` in a fresh folder (corpus
synthesis, preprocessing, every stage, the gesture stage, the test), then per-stage training throughput.

    python benchmarks/bench_pipeline.py [--recipe recipes/hip_full.yaml] [--workdir /tmp/hipkit_pipeline]

Throughput = training windows seen per second of that stage's training (epochs x train windows / seconds).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recipe", type=Path, default=ROOT / "recipes" / "hip_full.yaml")
    parser.add_argument("--workdir", type=Path, default=Path("/tmp/hipkit_pipeline"))
    args = parser.parse_args()
    shutil.rmtree(args.workdir, ignore_errors=True)
    args.workdir.mkdir(parents=True)
    env = {**os.environ, "WANDB_MODE": os.environ.get("WANDB_MODE", "offline"), "HIPKIT_RUNS": "runs"}
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "hipkit", "fit", "--config", str(args.recipe.resolve()),
                           "--trainer.enable_progress_bar", "false"], cwd=args.workdir, env=env,
                          capture_output=True, text=True)
    total = time.perf_counter() - start
    (args.workdir / "log.txt").write_text(done.stdout + done.stderr)
    if done.returncode != 0:
        sys.exit(f"hipkit fit failed (log: {args.workdir / 'log.txt'}):\n{done.stderr[-2000:]}")

    recipe = yaml.safe_load(args.recipe.read_text())
    from hipkit.data.datamodule import BeatDataModule

    dm = BeatDataModule(root=args.workdir / "data" / "embedded", cache_dir=args.workdir / "data" / "cache")
    dm.prepare_data()
    dm.setup("fit")
    windows = len(dm.train_dataloader().dataset)
    print(f"train windows per epoch: {windows}")
    print(f"{'stage':10s} {'epochs':>6s} {'seconds':>8s} {'windows/s':>10s}")
    for stage_json in sorted((args.workdir / "runs" / ".stages").glob("*/stage.json")):
        info = json.loads(stage_json.read_text())
        epochs = recipe["stages"][info["name"]]["max_epochs"]
        print(f"{info['name']:10s} {epochs:6d} {info['seconds']:8.1f} {epochs * windows / info['seconds']:10.1f}")
    gesture = float(re.search(r"\[fit\] \w+ done in ([\d.]+) s", done.stdout).group(1))
    epochs = recipe["trainer"]["max_epochs"]
    print(f"{'gesture':10s} {epochs:6d} {gesture:8.1f} {epochs * windows / gesture:10.1f}")
    print(f"total wall time (synthesis, preprocessing, stages, gesture stage, test): {total:.0f} s")
    print(done.stdout[done.stdout.index("metric "):])


if __name__ == "__main__":
    main()
