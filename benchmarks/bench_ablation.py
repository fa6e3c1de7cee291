"""An ablation plan end to end, timed: ``hipkit ablate PLAN --seeds K --jobs J`` in a fresh folder (corpus
synthesis, preprocessing, every shared stage, every run, the table), with the machine's load sampled throughout.

    python benchmarks/bench_ablation.py [--plan ablations/table5.yaml] [--seeds 3] [--jobs 2]
                                        [--workdir /tmp/hipkit_ablation]

Prints the wall time, each run's time, each shared stage's time (trained once, by the first run needing it), and the
ratio of the summed run times to the wall time (what ``--jobs`` gains over running the same runs one after another,
measured in this one run). The 1-minute load average is sampled every 30 s: on 2 cores the ablation itself
accounts for about ``jobs``; more means another process shared the machine.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUN_DONE = re.compile(r"\[ablate \d+/\d+\] (\S+): done in (\d+) s")


def sample_load(samples: list[float], stop: threading.Event, every: float = 30.0) -> None:
    """Append the 1-minute load average to ``samples`` every ``every`` seconds until ``stop`` is set."""
    while not stop.wait(every):
        samples.append(os.getloadavg()[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plan", type=Path, default=ROOT / "ablations" / "table5.yaml")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--workdir", type=Path, default=Path("/tmp/hipkit_ablation"))
    args = parser.parse_args()
    shutil.rmtree(args.workdir, ignore_errors=True)
    args.workdir.mkdir(parents=True)
    env = {**os.environ, "WANDB_MODE": os.environ.get("WANDB_MODE", "offline"), "HIPKIT_RUNS": "runs"}
    load_before, samples, stop = os.getloadavg()[0], [], threading.Event()
    sampler = threading.Thread(target=sample_load, args=(samples, stop), daemon=True)
    sampler.start()
    start = time.perf_counter()
    with open(args.workdir / "log.txt", "w") as log:
        done = subprocess.run([sys.executable, "-m", "hipkit", "ablate", str(args.plan.resolve()),
                               "--seeds", str(args.seeds), "--jobs", str(args.jobs)],
                              cwd=args.workdir, env=env, stdout=subprocess.PIPE, stderr=log, text=True)
    total = time.perf_counter() - start
    stop.set()
    (args.workdir / "stdout.txt").write_text(done.stdout)
    if done.returncode != 0:
        sys.exit(f"hipkit ablate failed (logs in {args.workdir}):\n{done.stdout[-2000:]}")

    runs = {name: int(seconds) for name, seconds in RUN_DONE.findall(done.stdout)}
    print(f"{'run':40s} {'seconds':>8s}")
    for name, seconds in runs.items():
        print(f"{name:40s} {seconds:8d}")
    print(f"{'stage':40s} {'seconds':>8s}")
    for stage_json in sorted((args.workdir / "runs" / ".stages").glob("*/stage.json")):
        info = json.loads(stage_json.read_text())
        print(f"{info['name'] + ' ' + stage_json.parent.name:40s} {info['seconds']:8.1f}")
    times = list(runs.values())
    print(f"runs: {len(times)}, seconds each: min {min(times)}, median {statistics.median(times):.0f}, "
          f"max {max(times)}")
    print(f"total wall time: {total:.0f} s ({total / 60:.1f} min); summed run times / wall time: "
          f"{sum(times) / total:.2f} (--jobs {args.jobs})")
    print(f"1-minute load average: {load_before:.2f} at the start; while running mean "
          f"{statistics.fmean(samples or [load_before]):.2f}, max {max(samples or [load_before]):.2f} "
          f"({len(samples)} samples)")
    print(done.stdout[done.stdout.rindex("| Variant"):] if "| Variant" in done.stdout else done.stdout[-3000:])


if __name__ == "__main__":
    main()
