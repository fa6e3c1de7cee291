"""BEAT2 loading + SMPL-X forward kinematics, frames per second, against a plain NumPy reference in the same run.

    python benchmarks/bench_beat2_fk.py [--files 8] [--seconds 60] [--threads 1]

Writes ``--files`` BEAT2 npz files of ``--seconds`` at 30 fps (random poses) to a temporary folder, then times
(a) hipkit: ``read_beat2_npz`` + ``SmplxSkeleton.from_axis_angle`` (torch, every frame of a file at once) and
(b) the reference: ``np.load`` + Rodrigues and the kinematic chain in NumPy (float64, every frame at once), and
checks that both give the same joint positions.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from hipkit.data.beat2 import read_beat2_npz
from hipkit.data.smplx_kinematics import STAND_IN_REST, SmplxSkeleton
from hipkit.data.smplx_layout import SMPLX_PARENTS


def numpy_positions(poses: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """(T, 165) axis-angle -> (T, 55, 3): Rodrigues, then G_j = G_parent R_j, p_j = p_parent + G_parent offset_j."""
    aa = poses.reshape(len(poses), 55, 3).astype(np.float64)
    angle = np.linalg.norm(aa, axis=-1, keepdims=True)
    axis = aa / np.maximum(angle, 1e-12)
    x, y, z = axis[..., 0], axis[..., 1], axis[..., 2]
    zero = np.zeros_like(x)
    k = np.stack([zero, -z, y, z, zero, -x, -y, x, zero], axis=-1).reshape(*x.shape, 3, 3)
    s, c = np.sin(angle)[..., None], np.cos(angle)[..., None]
    rotations = np.eye(3) + s * k + (1 - c) * k @ k
    offsets = np.concatenate([rest[:1], rest[1:] - rest[SMPLX_PARENTS[1:]]])
    glob, pos = [rotations[:, 0]], [np.broadcast_to(offsets[0], (len(poses), 3))]
    for j in range(1, 55):
        parent = SMPLX_PARENTS[j]
        glob.append(glob[parent] @ rotations[:, j])
        pos.append(pos[parent] + np.einsum("tij,j->ti", glob[parent], offsets[j]))
    return np.stack(pos, axis=1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--files", type=int, default=8)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    frames = int(args.seconds * 30)
    rng = np.random.default_rng(0)
    skeleton = SmplxSkeleton.stand_in()
    with tempfile.TemporaryDirectory() as folder:
        paths = []
        for i in range(args.files):
            path = Path(folder) / f"2_scott_0_{i + 1}_{i + 1}.npz"
            np.savez(path, betas=rng.standard_normal(300).astype(np.float32),
                     poses=(0.3 * rng.standard_normal((frames, 165))).astype(np.float32),
                     expressions=rng.standard_normal((frames, 100)).astype(np.float32),
                     trans=rng.standard_normal((frames, 3)).astype(np.float32), mocap_frame_rate=np.array(30))
            paths.append(path)
        start = time.perf_counter()
        ours = []
        for path in paths:
            motion = read_beat2_npz(path)
            with torch.no_grad():
                ours.append(skeleton.from_axis_angle(torch.from_numpy(motion.poses).double()).numpy())
        hipkit_seconds = time.perf_counter() - start
        start = time.perf_counter()
        reference = []
        for path in paths:
            with np.load(path) as npz:
                reference.append(numpy_positions(npz["poses"], STAND_IN_REST))
        numpy_seconds = time.perf_counter() - start
    difference = max(float(np.abs(a - b).max()) for a, b in zip(ours, reference))
    total = args.files * frames
    print(f"{args.files} files x {frames} frames at 30 fps, {args.threads} torch thread(s)")
    print(f"hipkit (read_beat2_npz + SmplxSkeleton FK): {total / hipkit_seconds:,.0f} frames/s ({hipkit_seconds:.2f} s)")
    print(f"NumPy reference (np.load + NumPy FK):       {total / numpy_seconds:,.0f} frames/s ({numpy_seconds:.2f} s)")
    print(f"ratio hipkit / reference: {numpy_seconds / hipkit_seconds:.2f}x; max |positions difference| "
          f"{difference:.2e} m")


if __name__ == "__main__":
    main()
