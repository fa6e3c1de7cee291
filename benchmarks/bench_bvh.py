"""Benchmark: reading a BEAT-size BVH (75 joints, 228 channels) + 141 extraction + FK of the 47 BEAT-141 joints.

    python benchmarks/bench_bvh.py                 # builds a 60 s, 120 fps file (7200 frames) in a temp folder
    python benchmarks/bench_bvh.py --bvh FILE.bvh  # or times a real BEAT file

Timed (best CPU time of --repeat runs; wall time printed too), each on the same file:
  (a)  hipkit: read_bvh + beat-141 columns + joint_positions of the 47 joints, all frames;
  (a8) the same at BEAT's 15 fps (``read_bvh(path, every=8, offset="beat")``);
  (b)  pure-Python reference: ``for line in file: [float(x) for x in line.split()]`` over every motion row;
  (b8) the same loop converting only the lines ``i % 8 == 0``, as BEAT's preprocessing does;
  (c)  pybvh 0.9.0: read_bvh_file + joint_positions (its FK), all frames.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from hipkit.data.bvh import BvhSkeleton, extract_channels, read_bvh, write_bvh
from hipkit.data.kinematics import joint_positions
from hipkit.data.skeleton import BEAT141_JOINTS, JOINTS, PARENTS


def plausible_beat_skeleton() -> BvhSkeleton:
    """BEAT's joint tree with made-up bone offsets (cm): torso up, arms sideways, legs down, short fingers."""
    offsets = []
    for name in JOINTS:
        side = 1.0 if name.startswith("Left") else -1.0
        if "Hand" in name and name not in ("LeftHand", "RightHand"):
            offsets.append([3.0 * side, 0.0, 0.5])
        elif any(part in name for part in ("Shoulder", "Arm", "Hand")):
            offsets.append([15.0 * side, 0.0, 0.0])
        elif any(part in name for part in ("Leg", "Foot", "Toe")):
            offsets.append([8.0 * side if name.endswith("UpLeg") else 0.0, -40.0 if "Leg" in name else -5.0, 2.0])
        else:
            offsets.append([0.0, 0.0 if name == "Hips" else 10.0, 0.0])
    rotation = ["Xrotation", "Yrotation", "Zrotation"]
    channels = [["Xposition", "Yposition", "Zposition"] + rotation] + [rotation] * (len(JOINTS) - 1)
    leaves = sorted(set(range(len(JOINTS))) - set(PARENTS))
    return BvhSkeleton(list(JOINTS), list(PARENTS), np.array(offsets), channels, {j: np.array([0.0, 2.0, 0.0])
                                                                                    for j in leaves})


def smooth_motion(frames: int, fps: float, channels: int, seed: int = 0) -> np.ndarray:
    """(frames, channels) sums of three random sinusoids per channel (amplitudes ~20 degrees / cm)."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames)[:, None] / fps
    motion = np.zeros((frames, channels))
    for _ in range(3):
        motion += rng.uniform(2, 12, channels) * np.sin(2 * np.pi * rng.uniform(0.1, 2.0, channels) * t
                                                        + rng.uniform(0, 2 * np.pi, channels))
    return motion


def hipkit_pipeline(path: Path, every: int) -> tuple[np.ndarray, np.ndarray]:
    """-> (F, 141) Euler angles, (F, 47, 3) positions (root translation removed)."""
    bvh = read_bvh(path, every=every, offset="beat")
    pose = extract_channels(bvh.motion, bvh.skeleton.rotation_columns(BEAT141_JOINTS))
    return pose, joint_positions(bvh, BEAT141_JOINTS)


def python_reference(path: Path, every: int) -> list[list[float]]:
    rows, in_motion = [], False
    with open(path) as file:
        for number, line in enumerate(file):
            if in_motion and number % every == 0:
                rows.append([float(x) for x in line.split()])
            in_motion = in_motion or line.startswith("Frame Time:")
    return rows


def pybvh_pipeline(path: Path, centered: str = "world"):
    """-> pybvh Bvh object and its (F, J, 3) joint positions."""
    import pybvh

    bvh = pybvh.read_bvh_file(path, world_up="+y")
    return bvh, bvh.joint_positions(centered=centered)


def check_agreement(path: Path) -> None:
    """hipkit's 15 fps rows equal the Python loop's; its 47 positions equal pybvh's FK (root translation removed)."""
    pose, positions = hipkit_pipeline(path, 8)
    bvh = read_bvh(path, every=8, offset="beat")
    np.testing.assert_array_equal(bvh.motion, python_reference(path, 8))
    theirs, their_positions = pybvh_pipeline(path, centered="skeleton")
    columns = [theirs.joint_names.index(name) for name in BEAT141_JOINTS]
    rows = np.flatnonzero((bvh.header_lines + np.arange(len(their_positions))) % 8 == 0)  # BEAT's kept rows
    error = np.abs(their_positions[rows][:, columns] - positions).max()
    print(f"check: 15 fps rows identical to the Python loop; max |FK - pybvh FK| over 47 joints = {error:.2e} cm")


def best_time(function, repeat: int) -> tuple[float, float]:
    """-> (best CPU seconds of this process, best wall seconds); CPU time is robust to other jobs on the machine."""
    cpu, wall = [], []
    for _ in range(repeat):
        start_cpu, start_wall = time.process_time(), time.perf_counter()
        function()
        cpu.append(time.process_time() - start_cpu)
        wall.append(time.perf_counter() - start_wall)
    return min(cpu), min(wall)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bvh", type=Path, help="BVH file to time (default: generate a BEAT-size file)")
    parser.add_argument("--seconds", type=float, default=60.0, help="length of the generated file")
    parser.add_argument("--repeat", type=int, default=3, help="runs per measurement (best is reported)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        path = args.bvh
        if path is None:
            path = Path(folder) / "beat_size.bvh"
            skeleton = plausible_beat_skeleton()
            frames = int(args.seconds * 120)
            start = time.perf_counter()
            write_bvh(path, skeleton, smooth_motion(frames, 120.0, skeleton.num_channels), 1 / 120)
            print(f"write_bvh: {frames} frames x {skeleton.num_channels} channels in "
                  f"{time.perf_counter() - start:.3f} s ({path.stat().st_size / 1e6:.1f} MB)")
        frames = len(python_reference(path, 1))
        start = time.perf_counter()
        hipkit_pipeline(path, 1)
        print(f"first hipkit call in this process (includes numba JIT or cache load): "
              f"{time.perf_counter() - start:.3f} s")
        check_agreement(path)
        results = {
            "(a)  hipkit read + 141 + FK(47), 120 fps": best_time(lambda: hipkit_pipeline(path, 1), args.repeat),
            "(a8) hipkit, BEAT 15 fps (every 8)": best_time(lambda: hipkit_pipeline(path, 8), args.repeat),
            "(b)  pure Python float parse, all rows": best_time(lambda: python_reference(path, 1), args.repeat),
            "(b8) pure Python, lines i % 8 == 0": best_time(lambda: python_reference(path, 8), args.repeat),
            "(c)  pybvh read + FK, all rows": best_time(lambda: pybvh_pipeline(path), args.repeat),
        }
        print(f"file: {frames} frames; frames/s = file frames covered per CPU second (best of {args.repeat})")
        for name, (cpu, wall) in results.items():
            print(f"{name:<42} cpu {cpu * 1e3:8.1f} ms  wall {wall * 1e3:8.1f} ms {frames / cpu:10.0f} frames/s")
        a, a8, b, b8, c = (cpu for cpu, _ in results.values())
        print(f"ratios: (a)/(b) {b / a:.1f}x  (a)/(c) {c / a:.1f}x  (a8)/(b8) {b8 / a8:.1f}x  "
              f"(a8)/(b) {b / a8:.1f}x  (a8)/(c) {c / a8:.1f}x")


if __name__ == "__main__":
    main()
