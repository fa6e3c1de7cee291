"""Mamba's selective state-space scan (Gu & Dao 2023, "Mamba: Linear-Time Sequence Modeling with Selective State
Spaces"), in plain PyTorch, with the semantics of ``mamba_ssm``'s reference ``selective_scan_ref``
(state-spaces/mamba ``mamba_ssm/ops/selective_scan_interface.py``):

    delta <- softplus(delta + delta_bias)                       (bias and softplus optional)
    x_t = exp(delta_t A) * x_{t-1} + delta_t B_t u_t,  x_{-1} = 0   state (B, D, N) per step
    y_t = <x_t, C_t>_N + D u_t,   out = y * silu(z)              (D and z optional)

Shapes: u, delta, z (B, D, L); A (D, N), real; B and C each (D, N) (fixed over time), (B, N, L) (one per sample and
step, Mamba's case) or (B, G, N, L) (G groups, each shared by D / G consecutive channels); D and delta_bias (D,).
Returns out (B, D, L) in u's dtype, and the last state (B, D, N) when ``return_last_state``.

When ``mamba_ssm`` is installed and u is on a CUDA device, its fused kernel ``selective_scan_fn`` runs instead (same
arguments, same result up to float rounding).

Formulation (measured): the recurrence is a loop over L with the whole (B, D, N) state updated at once per step
(one fused multiply-add), time-major so each step reads contiguous memory, inside an autograd Function whose
backward is the reverse-time scan g_t = dL/dx_t + a_{t+1} g_{t+1} (a = exp(delta A)), so no autograd graph is built
per step. A chunked log-space formulation (cumulative sums of delta A within chunks of 16 steps, loop over chunks)
was 4x (L = 34) to 18x (L = 300) slower forward + backward on one CPU thread at B 64, D 256, N 16, and it overflows
exp(-cumsum) when the decay within a chunk passes ~88 in float32; the loop has no such limit.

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


class LinearRecurrence(torch.autograd.Function):
    """h_t = a_t * h_{t-1} + b_t with h_{-1} = 0, over the first dimension: a, b (L, ...) -> h (L, ...)."""

    @staticmethod
    def forward(ctx, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        h = torch.empty_like(b)
        h[0] = b[0]
        for t in range(1, b.shape[0]):
            torch.addcmul(b[t], a[t], h[t - 1], out=h[t])
        ctx.save_for_backward(a, h)
        return h

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad_h: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        a, h = ctx.saved_tensors
        grad_b = torch.empty_like(grad_h)  # dL/db_t = dL/dh_t (total, through later steps too)
        grad_b[-1] = grad_h[-1]
        for t in range(grad_h.shape[0] - 2, -1, -1):
            torch.addcmul(grad_h[t], a[t + 1], grad_b[t + 1], out=grad_b[t])
        grad_a = torch.zeros_like(a)
        torch.mul(grad_b[1:], h[:-1], out=grad_a[1:])
        return grad_a, grad_b


def _time_major(m: torch.Tensor, name: str, batch: int, dim: int, dtype: torch.dtype) -> torch.Tensor:
    """B or C as a tensor broadcastable to the (L, B, D, N) state: (1, 1, D, N), (L, B, 1, N) or (L, B, D, N)."""
    if m.dim() == 2:
        return m.to(dtype)[None, None]
    if m.dim() == 3 and m.shape[0] == batch:
        return m.to(dtype).permute(2, 0, 1)[:, :, None, :]
    if m.dim() == 4 and m.shape[0] == batch and dim % m.shape[1] == 0:
        return m.to(dtype).repeat_interleave(dim // m.shape[1], dim=1).permute(3, 0, 1, 2)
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
    delta_t = delta.permute(2, 0, 1)[..., None]  # (L, B, D, 1)
    decay = torch.exp(delta_t * A.to(dtype))  # (L, B, D, N)
    drive = (delta_t * u_c.permute(2, 0, 1)[..., None]) * _time_major(B, "B", batch, dim, dtype)
    state = LinearRecurrence.apply(decay, drive.contiguous())  # (L, B, D, N)
    y = (state * _time_major(C, "C", batch, dim, dtype)).sum(-1).permute(1, 2, 0)  # (B, D, L)
    if D is not None:
        y = y + u_c * D.to(dtype)[:, None]
    if z is not None:
        y = y * F.silu(z.to(dtype))
    out = y.to(u.dtype)
    return (out, state[-1]) if return_last_state else out


def selective_scan(u, delta, A, B, C, D=None, z=None, delta_bias=None, delta_softplus=False,
                   return_last_state=False):
    """The selective scan (module docstring): the fused kernel on CUDA when ``mamba_ssm`` is installed, else PyTorch."""
    scan = selective_scan_torch
    if fused_selective_scan is not None and u.device.type in KERNEL_DEVICES:
        scan = fused_selective_scan
    return scan(u, delta, A, B, C, D, z, delta_bias, delta_softplus, return_last_state)
