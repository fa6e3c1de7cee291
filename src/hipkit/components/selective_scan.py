"""Mamba's selective state-space scan (Gu & Dao 2023, "Mamba: Linear-Time Sequence Modeling with Selective State
Spaces"), in plain PyTorch, with the semantics of ``mamba_ssm``'s reference ``selective_scan_ref``
(state-spaces/mamba ``mamba_ssm/ops/selective_scan_interface.py``):

    delta <- softplus(delta + delta_bias)                       (bias and softplus optional)
    x_t = exp(delta_t A) * x_{t-1} + delta_t B_t u_t,  x_{-1} = 0   state (B, D, N) per step
    y_t = <x_t, C_t>_N + D u_t,   out = y * silu(z)              (D and z optional)

Shapes: u, delta, z (B, D, L); A (D, N), real; B and C each (D, N) (fixed over time), (B, N, L) (one per sample and
step, Mamba's case) or (B, G, N, L) (G groups, each shared by D / G consecutive channels); D and delta_bias (D,).
Returns out (B, D, L) in u's dtype, and the last state (B, D, N) when ``return_last_state``.

When ``mamba_ssm`` is installed and u is on a CUDA device (and not float64), its fused kernel ``selective_scan_fn``
runs instead (same arguments, same result up to float rounding).

Formulation: a loop over L that updates the whole (B, D, N) state per step (one fused multiply-add, time-major
contiguous slices) and reads y_t at once, in an autograd Function whose backward is the reverse-time scan
g_t = dL/dx_t + exp(delta_{t+1} A) g_{t+1}; no (B, D, L, N) tensor is built except the states kept for the backward,
and no autograd graph per step. Chosen over a chunked log-space scan (cumulative sums of delta A within chunks, whose
exp(-cumsum) overflows in float32 once the decay within a chunk passes ~88) and over the same loop with its decays
built in bulk, both slower on CPU (``benchmarks/bench_selective_scan.py`` and the README give the measured ratios).

Deviations from ``selective_scan_ref``: it computes in float32 whatever the input (float64 inputs lose precision);
here the compute dtype is float32 or u's dtype if wider (float64 stays float64). Complex A (S4D-Lin) is not
supported (Mamba uses real A): a ``ValueError`` says so. The fused kernel ignores the gradient of the last state (as
``mamba_ssm``); here it is propagated.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F

try:  # the fused CUDA kernel, optional
    from mamba_ssm.ops.selective_scan_interface import selective_scan_fn as fused_selective_scan
except ImportError:
    fused_selective_scan = None

KERNEL_DEVICES = ("cuda",)  # device types on which ``fused_selective_scan`` runs


class _Scan(torch.autograd.Function):
    """The recurrence, one step at a time: dt, u (L, B, D); A (D, N); B, C (L or 1, B or 1, D or 1, N)
    -> y (L, B, D), last state (B, D, N). Backward: the reverse-time scan of dL/dx_t (states kept when needed)."""

    @staticmethod
    def forward(ctx, dt, u, A, B, C):
        drive = dt * u
        x = dt.new_zeros(*dt.shape[1:], A.shape[1])
        y = torch.empty_like(dt)
        keep = any(ctx.needs_input_grad)
        states = dt.new_empty(dt.shape[0], *x.shape) if keep else None
        for t in range(dt.shape[0]):
            x = torch.addcmul(drive[t, ..., None] * B[t % B.shape[0]], torch.exp(dt[t, ..., None] * A), x)
            y[t] = (x * C[t % C.shape[0]]).sum(-1)
            if keep:
                states[t] = x
        ctx.save_for_backward(dt, u, A, B, C, states)
        return y, x

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad_y, grad_last):
        dt, u, A, B, C, states = ctx.saved_tensors
        drive = dt * u
        grad_dt, grad_drive = torch.zeros_like(dt), torch.empty_like(dt)
        grad_A, grad_B, grad_C = torch.zeros_like(A), torch.zeros_like(B), torch.zeros_like(C)
        grad_x = grad_last.clone()  # dL/dx_t, from the outputs at t and after
        for t in range(dt.shape[0] - 1, -1, -1):
            b, c = B[t % B.shape[0]], C[t % C.shape[0]]
            grad_x.addcmul_(grad_y[t, ..., None], c)
            grad_C[t % C.shape[0]] += (grad_y[t, ..., None] * states[t]).sum_to_size(c.shape)
            grad_B[t % B.shape[0]] += (grad_x * drive[t, ..., None]).sum_to_size(b.shape)
            grad_drive[t] = (grad_x * b).sum(-1)
            if t == 0:
                break
            decay = torch.exp(dt[t, ..., None] * A)
            grad_log = grad_x * states[t - 1] * decay  # dL/d(dt_t A)
            grad_dt[t] = (grad_log * A).sum(-1)
            grad_A += (grad_log * dt[t, ..., None]).sum(0)
            grad_x.mul_(decay)
        return grad_dt + grad_drive * u, grad_drive * dt, grad_A, grad_B, grad_C


def _time_major(m: torch.Tensor, name: str, batch: int, dim: int, dtype: torch.dtype) -> torch.Tensor:
    """B or C as a tensor broadcastable to the (L, B, D, N) state: (1, 1, D, N), (L, B, 1, N) or (L, B, D, N)."""
    if m.dim() == 2:
        return m.to(dtype)[None, None]
    if m.dim() == 3 and m.shape[0] == batch:
        return m.to(dtype).permute(2, 0, 1)[:, :, None, :].contiguous()
    if m.dim() == 4 and m.shape[0] == batch and dim % m.shape[1] == 0:
        return m.to(dtype).repeat_interleave(dim // m.shape[1], dim=1).permute(3, 0, 1, 2).contiguous()
    raise ValueError(
        f"selective_scan: {name} must be (D, N), (B, N, L) or (B, G, N, L) with D divisible by G "
        f"(B={batch}, D={dim}), got {tuple(m.shape)}"
    )


def selective_scan_torch(u, delta, A, B, C, D=None, z=None, delta_bias=None, delta_softplus=False,
                         return_last_state=False):
    """The PyTorch path of ``selective_scan`` (same arguments and result)."""
    if A.is_complex():
        raise ValueError("selective_scan: A must be real (D, N); complex A is not supported")
    if u.dim() != 3 or delta.shape != u.shape or A.dim() != 2 or A.shape[0] != u.shape[1]:
        raise ValueError(
            f"selective_scan: expected u and delta (B, D, L) and A (D, N), got u {tuple(u.shape)}, "
            f"delta {tuple(delta.shape)}, A {tuple(A.shape)}"
        )
    batch, dim, _ = u.shape
    dtype = torch.promote_types(u.dtype, torch.float32)
    u_c = u.to(dtype)
    delta = delta.to(dtype)
    if delta_bias is not None:
        delta = delta + delta_bias.to(dtype)[:, None]
    if delta_softplus:
        delta = F.softplus(delta)
    time_major = lambda m: m.permute(2, 0, 1).contiguous()  # (B, D, L) -> (L, B, D)
    y, last = _Scan.apply(time_major(delta), time_major(u_c), A.to(dtype),
                          _time_major(B, "B", batch, dim, dtype), _time_major(C, "C", batch, dim, dtype))
    y = y.permute(1, 2, 0)  # (B, D, L)
    if D is not None:
        y = y + u_c * D.to(dtype)[:, None]
    if z is not None:
        y = y * F.silu(z.to(dtype))
    out = y.to(u.dtype)
    return (out, last) if return_last_state else out


def selective_scan(u, delta, A, B, C, D=None, z=None, delta_bias=None, delta_softplus=False,
                   return_last_state=False):
    """The selective scan (module docstring): the fused kernel on CUDA when ``mamba_ssm`` is installed and u is not
    float64 (the kernel has no float64 build), else PyTorch."""
    scan = selective_scan_torch
    if fused_selective_scan is not None and u.device.type in KERNEL_DEVICES and u.dtype != torch.float64:
        scan = fused_selective_scan
    return scan(u, delta, A, B, C, D, z, delta_bias, delta_softplus, return_last_state)
