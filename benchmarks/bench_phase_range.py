"""Do the enhancer's predicted phase parameters stay in the range seen in training over a long generation?

    python benchmarks/bench_phase_range.py --ckpt runs/hip_full/checkpoints/last.ckpt [--minutes 10]

The run's training windows (34 frames) give the reference: the range (1st-99th percentile, and min-max) of each
predicted parameter A, F, B, S over every frame of every training window, and of the PD's targets. The long input
is the run's corpus' test WAVs joined end to end until ``--minutes``, generated as ``hipkit generate`` does (chunks
of ``--chunk_seconds``, without transcript: every word unknown), and the script prints, per parameter, the range
over the whole generation and the share of its frames outside the training min-max. The enhancer's gate reads
these parameters (``gate_input``): values it never saw in training put the gate off its training distribution.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from hipkit.audio.text import UNK
from hipkit.data.wav import load_wave
from hipkit.generation.chunking import chunk_spans
from hipkit.generation.inference import Conditions, chunk_batch, frame_count
from hipkit.generation.loading import load_system

NAMES = ("A", "F", "B", "S")


def training_parameters(loaded, dm) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """{name: (frames * N,)} of the predicted parameters and of the PD targets over every training window."""
    system, predicted, targets = loaded.system, {n: [] for n in NAMES}, {n: [] for n in NAMES}
    loader = torch.utils.data.DataLoader(dm.train_dataloader().dataset, batch_size=64, shuffle=False)
    with torch.inference_mode():
        for batch in loader:
            for params, store in ((system(batch)["phase"], predicted),
                                  (system.pd.sequence_parameters(batch, system.pd_targets), targets)):
                for name, value in zip(NAMES, params):
                    store[name].append(value.flatten().numpy())
    return ({n: np.concatenate(v) for n, v in predicted.items()}, {n: np.concatenate(v) for n, v in targets.items()})


def long_generation(loaded, waves: list[Path], minutes: float, chunk_seconds: float) -> dict[str, np.ndarray]:
    """{name: (frames * N,)} predicted over ``minutes`` of the joined WAVs, chunk by chunk (no overlap)."""
    fps = int(loaded.data["pose_fps"])
    wave = np.concatenate([load_wave(path) for path in waves])[: int(minutes * 60 * 16000)]
    n_frames = frame_count(len(wave), fps)
    conditions = Conditions(np.full(n_frames, UNK, dtype=np.int64), 0, 0)
    predicted = {n: [] for n in NAMES}
    with torch.inference_mode():
        for span in chunk_spans(n_frames, round(chunk_seconds * fps), 0, fps // np.gcd(fps, 16000)):
            for name, value in zip(NAMES, loaded.system(chunk_batch(loaded, wave, conditions, span, fps))["phase"]):
                predicted[name].append(value.flatten().numpy())
    print(f"long input: {len(wave) / 16000 / 60:.1f} min from {len(waves)} test WAVs, {n_frames} frames, chunks of "
          f"{chunk_seconds:.0f} s")
    return {n: np.concatenate(v) for n, v in predicted.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", type=Path, required=True)
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--chunk_seconds", type=float, default=60.0, help="hipkit generate's default")
    args = parser.parse_args()
    loaded = load_system(args.ckpt)
    if getattr(loaded.system, "enhancer", None) is None:
        raise SystemExit(f"{args.ckpt}: the system has no periodic enhancer")
    from bench_quality import build_datamodule

    dm = build_datamodule(loaded.config_path)
    predicted, targets = training_parameters(loaded, dm)
    waves = sorted(Path(dm.root).glob("*/*.wav"))
    test = [w for w in waves if w.stem in {t.name for t in dm.test_dataloader().dataset.tracks}]
    generated = long_generation(loaded, test * (1 + int(args.minutes * 60 // (24 * max(len(test), 1)))),
                                args.minutes, args.chunk_seconds)
    print(f"gate input: {loaded.system.enhancer.gate_input}")
    print(f"{'param':5s} {'PD targets p1..p99':>20s} {'train pred p1..p99':>20s} {'train pred min..max':>22s} "
          f"{'long gen min..max':>22s} {'outside':>8s}")
    for name in NAMES:
        low, high = predicted[name].min(), predicted[name].max()
        outside = np.mean((generated[name] < low) | (generated[name] > high))
        t1, t99 = np.percentile(targets[name], [1, 99])
        p1, p99 = np.percentile(predicted[name], [1, 99])
        print(f"{name:5s} {t1:9.3f}..{t99:<9.3f} {p1:9.3f}..{p99:<9.3f} {low:10.3f}..{high:<10.3f} "
              f"{generated[name].min():10.3f}..{generated[name].max():<10.3f} {100 * outside:7.2f}%")


if __name__ == "__main__":
    main()
