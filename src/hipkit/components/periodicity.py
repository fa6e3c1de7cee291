"""Periodicity disentanglement (PD, HIP §III-B, eqs. 1-6): a DeepPhase periodic autoencoder with a non-periodic branch.

Window x (M, W, D) -> encoder E_d -> latent y (M, N, W) -> periodic branch (FFT layer -> A, F, B; per-channel FC
+ atan2 -> S; sinusoid y_p) + optional non-periodic branch E_np(y) -> decoder D_bh(y_p + y_np) -> (M, W, D), with
D the width of the PD's input signal in the pose layout ``layout`` (``hipkit.data.layout``): the joints' positions'
3 J for ``input="velocity"``, the pose's channels for ``"rotation"`` (BEAT: 47 x 3 = 141 and 141; BEAT2: 165, 333).

Choices and fidelity notes (HIP §III-B eqs. 1-6; DeepPhase's PAE, AI4Animation ``PAE.py``):

- Amplitude: eq. 2 writes A = sqrt(2/T * sum P); with P = |Q|^2 that is sqrt(T/2) too large. The default
  ``amplitude="deepphase"`` uses A = 2 sqrt(sum_{j>=1} |Q_j|^2) / W (exact for a pure tone); ``"paper_literal"``
  keeps eq. 2.
- F is the power-weighted mean of the bin frequencies j * fps / W (Hz), both sums over j = 1..K (eq. 2's j = 1..T is a
  typo); B = Re(Q_0) / W. A, F, B, S are one scalar per channel and window, shape (M, N) (not R^K as eq. 2 says).
- S = atan2(s_y, s_x) / 2pi in cycles, (-0.5, 0.5] (eq. 3 gives radians but eq. 4 multiplies by 2pi again); one
  Linear(W -> 2) per channel. Eq. 4 is kept with its sign: y_p = A sin(2pi (F t - S)) + B (DeepPhase's code adds S),
  over the centred time vector t = (k - (W-1)/2) / fps seconds (the "T" of eq. 4).
- E_d follows DeepPhase's latest PAE: Conv1d(D -> hidden, kernel) -> LayerNorm over time (one scale per time index)
  -> ELU -> Conv1d(hidden -> N, kernel), linear latent. D_bh is one Conv1d(N -> D, kernel) as the paper says.
  E_np = (np_layers - 1) x [Conv1d(N, N, 3) -> BatchNorm1d -> ELU] + Conv1d(N, N, 3) (the paper: "multiple
  convolutional and normalization layers", no sizes).
- Input (ambiguous in the paper): ``"velocity"`` = world-space joint velocity (the paper's text) from ``positions``,
  first differences per frame (BEAT: cm), the first frame repeating the second's velocity; ``"rotation"`` = the
  normalised pose (what eqs. 5-6 reconstruct). No input normalisation (as DeepPhase).
- Loss (eq. 6): mean L1 + velocity_weight * mean L1 of first differences (unit dt = one frame); lambda_u is not
  given in the paper (default 1.0).
- ``fps`` is the frame rate of the signal the PD reads (default 15, BEAT's; a BEAT2 recipe sets 30): F, S and the
  time vector are in its seconds. Nothing checks it against the layout, since ``hipkit analyze`` runs a PD on takes
  at their own rate.
- Windows: odd W (default 33, the longest odd window inside a 34-frame clip; 2.2 s at 15 fps) centred on a pivot
  frame, indices clamped to the clip (edge frames repeated, DeepPhase's rule). ``sequence_parameters`` gives
  per-frame parameters either with one window centred on every frame (``mode="sliding"``, stride 1, DeepPhase) or,
  cheaper, from the one window centred on the clip's middle frame with its phase carried along the clip
  (``mode="clip"``); ``phase_parameters`` gives that middle window's parameters. Training draws one random pivot per
  clip and step; validation uses the middle frame. Clips are the 34-frame training windows, so windows near a clip
  end repeat its edge frames where DeepPhase would see the neighbouring frames of the whole take.
"""
from __future__ import annotations

import math
from typing import Literal, NamedTuple

import torch
from lightning.pytorch.cli import OptimizerCallable
from torch import nn

from hipkit.components.base import Component
from hipkit.data.layout import pose_layout

_EPS = 1e-8


class PhaseParameters(NamedTuple):
    """Amplitude, frequency (Hz), offset and phase shift (cycles), each (..., N)."""

    A: torch.Tensor
    F: torch.Tensor
    B: torch.Tensor
    S: torch.Tensor

    def stack(self) -> torch.Tensor:
        """(..., 4N) ordered [A, F, B, S]."""
        return torch.cat(tuple(self), dim=-1)

    @classmethod
    def unstack(cls, x: torch.Tensor) -> PhaseParameters:
        """Inverse of ``stack``: (..., 4N) -> four (..., N)."""
        return cls(*x.chunk(4, dim=-1))

    def circular(self) -> torch.Tensor:
        """(..., 5N) [A, F, B, sin 2pi S, cos 2pi S]: every parameter, S as a point on the circle (S + 1 = S)."""
        angle = 2 * math.pi * self.S
        return torch.cat([self.A, self.F, self.B, torch.sin(angle), torch.cos(angle)], dim=-1)

    def manifold(self) -> torch.Tensor:
        """DeepPhase's phase manifold (..., 2N): [A sin 2pi S, A cos 2pi S] per channel (B excluded)."""
        angle = 2 * math.pi * self.S
        return torch.cat([self.A * torch.sin(angle), self.A * torch.cos(angle)], dim=-1)


def fft_parameters(
    y: torch.Tensor, fps: float, amplitude: Literal["deepphase", "paper_literal"] = "deepphase"
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Differentiable FFT layer (eqs. 1-2): y (..., W) -> A, F (Hz), B, each (...). DC is excluded from A and F."""
    window = y.shape[-1]
    spectrum = torch.fft.rfft(y, dim=-1)
    power = (spectrum.real**2 + spectrum.imag**2)[..., 1:]
    frequencies = torch.fft.rfftfreq(window, d=1.0 / fps, device=y.device, dtype=y.dtype)[1:]
    total = power.sum(dim=-1)
    frequency = (power * frequencies).sum(dim=-1) / (total + _EPS)
    if amplitude == "deepphase":
        amp = 2.0 * torch.sqrt(total + _EPS) / window
    elif amplitude == "paper_literal":
        amp = torch.sqrt(2.0 / window * total + _EPS)
    else:
        raise ValueError(f"amplitude must be 'deepphase' or 'paper_literal', got {amplitude!r}")
    return amp, frequency, spectrum.real[..., 0] / window


def centred_windows(x: torch.Tensor, centres: torch.Tensor, window: int) -> torch.Tensor:
    """x (B, T, D), centres (B, C) int64 -> (B, C, window, D); indices clamped to [0, T-1]."""
    offsets = torch.arange(window, device=x.device) - (window - 1) // 2
    index = (centres[..., None] + offsets).clamp(0, x.shape[1] - 1)  # (B, C, W)
    batch = torch.arange(x.shape[0], device=x.device)[:, None, None]
    return x[batch, index]


class PeriodicityDisentanglement(Component):
    """PD autoencoder on windows ``(M, W, D)``; its (A, F, B, S) are the enhancer's pseudo-targets."""

    def __init__(
        self,
        channels: int = 10,
        non_periodic: bool = True,
        input: Literal["velocity", "rotation"] = "velocity",
        window: int = 33,
        fps: float = 15.0,
        hidden: int = 47,
        kernel: int | None = None,
        np_layers: int = 2,
        velocity_weight: float = 1.0,
        amplitude: Literal["deepphase", "paper_literal"] = "deepphase",
        optimizer: OptimizerCallable = torch.optim.AdamW,
        layout: str = "beat",
    ) -> None:
        super().__init__()
        kernel = window if kernel is None else kernel
        self.layout = pose_layout(layout)
        if window % 2 == 0 or kernel % 2 == 0:
            raise ValueError(f"PD window and kernel must be odd (centred pivot), got window={window}, kernel={kernel}")
        if input not in ("velocity", "rotation") or amplitude not in ("deepphase", "paper_literal"):
            raise ValueError(f"PD input must be velocity|rotation and amplitude deepphase|paper_literal, "
                             f"got {input!r}, {amplitude!r}")
        self.save_hyperparameters(ignore=["optimizer"])  # keeps checkpoints weights_only-loadable
        self.channels, self.window, self.fps, self.input = channels, window, fps, input
        self.velocity_weight, self.amplitude, self.optimizer = velocity_weight, amplitude, optimizer
        pad = kernel // 2
        self.signal_dim = self.layout.position_dim if input == "velocity" else self.layout.dim  # D
        self.encoder = nn.Sequential(
            nn.Conv1d(self.signal_dim, hidden, kernel, padding=pad), nn.LayerNorm(window), nn.ELU(),
            nn.Conv1d(hidden, channels, kernel, padding=pad),
        )
        bound = 1.0 / math.sqrt(window)  # nn.Linear's default init, one Linear(W -> 2) per channel
        self.phase_weight = nn.Parameter(torch.empty(channels, window, 2).uniform_(-bound, bound))
        self.phase_bias = nn.Parameter(torch.empty(channels, 2).uniform_(-bound, bound))
        self.non_periodic = None
        if non_periodic:
            layers: list[nn.Module] = []
            for _ in range(np_layers - 1):
                layers += [nn.Conv1d(channels, channels, 3, padding=1), nn.BatchNorm1d(channels), nn.ELU()]
            self.non_periodic = nn.Sequential(*layers, nn.Conv1d(channels, channels, 3, padding=1))
        self.decoder = nn.Conv1d(channels, self.signal_dim, kernel, padding=pad)
        self.register_buffer("time", (torch.arange(window) - (window - 1) / 2) / fps, persistent=False)

    def inputs(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """The PD's signal C^bh of a batch: (B, T, D) joint velocities per frame or the normalised pose."""
        key = "positions" if self.input == "velocity" else "pose"
        if key not in batch:
            raise KeyError(f"PD with input={self.input!r} needs batch[{key!r}]; batch has {sorted(batch)}")
        x = batch[key]
        if self.input == "rotation":
            if x.ndim != 3 or x.shape[-1] != self.signal_dim:
                raise ValueError(f"batch['pose'] must be (B, T, {self.signal_dim}), got {tuple(x.shape)}")
            return x
        joints = len(self.layout.joints)
        if x.ndim != 4 or x.shape[-2:] != (joints, 3) or x.shape[1] < 2:
            raise ValueError(f"batch['positions'] must be (B, T>=2, {joints}, 3), got {tuple(x.shape)}")
        velocity = x.flatten(2).diff(dim=1)
        return torch.cat([velocity[:, :1], velocity], dim=1)

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """Windows (M, W, D) -> latent y (M, N, W)."""
        if x.ndim != 3 or x.shape[1:] != (self.window, self.signal_dim):
            raise ValueError(f"PD windows must be (M, {self.window}, {self.signal_dim}), got {tuple(x.shape)}")
        return self.encoder(x.transpose(1, 2))

    def parameters_of(self, y: torch.Tensor) -> PhaseParameters:
        """Latent y (M, N, W) -> A, F, B (FFT layer) and S (per-channel FC + atan2), each (M, N)."""
        amp, frequency, offset = fft_parameters(y, self.fps, self.amplitude)
        s = torch.einsum("mnw,nwk->mnk", y, self.phase_weight) + self.phase_bias
        return PhaseParameters(amp, frequency, offset, torch.atan2(s[..., 1], s[..., 0]) / (2 * math.pi))

    def periodic_latent(self, params: PhaseParameters) -> torch.Tensor:
        """Eq. 4: y_p = A sin(2pi (F t - S)) + B over the centred time vector, (M, N, W)."""
        a, f, b, s = (p[..., None] for p in params)
        return a * torch.sin(2 * math.pi * (f * self.time - s)) + b

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, PhaseParameters]:
        """Windows (M, W, D) -> reconstruction (M, W, D) and the window's PhaseParameters (M, N)."""
        y = self.encode(x)
        params = self.parameters_of(y)
        latent = self.periodic_latent(params)
        if self.non_periodic is not None:
            latent = latent + self.non_periodic(y)
        return self.decoder(latent).transpose(1, 2), params

    def _signal(self, x: torch.Tensor | dict[str, torch.Tensor]) -> torch.Tensor:
        return self.inputs(x) if isinstance(x, dict) else x

    def phase_parameters(self, x: torch.Tensor | dict[str, torch.Tensor]) -> PhaseParameters:
        """Clip (B, T, D) or batch -> PhaseParameters (B, N) of the window centred on frame T // 2."""
        signal = self._signal(x)
        centre = torch.full((signal.shape[0], 1), signal.shape[1] // 2, device=signal.device)
        return self.parameters_of(self.encode(centred_windows(signal, centre, self.window)[:, 0]))

    def sequence_parameters(
        self, x: torch.Tensor | dict[str, torch.Tensor], mode: Literal["sliding", "clip"] = "sliding"
    ) -> PhaseParameters:
        """Sequence (B, T, D) or batch -> per-frame PhaseParameters (B, T, N).

        ``"sliding"``: one window centred on every frame (DeepPhase; B*T encoder passes). ``"clip"``: the window
        centred on frame c = T // 2 only; its A, F, B hold for every frame and its phase is carried to frame t as
        S_t = S - F (t - c) / fps, wrapped to [-0.5, 0.5] (the same sinusoid seen from frame t; one pass per clip).
        """
        signal = self._signal(x)
        b, t = signal.shape[:2]
        if mode == "clip":
            amp, frequency, offset, phase = self.phase_parameters(signal)
            shift = (torch.arange(t, device=signal.device) - t // 2) / self.fps  # (T,) seconds
            phase = phase[:, None] - frequency[:, None] * shift[None, :, None]
            return PhaseParameters(*(p[:, None].expand(b, t, -1) for p in (amp, frequency, offset)),
                                   phase - torch.round(phase))
        if mode != "sliding":
            raise ValueError(f"sequence_parameters mode must be 'sliding' or 'clip', got {mode!r}")
        centres = torch.arange(t, device=signal.device).expand(b, t)
        windows = centred_windows(signal, centres, self.window).flatten(0, 1)  # (B*T, W, D)
        params = self.parameters_of(self.encode(windows))
        return PhaseParameters(*(p.reshape(b, t, -1) for p in params))

    def manifold(
        self, x: torch.Tensor | dict[str, torch.Tensor], mode: Literal["sliding", "clip"] = "sliding"
    ) -> torch.Tensor:
        """Per-frame phase manifold (B, T, 2N) of a sequence or batch (see ``PhaseParameters.manifold``)."""
        return self.sequence_parameters(x, mode).manifold()

    def loss(self, target: torch.Tensor, reconstruction: torch.Tensor) -> torch.Tensor:
        """Eq. 6: L1 + velocity_weight * L1 of the first differences (means over all elements)."""
        error = reconstruction - target
        return error.abs().mean() + self.velocity_weight * error.diff(dim=1).abs().mean()

    def _step(self, signal: torch.Tensor, centres: torch.Tensor, stage: str) -> torch.Tensor:
        windows = centred_windows(signal, centres, self.window)[:, 0]
        reconstruction, _ = self(windows)
        loss = self.loss(windows, reconstruction)
        self.log(f"{stage}/loss", loss, prog_bar=True, batch_size=windows.shape[0], sync_dist=stage != "train")
        return loss

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        signal = self.inputs(batch)
        centres = torch.randint(0, signal.shape[1], (signal.shape[0], 1), device=signal.device)
        return self._step(signal, centres, "train")

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        signal = self.inputs(batch)
        centres = torch.full((signal.shape[0], 1), signal.shape[1] // 2, device=signal.device)
        return self._step(signal, centres, "val")

    def configure_optimizers(self) -> torch.optim.Optimizer:
        return self.optimizer(self.parameters())
