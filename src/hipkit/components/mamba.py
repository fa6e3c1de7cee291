"""The Mamba block (Gu & Dao 2023) and the residual stacks that MambaTalk (Xu et al. 2024) builds from it.

As in the MambaTalk release (kkakkkka/MambaTalk ``models/mamba_block.py``), which takes ``Mamba`` (Mamba-1),
``GatedMLP`` and ``Block`` from ``mamba_ssm`` (state-spaces/mamba ``modules/mamba_simple.py``, ``mlp.py``,
``block.py``) with their defaults (its ``ssm_cfg`` is empty), fused add-norm, RMSNorm and fp32 residuals off:

- ``Mamba``, (B, L, d_model) -> (B, L, d_model): in_proj (d_model -> 2 d_inner, no bias, d_inner = expand d_model)
  gives x and the gate z; x -> causal depthwise conv1d (kernel d_conv, with bias) -> SiLU -> x_proj (no bias) ->
  (dt of rank ceil(d_model / 16), B, C of d_state each); dt_proj (rank -> d_inner) without its bias, which enters the
  scan as delta_bias with softplus; A = -exp(A_log); the selective scan with D and z; out_proj (no bias).
  Init: dt_proj weight U(+-rank^-0.5), bias = softplus^-1(dt) with dt log-uniform in [dt_min, dt_max] = [1e-3, 0.1]
  clamped at 1e-4; A_log = log(1..d_state) per channel (S4D-real); D = 1. Defaults d_state 16, d_conv 4, expand 2.
- ``GatedMLP``: fc1 (d -> 2 h, no bias), y * silu(gate), fc2 (h -> out); h rounded up to a multiple of 128.
- ``MambaLayer`` (mamba_ssm's ``Block``): residual = x + residual; x = Mamba(LayerNorm(residual)); with an MLP
  (``d_intermediate`` > 0) residual = x + residual; x = GatedMLP(LayerNorm2(residual)). Returns (x, residual).
- ``MambaStack``: the release's ``MambaScan`` (``out_dim`` set: layers, add + final LayerNorm, Linear to out_dim)
  and ``MambaModel`` (``attention_heads`` > 0: first a one-layer ``nn.TransformerEncoder``, post-norm, ReLU, feed
  forward d_model, dropout 0.1, then layers and add + final LayerNorm). The release's ``_init_weights`` runs over the
  whole stack: every Linear bias zeroed except dt_proj's, and each ``out_proj.weight`` / ``fc2.weight`` (Mamba's, the
  MLP's, and also the attention's ``out_proj``) re-drawn kaiming-uniform(a = sqrt 5) and divided by
  sqrt(2 layers) (with an MLP, ``d_intermediate`` > 0, as every layer of the release; sqrt(layers) without) --
  reproduced here, attention included.

Parameter names follow the release, so its state dicts load. The causal convolution uses ``causal_conv1d`` when
installed and on CUDA, else ``nn.Conv1d`` on the input padded d_conv - 1 steps on the left (the release crops a
both-sides-padded conv; the same numbers). Mamba and ``MambaStack`` without attention are causal; the attention
layer is not (the release's mask-free encoder).
"""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from hipkit.components import selective_scan as scan

try:  # the fused CUDA kernel, optional
    from causal_conv1d import causal_conv1d_fn as fused_causal_conv1d
except ImportError:
    fused_causal_conv1d = None


def causal_conv_silu(x: torch.Tensor, conv: nn.Conv1d) -> torch.Tensor:
    """SiLU of the causal depthwise convolution (B, D, L) -> (B, D, L): output t sees inputs t - k + 1 .. t."""
    if fused_causal_conv1d is not None and x.device.type in scan.KERNEL_DEVICES:
        return fused_causal_conv1d(x, conv.weight.squeeze(1), conv.bias, activation="silu")
    return F.silu(conv(F.pad(x, (conv.kernel_size[0] - 1, 0))))


class Mamba(nn.Module):
    """Mamba-1 mixer (module docstring): ``(B, L, d_model) -> (B, L, d_model)``."""

    def __init__(self, d_model: int, d_state: int = 16, d_conv: int = 4, expand: int = 2,
                 dt_min: float = 1e-3, dt_max: float = 0.1, dt_init_floor: float = 1e-4) -> None:
        super().__init__()
        if min(d_model, d_state, d_conv, expand) < 1 or not 0 < dt_min <= dt_max:
            raise ValueError(f"Mamba: d_model, d_state, d_conv, expand must be >= 1 and 0 < dt_min <= dt_max, got "
                             f"{d_model}, {d_state}, {d_conv}, {expand}, dt [{dt_min}, {dt_max}]")
        self.d_inner, self.d_state = expand * d_model, d_state
        self.dt_rank = math.ceil(d_model / 16)
        self.in_proj = nn.Linear(d_model, 2 * self.d_inner, bias=False)
        self.conv1d = nn.Conv1d(self.d_inner, self.d_inner, d_conv, groups=self.d_inner)
        self.x_proj = nn.Linear(self.d_inner, self.dt_rank + 2 * d_state, bias=False)
        self.dt_proj = nn.Linear(self.dt_rank, self.d_inner)
        self.A_log = nn.Parameter(torch.log(torch.arange(1, d_state + 1, dtype=torch.float32)).repeat(self.d_inner, 1))
        self.D = nn.Parameter(torch.ones(self.d_inner))
        self.out_proj = nn.Linear(self.d_inner, d_model, bias=False)
        with torch.no_grad():
            bound = self.dt_rank**-0.5
            self.dt_proj.weight.uniform_(-bound, bound)
            log_dt = torch.rand(self.d_inner) * (math.log(dt_max) - math.log(dt_min)) + math.log(dt_min)
            dt = log_dt.exp().clamp(min=dt_init_floor)
            self.dt_proj.bias.copy_(dt + torch.log(-torch.expm1(-dt)))  # softplus(bias) = dt
        self.dt_proj.bias._no_reinit = True

    def forward(self, hidden: torch.Tensor) -> torch.Tensor:
        x, z = self.in_proj(hidden).transpose(1, 2).chunk(2, dim=1)  # (B, d_inner, L) each
        x = causal_conv_silu(x, self.conv1d)
        dt, b, c = self.x_proj(x.transpose(1, 2)).split([self.dt_rank, self.d_state, self.d_state], dim=-1)
        dt = (dt @ self.dt_proj.weight.t()).transpose(1, 2)  # (B, d_inner, L); the bias enters as delta_bias
        y = scan.selective_scan(
            x, dt, -torch.exp(_fp32(self.A_log)), b.transpose(1, 2).contiguous(), c.transpose(1, 2).contiguous(),
            _fp32(self.D), z=z, delta_bias=_fp32(self.dt_proj.bias), delta_softplus=True,
        )
        return self.out_proj(y.transpose(1, 2))


class GatedMLP(nn.Module):
    """``(..., d) -> (..., out)``: fc2(a * silu(g)) with (a, g) = fc1(x); hidden rounded up to ``multiple_of``."""

    def __init__(self, d: int, hidden: int, out: int, multiple_of: int = 128) -> None:
        super().__init__()
        hidden = -(-hidden // multiple_of) * multiple_of
        self.fc1 = nn.Linear(d, 2 * hidden, bias=False)
        self.fc2 = nn.Linear(hidden, out, bias=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        a, gate = self.fc1(x).chunk(2, dim=-1)
        return self.fc2(a * F.silu(gate))


class MambaLayer(nn.Module):
    """mamba_ssm's ``Block`` (add -> norm -> mixer [-> add -> norm -> MLP]): (x, residual) -> (x, residual)."""

    def __init__(self, d_model: int, d_intermediate: int, eps: float = 1e-5, **mamba) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(d_model, eps=eps)
        self.mixer = Mamba(d_model, **mamba)
        if d_intermediate > 0:
            self.norm2 = nn.LayerNorm(d_model, eps=eps)
            self.mlp = GatedMLP(d_model, d_intermediate, d_model)
        else:
            self.mlp = None

    def forward(self, x: torch.Tensor, residual: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor]:
        residual = x if residual is None else x + residual
        x = self.mixer(self.norm(residual))
        if self.mlp is not None:
            residual = x + residual
            x = self.mlp(self.norm2(residual))
        return x, residual


class MambaStack(nn.Module):
    """The release's ``MambaScan`` / ``MambaModel`` (module docstring): ``(B, L, d_model) -> (B, L, out_dim)``."""

    def __init__(self, d_model: int, layers: int = 1, d_intermediate: int = 0, out_dim: int | None = None,
                 attention_heads: int = 0, eps: float = 1e-5, **mamba) -> None:
        super().__init__()
        if layers < 1 or d_intermediate < 0 or attention_heads < 0:
            raise ValueError(f"MambaStack: layers >= 1, d_intermediate >= 0 and attention_heads >= 0 expected, got "
                             f"{layers}, {d_intermediate}, {attention_heads}")
        self.attention = None
        if attention_heads:
            layer = nn.TransformerEncoderLayer(d_model, attention_heads, dim_feedforward=d_model, batch_first=True)
            self.attention = nn.TransformerEncoder(layer, num_layers=1, enable_nested_tensor=False)
        self.layers = nn.ModuleList(MambaLayer(d_model, d_intermediate, eps, **mamba) for _ in range(layers))
        self.norm_f = nn.LayerNorm(d_model, eps=eps)
        self.out = nn.Linear(d_model, out_dim) if out_dim is not None else None
        self.apply(lambda m: _release_init(m, layers * (2 if d_intermediate else 1)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.attention is not None:
            x = self.attention(x)
        residual = None
        for layer in self.layers:
            x, residual = layer(x, residual)
        x = self.norm_f(x + residual)
        return x if self.out is None else self.out(x)


def _fp32(p: torch.Tensor) -> torch.Tensor:
    """At least float32 (the release keeps A, D and the dt bias in float32 for half-precision models)."""
    return p.to(torch.promote_types(p.dtype, torch.float32))


def _release_init(module: nn.Module, residuals: int) -> None:
    """mamba_ssm's ``_init_weights`` as the release applies it to every submodule (module docstring)."""
    if isinstance(module, nn.Linear) and module.bias is not None and not getattr(module.bias, "_no_reinit", False):
        nn.init.zeros_(module.bias)
    for name, p in module.named_parameters():
        if name in ("out_proj.weight", "fc2.weight"):
            nn.init.kaiming_uniform_(p, a=math.sqrt(5))
            with torch.no_grad():
                p /= math.sqrt(residuals)
