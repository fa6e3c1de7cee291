"""Skeleton-aware convolution (Aberman et al. 2020, as EMAGE's FGD encoder uses it; docs/EMAGE_EVALUATION.md 1.4).

Topology: a skeleton of J joints with ``parents`` becomes J edges: edge 0 = (0, J) to a virtual joint J, edge j =
(parent j, j), so edge index = joint index and a 6D pose (B, T, 6 J) is (B, T, E c) with c = 6 channels per edge.
Two edges are at distance 1 when they share a joint; ``neighbours(edges, d)`` lists, per edge, the edges at
graph distance <= d (all-pairs shortest paths), ascending.

- ``SkeletonConv``: a Conv1d over (B, E c_in, T) -> (B, E c_out, T') whose weight is masked so that output edge i
  reads only the input channels of its neighbours; zero padding, any stride. The mask is a buffer named ``mask``.
- ``SkeletonPool``: the mean over groups of consecutive edges of each chain: a depth-first walk from joint 0 (edges
  in index order) cuts the tree into chains at every joint of degree > 2 but the root and at the leaves; a chain of
  odd length keeps its first edge alone, the rest are paired (``last_pool``: each whole chain is one group). The
  new edges keep the original joint ids. Its fixed matrix is a buffer named ``weight`` (G c, E c).
- ``SkeletonResidual``: ``common(residual(x) + shortcut(x))`` with ``residual`` = SkeletonConv(k 4, stride 2,
  pad 1) -> GroupNorm(10), ``shortcut`` = SkeletonConv(k 1, stride 2), ``common`` = [SkeletonPool when it reduces
  the edge count] -> Tanh; the time length halves.

Fidelity note: the weights are initialised by PyTorch's Conv1d rule over the full (masked) weight; the release
initialises each neighbour block on its own. It matters only when training from scratch; loading the released
evaluator replaces them.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

Edge = tuple[int, int]
_FAR = 100000


def skeleton_edges(parents: list[int]) -> list[Edge]:
    """[(0, J)] + [(parents[j], j) for j >= 1]: edge j belongs to joint j; (0, J) is the root's virtual edge."""
    return [(0, len(parents))] + [(parent, j) for j, parent in enumerate(parents) if j > 0]


def neighbours(edges: list[Edge], distance: int) -> list[list[int]]:
    """Per edge, the ascending indices of the edges within ``distance`` steps (sharing a joint = 1 step)."""
    count = len(edges)
    steps = [[0 if i == j else 1 if set(a) & set(b) else _FAR for j, b in enumerate(edges)]
             for i, a in enumerate(edges)]
    for k in range(count):
        for i in range(count):
            for j in range(count):
                steps[i][j] = min(steps[i][j], steps[i][k] + steps[k][j])
    return [[j for j in range(count) if steps[i][j] <= distance] for i in range(count)]


def pool_groups(edges: list[Edge], last_pool: bool = False) -> tuple[list[list[int]], list[Edge]]:
    """(groups of edge indices, the pooled edges) of ``SkeletonPool``'s walk over ``edges``."""
    degree: dict[int, int] = {}
    for a, b in edges:
        degree[a], degree[b] = degree.get(a, 0) + 1, degree.get(b, 0) + 1
    chains: list[list[int]] = []

    def walk(joint: int, chain: list[int]) -> None:
        if degree[joint] > 2 and joint != 0:
            chains.append(chain)
            chain = []
        if degree[joint] == 1:
            chains.append(chain)
            return
        for index, (parent, child) in enumerate(edges):
            if parent == joint:
                walk(child, chain + [index])

    walk(0, [])
    groups: list[list[int]] = []
    for chain in chains:
        if last_pool:
            groups.append(chain)
            continue
        if len(chain) % 2:
            groups.append(chain[:1])
            chain = chain[1:]
        groups += [chain[i:i + 2] for i in range(0, len(chain), 2)]
    return groups, [(edges[group[0]][0], edges[group[-1]][1]) for group in groups]


class SkeletonConv(nn.Module):
    """(B, E in_per_edge, T) -> (B, E out_per_edge, T'): each output edge reads its ``neighbour_list`` entries."""

    def __init__(self, neighbour_list: list[list[int]], in_channels: int, out_channels: int, kernel_size: int,
                 stride: int = 1, padding: int = 0) -> None:
        super().__init__()
        edges = len(neighbour_list)
        if in_channels % edges or out_channels % edges:
            raise ValueError(f"SkeletonConv channels {in_channels} -> {out_channels} must be multiples of the "
                             f"{edges} edges")
        self.stride, self.padding = stride, padding
        conv = nn.Conv1d(in_channels, out_channels, kernel_size)
        self.weight, self.bias = conv.weight, conv.bias
        inner, outer = in_channels // edges, out_channels // edges
        mask = torch.zeros_like(conv.weight, requires_grad=False)
        for i, near in enumerate(neighbour_list):
            for k in near:
                mask[outer * i:outer * (i + 1), inner * k:inner * (k + 1)] = 1.0
        self.register_buffer("mask", mask)
        with torch.no_grad():
            self.weight.mul_(mask)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = F.pad(x, (self.padding, self.padding))
        return F.conv1d(x, self.weight * self.mask, self.bias, stride=self.stride)


class SkeletonPool(nn.Module):
    """(B, E c, T) -> (B, G c, T): the mean of each group's edges, channel by channel."""

    def __init__(self, groups: list[list[int]], edges: int, channels_per_edge: int) -> None:
        super().__init__()
        c = channels_per_edge
        weight = torch.zeros(len(groups) * c, edges * c)
        for g, group in enumerate(groups):
            for edge in group:
                weight[g * c + torch.arange(c), edge * c + torch.arange(c)] = 1.0 / len(group)
        self.register_buffer("weight", weight)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.einsum("ge,bet->bgt", self.weight, x)


class SkeletonResidual(nn.Module):
    """One encoder layer over ``edges``: (B, E c_in, T) -> (B, E' c_out, T / 2); ``self.edges_out`` = E' edges."""

    def __init__(self, edges: list[Edge], in_per_edge: int, out_per_edge: int, last_pool: bool = False,
                 distance: int = 2, groups: int = 10) -> None:
        super().__init__()
        near, count = neighbours(edges, distance), len(edges)
        self.residual = nn.Sequential(
            SkeletonConv(near, in_per_edge * count, out_per_edge * count, 4, stride=2, padding=1),
            nn.GroupNorm(groups, out_per_edge * count))
        self.shortcut = SkeletonConv(near, in_per_edge * count, out_per_edge * count, 1, stride=2)
        pooled, self.edges_out = pool_groups(edges, last_pool)  # the next layer's topology, pooled or not
        pool = [SkeletonPool(pooled, count, out_per_edge)] if len(pooled) < count else []
        self.common = nn.Sequential(*pool, nn.Tanh())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.common(self.residual(x) + self.shortcut(x))
