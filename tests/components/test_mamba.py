import math

import pytest
import torch
import torch.nn.functional as F

from hipkit.components import mamba as mamba_module
from hipkit.components import selective_scan as scan_module
from hipkit.components.mamba import GatedMLP, Mamba, MambaStack, causal_conv_silu


def test_causal_conv_is_the_left_padded_sum():
    torch.manual_seed(0)
    conv = torch.nn.Conv1d(3, 3, 4, groups=3)
    x = torch.randn(2, 3, 6)
    want = torch.zeros(2, 3, 6)
    for t in range(6):
        for k in range(4):  # weight k multiplies input t - 3 + k
            if t - 3 + k >= 0:
                want[:, :, t] += conv.weight[:, 0, k] * x[:, :, t - 3 + k]
    torch.testing.assert_close(causal_conv_silu(x, conv), F.silu(want + conv.bias[:, None]))


def test_the_fused_conv_runs_only_on_its_devices(monkeypatch):
    conv = torch.nn.Conv1d(3, 3, 4, groups=3)
    calls = []
    def fake_kernel(x, w, b, activation):
        calls.append((w, activation))
        return x

    monkeypatch.setattr(mamba_module, "fused_causal_conv1d", fake_kernel)
    x = torch.randn(1, 3, 5)
    assert not torch.equal(causal_conv_silu(x, conv), x) and not calls
    monkeypatch.setattr(scan_module, "KERNEL_DEVICES", ("cpu",))
    assert causal_conv_silu(x, conv) is x and calls[0][0].shape == (3, 4) and calls[0][1] == "silu"


@pytest.mark.parametrize("model", [lambda: Mamba(8, d_state=4),
                                   lambda: MambaStack(8, layers=2, d_intermediate=16, out_dim=5)])
def test_causal_and_finite_gradients(model):
    torch.manual_seed(0)
    model = model()
    x = torch.randn(2, 9, 8, requires_grad=True)
    y = model(x)
    assert y.shape[:2] == (2, 9)
    x2 = x.detach().clone()
    x2[:, 5:] = torch.randn(2, 4, 8)
    y2 = model(x2)
    torch.testing.assert_close(y2[:, :5], y[:, :5].detach())
    assert (y2[:, 5:] - y[:, 5:]).abs().amin() > 0
    y.square().sum().backward()
    for name, p in model.named_parameters():
        assert p.grad is not None and torch.isfinite(p.grad).all() and p.grad.abs().sum() > 0, name


def test_attention_stack_shapes_and_it_sees_the_future():
    torch.manual_seed(0)
    model = MambaStack(16, layers=1, d_intermediate=16, attention_heads=8).eval()
    x = torch.randn(2, 7, 16)
    y = model(x)
    x[:, -1] += 1
    assert y.shape == (2, 7, 16) and (model(x)[:, 0] - y[:, 0]).abs().amax() > 0


def test_release_init():
    torch.manual_seed(0)
    model = MambaStack(32, layers=2, d_intermediate=64, out_dim=8, attention_heads=4, d_state=6)
    mixer = model.layers[0].mixer
    dt = F.softplus(mixer.dt_proj.bias)
    assert dt.min() >= 1e-3 - 1e-7 and dt.max() <= 0.1 + 1e-7 and dt.std() > 0
    torch.testing.assert_close(-torch.exp(mixer.A_log), -torch.arange(1.0, 7.0).repeat(64, 1))
    assert torch.equal(mixer.D, torch.ones(64)) and mixer.dt_rank == 2
    assert mixer.dt_proj.weight.abs().max() <= 2**-0.5
    for linear in (model.out, model.attention.layers[0].linear1, model.attention.layers[0].self_attn.out_proj):
        assert torch.equal(linear.bias, torch.zeros_like(linear.bias))
    # out_proj / fc2: kaiming-uniform bound 1 / sqrt(fan_in), divided by sqrt(2 layers x 2 residuals)
    attention = model.attention.layers[0].self_attn
    for w in (mixer.out_proj.weight, model.layers[1].mlp.fc2.weight, attention.out_proj.weight):
        bound = 1 / math.sqrt(w.shape[1]) / 2
        assert w.abs().max() <= bound and w.abs().max() > 0.9 * bound


def test_parameter_counts_at_the_release_sizes():
    count = lambda m: sum(p.numel() for p in m.parameters())
    # Mamba(768): d_inner 1536, dt_rank 48, d_state 16, d_conv 4
    mixer = 768 * 3072 + (1536 * 4 + 1536) + 1536 * (48 + 32) + (48 * 1536 + 1536) + 1536 * 16 + 1536 + 1536 * 768
    assert count(Mamba(768)) == mixer == 3_770_880
    assert count(GatedMLP(768, 768, 768)) == 768 * 1536 + 768 * 768
    assert count(GatedMLP(512, 600, 512)) == 512 * 1280 + 640 * 512  # hidden rounded up to 640
    # the release's local face scan: MambaScan(768, d_intermediate 768, out 768, 4 layers)
    layer = mixer + 768 * 1536 + 768 * 768 + 4 * 768
    assert count(MambaStack(768, 4, 768, out_dim=768)) == 4 * layer + 2 * 768 + 768 * 768 + 768
    # MambaModel(768, 1 layer, 768): one TransformerEncoderLayer (8 heads, feed forward 768) first
    attention = 4 * (768 * 768 + 768) + 2 * (768 * 768 + 768) + 4 * 768
    assert count(MambaStack(768, 1, 768, attention_heads=8)) == attention + layer + 2 * 768


def test_bad_sizes_raise():
    with pytest.raises(ValueError, match="layers >= 1"):
        MambaStack(8, layers=0)
    with pytest.raises(ValueError, match="dt_min"):
        Mamba(8, dt_min=0.2)


def test_mamba_equals_its_recurrence_step_by_step():
    torch.manual_seed(0)
    model = Mamba(6, d_state=3, d_conv=3).double()
    h = torch.randn(2, 5, 6, dtype=torch.float64)
    x, z = (h @ model.in_proj.weight.t()).chunk(2, dim=-1)  # (B, L, 12) each
    w, bias = model.conv1d.weight[:, 0], model.conv1d.bias  # (12, 3)
    A = -torch.exp(model.A_log)
    state = torch.zeros(2, 12, 3, dtype=torch.float64)
    out = []
    for t in range(5):
        window = [x[:, t - 2 + k] if t - 2 + k >= 0 else torch.zeros_like(x[:, 0]) for k in range(3)]
        xt = F.silu(sum(w[:, k] * window[k] for k in range(3)) + bias)  # (B, 12)
        dt_low, b, c = (xt @ model.x_proj.weight.t()).split([1, 3, 3], dim=-1)  # dt_rank ceil(6 / 16) = 1
        dt = F.softplus(dt_low @ model.dt_proj.weight.t() + model.dt_proj.bias)  # (B, 12)
        state = torch.exp(dt[..., None] * A) * state + (dt * xt)[..., None] * b[:, None, :]
        y = ((state * c[:, None, :]).sum(-1) + model.D * xt) * F.silu(z[:, t])
        out.append(y @ model.out_proj.weight.t())
    torch.testing.assert_close(model(h), torch.stack(out, dim=1), rtol=1e-12, atol=1e-12)
