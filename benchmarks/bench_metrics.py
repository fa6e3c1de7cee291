"""Time every metric on a BEAT-v1-test-sized workload: 64 files x 60 s at 15 fps (900 frames, 141 channels),
16 kHz audio, 52 face channels, with an untrained FGD autoencoder; and compare SRGR / L1div / the Fréchet distance
with plain NumPy loop references written the way the official code is.

    python benchmarks/bench_metrics.py [--files 64] [--seconds 60] [--threads 2]
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.linalg
import torch

from hipkit.components.fgd_autoencoder import FGDAutoencoder
from hipkit.metrics.beat_align import BeatAlign
from hipkit.metrics.diversity import L1Diversity
from hipkit.metrics.face import FAD, LAD
from hipkit.metrics.fgd import FGD
from hipkit.metrics.frechet import frechet_distance
from hipkit.metrics.srgr import SRGR

FPS, SR = 15, 16000
ARKIT_LIPS = 27  # jaw* + mouth* of the 52 ARKit names


def reference_srgr(preds, gts, sems, threshold=4.0):
    """Per-frame Python loop, as BEAT's SRGR.run."""
    total, frames = 0.0, 0
    for pred, gt, sem in zip(preds, gts, sems):
        diff = np.abs(pred.reshape(-1, 47, 3) - gt.reshape(-1, 47, 3)).sum(2)
        success = np.where(diff < threshold, 1.0, 0.0)
        for i in range(success.shape[0]):
            success[i, :] *= sem[i] / 0.165
        total += success.sum() / (success.shape[0] * 47) * success.shape[0]
        frames += success.shape[0]
    return total / frames


def reference_l1div(preds):
    """Windows gathered frame by frame and a per-row loop, as BEAT's test.py + L1div.run."""
    total, rows = 0.0, 0
    for pred in preds:
        windows = np.concatenate([pred[i * 10 : i * 10 + 34] for i in range((len(pred) - 34) // 10 + 1)])
        mean = windows.mean(0)
        for i in range(windows.shape[0]):
            windows[i] = np.abs(windows[i] - mean)
        total, rows = total + windows.sum(), rows + windows.shape[0]
    return total / rows


def timed(fn):
    """(wall seconds, value); the process CPU seconds of the last call are kept in ``timed.cpu``."""
    start, cpu = time.perf_counter(), time.process_time()
    value = fn()
    timed.cpu = time.process_time() - cpu
    return time.perf_counter() - start, value


def timed_with_cpu(fn):
    wall, value = timed(fn)
    return wall, timed.cpu, value


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--files", type=int, default=64)
    parser.add_argument("--seconds", type=int, default=60)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    frames = args.seconds * FPS
    pose_p = [rng.normal(scale=3, size=(frames, 141)) for _ in range(args.files)]
    pose_g = [rng.normal(scale=3, size=(frames, 141)) for _ in range(args.files)]
    sem = [rng.random(frames) for _ in range(args.files)]
    face_p = [rng.random((frames, 52)) for _ in range(args.files)]
    face_g = [rng.random((frames, 52)) for _ in range(args.files)]
    audio = [rng.normal(scale=0.05, size=args.seconds * SR).astype(np.float32) for _ in range(args.files)]
    as_batch = lambda x: torch.from_numpy(x)[None]  # noqa: E731
    encoder = FGDAutoencoder()
    names = [f"mouth{i}" for i in range(ARKIT_LIPS)] + [f"eye{i}" for i in range(52 - ARKIT_LIPS)]
    BeatAlign().update(as_batch(pose_p[0][:200]), as_batch(audio[0][: 14 * SR]))  # librosa/numba warm-up

    def run(metric, *streams):
        for items in zip(*streams):
            metric.update(*(as_batch(x) for x in items))
        return metric.compute().item()

    rows = {
        "FGD": timed_with_cpu(lambda: run(FGD(encoder), [p.astype(np.float32) for p in pose_p], [g.astype(np.float32) for g in pose_g])),
        "SRGR": timed_with_cpu(lambda: run(SRGR(), pose_p, pose_g, sem)),
        "L1Diversity": timed_with_cpu(lambda: run(L1Diversity(), pose_p)),
        "BeatAlign": timed_with_cpu(lambda: run(BeatAlign(), pose_p, audio)),
        "LAD": timed_with_cpu(lambda: run(LAD(names), face_p, face_g)),
        "FAD": timed_with_cpu(lambda: run(FAD(), face_p, face_g)),
    }
    references = {"SRGR": timed(lambda: reference_srgr(pose_p, pose_g, sem)), "L1Diversity": timed(lambda: reference_l1div(pose_p))}
    feats_a, feats_b = rng.normal(size=(5568, 300)), rng.normal(size=(5568, 300))
    fd_ours = timed(lambda: frechet_distance(feats_a, feats_b, "corrected"))
    fd_ref = timed(lambda: float(np.real(np.trace(scipy.linalg.sqrtm(np.cov(feats_a, rowvar=False) @ np.cov(feats_b, rowvar=False))))))
    print(f"workload: {args.files} files x {args.seconds} s at {FPS} fps, torch threads {args.threads}")
    print("(wall = elapsed time; cpu = this process's CPU time over all its threads, robust to a shared machine)")
    for name, (seconds, cpu, value) in rows.items():
        line = f"{name:12s} wall {seconds:7.2f} s  cpu {cpu:7.2f} s  value {value:.6g}"
        if name in references:
            ref_seconds, ref_value = references[name]
            line += f"   numpy-loop reference {ref_seconds:.2f} s (speed-up x{ref_seconds / seconds:.1f}), same value: {np.isclose(value, ref_value)}"
        print(line)
    print(f"{'total':12s} wall {sum(r[0] for r in rows.values()):7.2f} s  cpu {sum(r[1] for r in rows.values()):7.2f} s")
    print(f"Fréchet distance 300-d, 5568 rows: corrected {fd_ours[0]:.3f} s vs np.cov + scipy sqrtm {fd_ref[0]:.3f} s")


if __name__ == "__main__":
    main()
