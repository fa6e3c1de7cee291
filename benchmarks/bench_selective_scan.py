"""Selective scan throughput: ``selective_scan_torch`` (time-major loop, reverse-scan backward) against a naive loop
over time (the recurrence written step by step with autograd), measured in the same run on one CPU thread.

    python benchmarks/bench_selective_scan.py [--dims 256 512 1024 1536] [--lengths 34 300] [--train-dims 256]

Mamba's shapes: u, delta (B, D, L), A (D, N), B and C (B, N, L), D, z, delta_bias, softplus; B = 64, N = 16.
Prints, per (D, L), the forward time (no grad) of each and the ratio naive / ours; for ``--train-dims`` also the
forward + backward time. The time is the best of ``--repeats``; the 1-minute load average is printed with them.
"""
from __future__ import annotations

import argparse
import os
import time

import torch
import torch.nn.functional as F

from hipkit.components.selective_scan import selective_scan_torch


def naive_scan(u, delta, A, B, C, D, z, delta_bias):
    delta = F.softplus(delta + delta_bias[:, None])
    x = u.new_zeros(u.shape[0], u.shape[1], A.shape[1])
    ys = []
    for t in range(u.shape[2]):
        x = torch.exp(delta[:, :, t, None] * A) * x + (delta[:, :, t] * u[:, :, t])[..., None] * B[:, None, :, t]
        ys.append((x * C[:, None, :, t]).sum(-1))
    return (torch.stack(ys, dim=2) + u * D[:, None]) * F.silu(z)


def ours(u, delta, A, B, C, D, z, delta_bias):
    return selective_scan_torch(u, delta, A, B, C, D, z, delta_bias, delta_softplus=True)


def best_time(fn, inputs, repeats: int, backward: bool) -> float:
    times = []
    for _ in range(repeats):
        leaves = [x.detach().requires_grad_(backward) for x in inputs]
        start = time.perf_counter()
        with torch.set_grad_enabled(backward):
            out = fn(*leaves)
            if backward:
                out.sum().backward()
        times.append(time.perf_counter() - start)
        del out, leaves
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dims", type=int, nargs="+", default=[256, 512, 1024, 1536])
    parser.add_argument("--lengths", type=int, nargs="+", default=[34, 300])
    parser.add_argument("--train-dims", type=int, nargs="*", default=[256])
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--state", type=int, default=16)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"B {args.batch}, N {args.state}, 1 thread, load {os.getloadavg()[0]:.2f}")
    print(f"{'D':>5} {'L':>4} {'mode':>9} {'naive s':>9} {'ours s':>9} {'naive/ours':>10}")
    for dim in args.dims:
        for length in args.lengths:
            g = torch.Generator().manual_seed(0)
            r = lambda *s: torch.randn(*s, generator=g)
            inputs = [r(args.batch, dim, length), r(args.batch, dim, length), -torch.rand(dim, args.state, generator=g),
                      r(args.batch, args.state, length), r(args.batch, args.state, length), r(dim),
                      r(args.batch, dim, length), r(dim)]
            modes = ["forward"] + (["fwd+bwd"] if dim in args.train_dims else [])
            for mode in modes:
                naive = best_time(naive_scan, inputs, args.repeats, mode == "fwd+bwd")
                mine = best_time(ours, inputs, args.repeats, mode == "fwd+bwd")
                print(f"{dim:>5} {length:>4} {mode:>9} {naive:>9.3f} {mine:>9.3f} {naive / mine:>10.2f}", flush=True)
    print(f"load {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
