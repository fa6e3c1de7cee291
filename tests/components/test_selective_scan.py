import pytest
import torch
import torch.nn.functional as F

from hipkit.components import selective_scan as scan_module
from hipkit.components.selective_scan import selective_scan, selective_scan_torch


def naive_scan(u, delta, A, B, C, D=None, z=None, delta_bias=None, delta_softplus=False):
    """One time step at a time, one (b, d) row of the state at a time: the definition, written out."""
    if delta_bias is not None:
        delta = delta + delta_bias[:, None]
    if delta_softplus:
        delta = F.softplus(delta)
    batch, dim, length = u.shape
    n = A.shape[1]
    out = torch.zeros_like(u)
    last = torch.zeros(batch, dim, n, dtype=u.dtype)
    for b in range(batch):
        for d in range(dim):
            x = torch.zeros(n, dtype=u.dtype)
            for t in range(length):
                def at(m):
                    if m.dim() == 2:
                        return m[d]
                    if m.dim() == 3:
                        return m[b, :, t]
                    return m[b, d // (dim // m.shape[1]), :, t]
                x = torch.exp(delta[b, d, t] * A[d]) * x + delta[b, d, t] * at(B) * u[b, d, t]
                y = (x * at(C)).sum()
                if D is not None:
                    y = y + D[d] * u[b, d, t]
                if z is not None:
                    y = y * F.silu(z[b, d, t])
                out[b, d, t] = y
            last[b, d] = x
    return out, last


def random_inputs(seed=0, batch=2, dim=4, n=3, length=7, bc="variable", groups=2):
    g = torch.Generator().manual_seed(seed)
    r = lambda *s: torch.randn(*s, generator=g, dtype=torch.float64)
    shape = {"fixed": (dim, n), "variable": (batch, n, length), "grouped": (batch, groups, n, length)}[bc]
    return dict(
        u=r(batch, dim, length), delta=r(batch, dim, length),
        A=-torch.rand(dim, n, generator=g, dtype=torch.float64) * 2,
        B=r(*shape), C=r(*shape), D=r(dim), z=r(batch, dim, length), delta_bias=r(dim) * 0.1,
    )


@pytest.mark.parametrize("bc", ["fixed", "variable", "grouped"])
@pytest.mark.parametrize("options", [dict(delta_softplus=True), dict(D=None, z=None, delta_bias=None)])
def test_matches_the_naive_loop_and_its_gradients(bc, options):
    inputs = random_inputs(bc=bc) | options
    inputs = {k: (v.requires_grad_() if isinstance(v, torch.Tensor) else v) for k, v in inputs.items()}
    out, last = selective_scan_torch(**inputs, return_last_state=True)
    ref, ref_last = naive_scan(**inputs)
    assert out.dtype == torch.float64 and out.shape == (2, 4, 7) and last.shape == (2, 4, 3)
    torch.testing.assert_close(out, ref, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(last, ref_last, rtol=1e-12, atol=1e-12)
    weights = torch.randn_like(out)
    leaves = [v for v in inputs.values() if isinstance(v, torch.Tensor)]
    grads = torch.autograd.grad((out * weights).sum() + last.sum(), leaves)
    ref_grads = torch.autograd.grad((ref * weights).sum() + ref_last.sum(), leaves)
    for got, want in zip(grads, ref_grads):
        torch.testing.assert_close(got, want, rtol=1e-10, atol=1e-10)


def test_float32_inputs_keep_their_dtype_and_match_float64():
    inputs = random_inputs(seed=3, bc="variable")
    out32 = selective_scan_torch(**{k: v.float() for k, v in inputs.items()}, delta_softplus=True)
    assert out32.dtype == torch.float32
    out64 = selective_scan_torch(**inputs, delta_softplus=True)
    torch.testing.assert_close(out32.double(), out64, rtol=1e-4, atol=1e-5)


def test_bad_shapes_name_the_field():
    inputs = random_inputs()
    with pytest.raises(ValueError, match="C must be"):
        selective_scan_torch(**(inputs | dict(C=torch.zeros(2, 3, 3, 7, dtype=torch.float64))))
    with pytest.raises(ValueError, match="A must be real"):
        selective_scan_torch(**(inputs | dict(A=torch.zeros(4, 3, dtype=torch.complex64))))


def test_the_fused_kernel_runs_only_on_its_devices(monkeypatch):
    calls = []

    def fake_kernel(*args):
        calls.append(args)
        return "fused"

    inputs = {key: value.float() for key, value in random_inputs().items()}
    monkeypatch.setattr(scan_module, "fused_selective_scan", fake_kernel)
    assert isinstance(selective_scan(**inputs), torch.Tensor) and not calls  # CPU tensors: PyTorch path
    monkeypatch.setattr(scan_module, "KERNEL_DEVICES", ("cpu",))
    assert isinstance(selective_scan(**random_inputs()), torch.Tensor) and not calls  # float64: PyTorch path
    assert selective_scan(**inputs, delta_softplus=True) == "fused"
    u, delta, A, B, C, D, z, delta_bias, softplus, last = calls[0]
    assert u is inputs["u"] and C is inputs["C"] and delta_bias is inputs["delta_bias"] and softplus and not last
    monkeypatch.setattr(scan_module, "fused_selective_scan", None)  # not installed: PyTorch path on any device
    assert isinstance(selective_scan(**inputs), torch.Tensor)
