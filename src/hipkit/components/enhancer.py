"""Period-element enhancer (HIP §III-D "Gesture Enhancement", eq. 11): LSTM periodic decoder + weight-blended MoE.

h^fus (B, T, H) -> LSTM periodic decoder -> predicted per-frame (A, F, B, S) (B, T, N) each -> gate E_w (3 FC, softmax)
-> expert weights w (B, T, E); experts D_w (3 weight-blended FC layers) on h^fus -> periodic element (B, T, D) of
the pose layout ``layout`` (``hipkit.data.layout``; BEAT: D = 141), added to the generator's pose. Loss: sum over Z in {A, F, B, S} of the mean squared error to the PD's pseudo-targets.

Choices and fidelity notes (HIP §III-D eq. 11; AI4Animation's weight-blended experts):

- Blending (LMP/MANN): each layer holds E expert matrices; the layer applies W(w) = sum_e w_e W_e, b(w) = sum_e w_e b_e
  with the same w for all three layers; w is computed per frame. Init W ~ U(±sqrt(6 / (in * out))), b = 0
  (AI4Animation); ELU between layers, dropout before every layer (0.3). E (default 5), widths: not in the paper;
  defaults are small for CPU (the release uses gate 64, experts 1024).
- Gate input ``gate_input``: ``"symbols"`` = all predicted [A, F, B, S] (the paper's "obtained symbols"; default),
  ``"symbols_circular"`` = [A, F, B, sin 2pi S, cos 2pi S] (the same symbols with S read as the phase it is, so the
  gate is unchanged under S -> S + 1, as the wrapped parameter loss is), ``"phase"`` = S only (the HIP release),
  ``"manifold"`` = [A sin 2pi S, A cos 2pi S] (DeepPhase). ``"symbols"`` and ``"phase"`` see raw S: nothing keeps a
  predicted S inside the range seen in training over a long input.
- Mixtures ``mixtures``: ``"whole"`` (default) = one gate and one expert stack for the whole pose, as the paper
  describes one E_w and one D_w whose periodic elements are combined with both the body and the hand output;
  ``"body_hands"`` = a gate and an expert stack for the layout's body (BEAT: 27) and another for its hands (114),
  both reading the same predicted parameters, their outputs merged into the pose (``PoseLayout.merge``).
- The periodic decoder is a (default bidirectional, directions summed) one-layer LSTM + Linear -> 4N, predicting all T
  frames at once ("multiple-frame periodic signals are simultaneously predicted").
- Gradient path (not stated in the paper): by default (``detach_features=True``) the parameter loss trains only the
  periodic decoder; h^fus enters it detached, and the fusion net learns from the pose loss alone (through the decoders
  and the experts): with the parameter loss reaching h^fus, its early gradients are far larger than the pose L1's and
  drive the fusion LSTM to features that serve the phase targets, and the pose stops learning (measurements in
  docs/FIDELITY.md). ``detach_features=False`` trains end to end.
- The S error is wrapped to [-0.5, 0.5) cycles (S is a phase: 0.49 and -0.49 are close); the paper writes a plain
  squared difference. Each term is a mean over (B, T, N); the paper's weight of the sum is 1.
"""
from __future__ import annotations

import math
from typing import Literal

import torch
from torch import nn

from hipkit.components.base import Component
from hipkit.components.periodicity import PhaseParameters
from hipkit.data.layout import pose_layout


class BlendedLinear(nn.Module):
    """E expert linear layers blended per sample: x (M, in), w (M, E) -> (sum_e w_e W_e) x + sum_e w_e b_e (M, out)."""

    def __init__(self, experts: int, in_dim: int, out_dim: int) -> None:
        super().__init__()
        bound = math.sqrt(6.0 / (in_dim * out_dim))
        self.weight = nn.Parameter(torch.empty(experts, in_dim, out_dim).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.zeros(experts, out_dim))

    def forward(self, x: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
        # (w ⊗ x) @ stacked W == (sum_e w_e W_e) x without building one blended matrix per sample.
        mixed = (w[:, :, None] * x[:, None, :]).flatten(1)  # (M, E * in)
        return mixed @ self.weight.flatten(0, 1) + w @ self.bias


class PeriodicEnhancer(Component):
    """``forward(h)`` (B, T, in_dim) -> (periodic element (B, T, D), predicted PhaseParameters (B, T, N) each)."""

    def __init__(
        self,
        in_dim: int,
        channels: int = 10,
        lstm_hidden: int = 64,
        bidirectional: bool = True,
        experts: int = 5,
        gate_hidden: int = 64,
        expert_hidden: int = 128,
        dropout: float = 0.3,
        gate_input: Literal["symbols", "symbols_circular", "phase", "manifold"] = "symbols",
        detach_features: bool = True,
        mixtures: Literal["whole", "body_hands"] = "whole",
        layout: str = "beat",
        out_dim: int | None = None,
    ) -> None:
        super().__init__()
        if mixtures not in ("whole", "body_hands"):
            raise ValueError(f"mixtures must be 'whole' or 'body_hands', got {mixtures!r}")
        self.layout = pose_layout(layout)
        if out_dim is not None and out_dim != self.layout.dim:  # run configs before layouts hold out_dim
            raise ValueError(f"out_dim={out_dim} must be the width of the pose layout {layout!r} "
                             f"({self.layout.dim}); the layout sets it, leave out_dim out")
        gate_dims = {"symbols": 4 * channels, "symbols_circular": 5 * channels, "phase": channels,
                     "manifold": 2 * channels}
        if gate_input not in gate_dims:
            raise ValueError(f"gate_input must be one of {sorted(gate_dims)}, got {gate_input!r}")
        self.in_dim, self.channels, self.gate_input, self.bidirectional = in_dim, channels, gate_input, bidirectional
        self.detach_features = detach_features
        self.periodic_decoder = nn.LSTM(in_dim, lstm_hidden, batch_first=True, bidirectional=bidirectional)
        self.parameter_head = nn.Linear(lstm_hidden, 4 * channels)
        self.mixtures = mixtures
        first = self.layout.dim if mixtures == "whole" else self.layout.body_dim  # the whole pose, or the body
        self.gate, self.experts = self._mixture(gate_dims[gate_input], gate_hidden, experts, expert_hidden, first,
                                                dropout)
        if mixtures == "body_hands":
            self.hand_gate, self.hand_experts = self._mixture(gate_dims[gate_input], gate_hidden, experts,
                                                              expert_hidden, self.layout.hands_dim, dropout)
        self.dropout = nn.Dropout(dropout)

    def _mixture(self, gate_dim: int, gate_hidden: int, experts: int, expert_hidden: int, out_dim: int,
                 dropout: float) -> tuple[nn.Sequential, nn.ModuleList]:
        """A gate (3 FC, softmax over the experts) and its expert stack (3 blended layers ending at ``out_dim``)."""
        gate = nn.Sequential(
            nn.Dropout(dropout), nn.Linear(gate_dim, gate_hidden), nn.ELU(),
            nn.Dropout(dropout), nn.Linear(gate_hidden, gate_hidden), nn.ELU(),
            nn.Dropout(dropout), nn.Linear(gate_hidden, experts), nn.Softmax(dim=-1),
        )
        sizes = [self.in_dim, expert_hidden, expert_hidden, out_dim]
        return gate, nn.ModuleList(BlendedLinear(experts, a, b) for a, b in zip(sizes[:-1], sizes[1:]))

    def _stacks(self) -> list[tuple[nn.Sequential, nn.ModuleList]]:
        """[(gate, experts)]: the whole pose's, or the body's then the hands'."""
        if self.mixtures == "whole":
            return [(self.gate, self.experts)]
        return [(self.gate, self.experts), (self.hand_gate, self.hand_experts)]

    def predict_parameters(self, h: torch.Tensor) -> PhaseParameters:
        """h^fus (B, T, in_dim) -> predicted per-frame PhaseParameters (B, T, N) each."""
        out, _ = self.periodic_decoder(h.detach() if self.detach_features else h)
        if self.bidirectional:
            forward, backward = out.chunk(2, dim=-1)
            out = forward + backward
        return PhaseParameters.unstack(self.parameter_head(out))

    def gate_weights(self, params: PhaseParameters, gate: nn.Sequential | None = None) -> torch.Tensor:
        """PhaseParameters (B, T, N) each -> expert weights (B, T, E) of ``gate`` (default the first), summing to 1."""
        features = {"symbols": params.stack, "symbols_circular": params.circular, "phase": lambda: params.S,
                    "manifold": params.manifold}[self.gate_input]
        return (gate or self.gate)(features())

    def forward(self, h: torch.Tensor) -> tuple[torch.Tensor, PhaseParameters]:
        if h.ndim != 3 or h.shape[-1] != self.in_dim:
            raise ValueError(f"PeriodicEnhancer expects h^fus (B, T, {self.in_dim}), got {tuple(h.shape)}")
        params = self.predict_parameters(h)
        elements = []
        for gate, experts in self._stacks():
            weights = self.gate_weights(params, gate).flatten(0, 1)
            x = h.flatten(0, 1)
            for i, layer in enumerate(experts):
                x = layer(self.dropout(x), weights)
                if i < len(experts) - 1:
                    x = nn.functional.elu(x)
            elements.append(x.reshape(*h.shape[:2], -1))
        return (elements[0] if len(elements) == 1 else self.layout.merge(*elements)), params

    @staticmethod
    def loss(predicted: PhaseParameters, target: PhaseParameters) -> torch.Tensor:
        """Eq. 11's parameter term: sum over A, F, B, S of the mean squared error (S wrapped to [-0.5, 0.5))."""
        phase_error = predicted.S - target.S
        phase_error = phase_error - torch.round(phase_error)
        return sum(((p - t) ** 2).mean() for p, t in zip(predicted[:3], target[:3])) + (phase_error**2).mean()
