import math

import pytest
import torch
from torch import nn

from hipkit.components.diffusion import GaussianDiffusion, ddim_timesteps, repaint_path, window_bounds


def abar(diffusion, t, x):
    """alphas_cumprod[t] as (B, 1, 1) float64."""
    return diffusion.alphas_cumprod[t].view(-1, 1, 1)


def eps_oracle(diffusion, target):
    """The exact noise for data that is the single sequence ``target`` (B, T, D), or ``cond`` where target is None;
    coefficients in float64 (1 - abar in float32 loses 3 digits at t = 0)."""

    def model(x, t, cond):
        x0 = cond if target is None else target
        a = abar(diffusion, t, x)
        return (x - a.sqrt().to(x.dtype) * x0) / (1 - a).sqrt().to(x.dtype)

    return model


def seeded(seed):
    return torch.Generator().manual_seed(seed)


def test_linear_schedule_matches_its_formulas():
    d = GaussianDiffusion(steps=1000)
    assert d.betas.dtype == torch.float64 and d.betas.shape == (1000,)
    assert d.betas[0].item() == pytest.approx(1e-4, abs=1e-15) and d.betas[-1].item() == pytest.approx(0.02, abs=1e-15)
    assert d.betas[500].item() == pytest.approx(1e-4 + 500 / 999 * (0.02 - 1e-4), rel=1e-12)
    for t in (0, 10, 500, 999):
        product = math.prod(1 - b for b in d.betas[: t + 1].tolist())
        assert d.alphas_cumprod[t].item() == pytest.approx(product, rel=1e-12)
    assert d.alphas_cumprod_prev[0] == 1 and d.alphas_cumprod_prev[7] == d.alphas_cumprod[6]
    posterior = d.betas[5] * (1 - d.alphas_cumprod[4]) / (1 - d.alphas_cumprod[5])
    assert d.posterior_variance[5].item() == pytest.approx(posterior.item(), rel=1e-12)
    assert d.posterior_variance[0] == 0


def test_cosine_schedule_is_nichol_and_dhariwal():
    d = GaussianDiffusion(steps=1000, schedule="cosine")

    def f(u):
        return math.cos((u + 0.008) / 1.008 * math.pi / 2) ** 2

    for t in (0, 100, 500, 900):
        assert d.alphas_cumprod[t].item() == pytest.approx(f((t + 1) / 1000) / f(0), rel=1e-9)
    assert d.betas.max().item() == pytest.approx(0.999) and d.betas.dtype == torch.float64


@pytest.mark.parametrize("kwargs, match", [
    ({"schedule": "quadratic"}, "schedule"), ({"prediction": "v"}, "prediction"), ({"steps": 0}, "steps"),
    ({"beta_start": 0.1, "beta_end": 0.01}, "beta_start"),
])
def test_invalid_arguments_name_what_was_expected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GaussianDiffusion(**kwargs)


def test_q_sample_has_the_forward_process_mean_and_variance_in_the_input_dtype():
    d = GaussianDiffusion()
    x0 = torch.tensor([[[1.0, -2.0, 0.5]]]).expand(20000, 1, 3)
    t = torch.full((20000,), 300)
    x_t = d.q_sample(x0, t, torch.randn(x0.shape, generator=seeded(0)))
    a = d.alphas_cumprod[300].item()
    assert x_t.dtype == torch.float32
    torch.testing.assert_close(x_t.mean(0)[0], math.sqrt(a) * x0[0, 0], atol=0.02, rtol=0)
    torch.testing.assert_close(x_t.var(0)[0], torch.full((3,), 1 - a), atol=0.03, rtol=0)


@pytest.mark.parametrize("prediction", ["eps", "x0"])
def test_predict_x0_eps_inverts_q_sample_given_the_true_noise(prediction):
    d = GaussianDiffusion(prediction=prediction)
    x0, noise = torch.randn(4, 5, 3, dtype=torch.float64), torch.randn(4, 5, 3, dtype=torch.float64)
    t = torch.tensor([0, 17, 500, 999])
    x_t = d.q_sample(x0, t, noise)
    x0_hat, eps_hat = d.predict_x0_eps(noise if prediction == "eps" else x0, x_t, t)
    torch.testing.assert_close(x0_hat, x0, atol=1e-10, rtol=0)
    torch.testing.assert_close(eps_hat, noise, atol=1e-10, rtol=0)


def test_ddim_timesteps_are_evenly_spaced_from_zero():
    assert ddim_timesteps(1000, 25) == list(range(960, -1, -40))  # DiffSHEG's ddim25
    assert ddim_timesteps(10, 3) == [6, 3, 0] and ddim_timesteps(5, 5) == [4, 3, 2, 1, 0]
    with pytest.raises(ValueError, match="DDIM steps"):
        ddim_timesteps(10, 11)


@pytest.mark.parametrize("steps", [1, 7, 25, 1000])
def test_ddim_with_the_oracle_recovers_the_data_point_in_any_step_count(steps):
    d = GaussianDiffusion()
    target = torch.randn(2, 6, 3, generator=seeded(1))
    sample = d.ddim_sample(eps_oracle(d, target), (2, 6, 3), None, steps=steps, generator=seeded(2))
    assert sample.dtype == torch.float32
    torch.testing.assert_close(sample, target, atol=1e-5, rtol=0)


def test_ddpm_with_the_oracle_ends_at_the_data_point():
    d = GaussianDiffusion()
    target = torch.randn(2, 6, 3, generator=seeded(1))
    sample = d.ddpm_sample(eps_oracle(d, target), (2, 6, 3), None, generator=seeded(3))
    torch.testing.assert_close(sample, target, atol=1e-5, rtol=0)


def test_ddpm_equals_ddim_with_every_step_and_eta_one():
    d = GaussianDiffusion(steps=50)

    def model(x, t, cond):
        return 0.3 * x + 0.01 * t.view(-1, 1, 1)

    kwargs = {"shape": (3, 4, 2), "cond": None, "dtype": torch.float64}
    ddpm = d.ddpm_sample(model, generator=seeded(4), **kwargs)
    ddim = d.ddim_sample(model, steps=50, eta=1.0, generator=seeded(4), **kwargs)
    torch.testing.assert_close(ddpm, ddim, atol=1e-10, rtol=0)


def test_ddim_with_the_optimal_model_of_gaussian_data_samples_that_gaussian():
    d, m, s = GaussianDiffusion(), 1.5, 0.5

    def optimal_eps(x, t, cond):  # E[eps | x_t] for x0 ~ N(m, s^2)
        a = abar(d, t, x)
        return (1 - a).sqrt() * (x - a.sqrt() * m) / (a * s**2 + 1 - a)

    sample = d.ddim_sample(optimal_eps, (2000, 10, 1), None, steps=500, generator=seeded(5), dtype=torch.float64)
    assert abs(sample.mean().item() - m) < 0.015 and abs(sample.std().item() - s) < 0.015


def test_seeded_sampling_is_reproducible_and_seeds_differ():
    d = GaussianDiffusion(steps=100)

    def model(x, t, cond):
        return 0.5 * x

    def draw(seed, **kwargs):
        return d.ddim_sample(model, (2, 5, 3), None, steps=10, generator=seeded(seed), **kwargs)

    torch.testing.assert_close(draw(0, eta=1.0), draw(0, eta=1.0), atol=0, rtol=0)
    assert not torch.allclose(draw(0, eta=1.0), draw(1, eta=1.0))
    torch.testing.assert_close(d.ddpm_sample(model, (2, 5, 3), None, seeded(0)),
                               d.ddpm_sample(model, (2, 5, 3), None, seeded(0)), atol=0, rtol=0)


def test_guidance_one_is_conditional_zero_is_unconditional():
    calls = []

    def model(x, t, cond):
        calls.append(cond)
        return torch.full_like(x, -1.0 if cond is None else cond)

    x, t = torch.zeros(2, 3, 4), torch.zeros(2, dtype=torch.int64)
    guided = GaussianDiffusion.guided_output
    assert (guided(model, x, t, 2.0, guidance_scale=1.0) == 2.0).all() and calls == [2.0]
    assert (guided(model, x, t, 2.0, guidance_scale=0.0) == -1.0).all()
    assert (guided(model, x, t, 2.0, guidance_scale=1.5) == -1.0 + 1.5 * 3.0).all()
    assert (guided(model, x, t, 2.0, guidance_scale=2.0, null_cond=0.5) == 0.5 + 2.0 * 1.5).all()


def test_a_wrongly_shaped_model_output_is_refused():
    d = GaussianDiffusion(steps=10)
    with pytest.raises(ValueError, match="expected x_t's shape"):
        d.training_loss(lambda x, t, c: x[:, :1], torch.zeros(2, 3, 4), None)


def test_window_bounds_follow_diffsheg():
    assert window_bounds(50, 16, 4) == [(0, 16), (12, 28), (24, 40), (36, 50)]
    assert window_bounds(52, 16, 4) == [(0, 16), (12, 28), (24, 40), (36, 52)]
    assert window_bounds(10, 16, 4) == [(0, 10)] and window_bounds(8, 4, 0) == [(0, 4), (4, 8)]
    with pytest.raises(ValueError, match="overlap < window"):
        window_bounds(50, 4, 4)


def test_known_frames_are_kept_and_steer_the_rest_at_every_step():
    d = GaussianDiffusion(prediction="x0")

    def copy_first_frame(x, t, cond):  # predicts every frame equal to the first frame's clean value
        return (x[:, :1] / abar(d, t, x).sqrt().to(x.dtype)).expand_as(x)

    known = torch.zeros(2, 6, 3)
    known[:, :2] = torch.tensor([1.0, -2.0, 3.0])
    mask = torch.zeros(1, 6, 1, dtype=torch.bool)
    mask[:, :2] = True
    sample = d.ddim_sample(copy_first_frame, (2, 6, 3), None, generator=seeded(6), known=known, mask=mask)
    torch.testing.assert_close(sample[:, :2], known[:, :2], atol=0, rtol=0)
    torch.testing.assert_close(sample[:, 2:], known[:, :1].expand(2, 4, 3), atol=0.05, rtol=0)
    with pytest.raises(ValueError, match="known and mask"):
        d.ddim_sample(copy_first_frame, (2, 6, 3), None, known=known)


def test_known_frames_enter_each_step_at_that_steps_noise_level():
    d = GaussianDiffusion()
    inputs = []

    def spy(x, t, cond):
        inputs.append((x.clone(), int(t[0])))
        return torch.zeros_like(x)

    known = torch.full((4000, 2, 1), 3.0)
    mask = torch.tensor([True, False]).view(1, 2, 1)
    d.ddim_sample(spy, (4000, 2, 1), None, steps=5, generator=seeded(15), known=known, mask=mask)
    for x, t in inputs[1:]:  # the first step reads the starting noise
        a = d.alphas_cumprod[t].item()
        assert abs(x[:, 0].mean().item() - 3.0 * math.sqrt(a)) < 0.05, t
        assert abs(x[:, 0].std().item() - math.sqrt(1 - a)) < 0.05, t


def test_outpainting_recovers_a_known_long_sequence():
    d = GaussianDiffusion()
    sequence = torch.randn(2, 50, 3, generator=seeded(7))
    out = d.outpaint(eps_oracle(d, None), (2, 50, 3), lambda a, b: sequence[:, a:b], window=16, overlap=4,
                     generator=seeded(8))
    assert out.shape == (2, 50, 3)
    torch.testing.assert_close(out, sequence, atol=1e-5, rtol=0)


NO_REPAINT = dict(jump_n_sample=1, start=1.0, blend=False)


def test_each_window_starts_with_the_previous_windows_last_frames():
    d = GaussianDiffusion()
    bounds = window_bounds(50, 16, 4)

    def window_index(start, stop):  # the oracle's target for window k is the constant k
        return torch.full((2, stop - start, 3), float(bounds.index((start, stop))))

    out = d.outpaint(eps_oracle(d, None), (2, 50, 3), window_index, window=16, overlap=4, generator=seeded(9),
                     **NO_REPAINT)
    expected = torch.empty(2, 50, 3)
    for k, (start, stop) in enumerate(bounds):
        expected[:, start + (4 if k else 0):stop] = float(k)
    torch.testing.assert_close(out, expected, atol=1e-5, rtol=0)


def test_repaint_path_jumps_as_diffsheg_schedules_them():
    # 10 DDIM steps, start 0.6: from level 6; jumps at the levels j + 1, j in range(0, 6 - 2, 2), once each
    assert repaint_path(10, 2, 2, 0.6) == [6, 5, 4, 3, 4, 5, 4, 3, 2, 1, 2, 3, 2, 1, 0]
    assert repaint_path(10) == repaint_path(10, 3, 1) == list(range(10, -1, -1))
    beat = repaint_path(25, 3, 5, 0.6)  # DiffSHEG's BEAT test: 15 levels down, 4 levels x 4 resamplings x 3 up/down
    assert beat[:8] == [15, 14, 13, 12, 11, 10, 11, 12] and len(beat) == 1 + 15 + 4 * 4 * 6 and beat[-1] == 0
    with pytest.raises(ValueError, match="start"):
        repaint_path(1, start=0.6)


def spy_timesteps(diffusion, **kwargs):
    """The timesteps a stub denoiser reads in each window of a 12-frame outpainting (windows [0, 8), [4, 12))."""
    calls = []

    def stub(x, t, cond):
        calls.append((cond, int(t[0])))
        return torch.zeros_like(x)

    diffusion.outpaint(stub, (1, 12, 2), lambda a, b: a, window=8, overlap=4, steps=10, generator=seeded(20), **kwargs)
    return [[t for c, t in calls if c == start] for start in (0, 4)]


def test_without_an_overlap_every_window_is_plain_ddim():
    """No known frames: no jumps and no shortened chain (the release outpaints only with overlap_len > 0)."""
    d = GaussianDiffusion()
    calls = []

    def stub(x, t, cond):
        calls.append((cond, int(t[0])))
        return torch.zeros_like(x)

    d.outpaint(stub, (1, 16, 2), lambda a, b: a, window=8, overlap=0, steps=10, generator=seeded(22))
    plain = [900, 800, 700, 600, 500, 400, 300, 200, 100, 0]
    assert [[t for c, t in calls if c == start] for start in (0, 8)] == [plain, plain]


def test_outpainting_windows_after_the_first_walk_the_jump_schedule():
    d = GaussianDiffusion()
    first, second = spy_timesteps(d, jump_length=2, jump_n_sample=2, start=0.6)
    assert first == [900, 800, 700, 600, 500, 400, 300, 200, 100, 0]  # the first window: plain DDIM
    # levels 6 5 4 3 (up 4 5) 5 4 3 2 1 (up 2 3) 3 2 1 0; the model reads each step's upper level, level i = 100 (i - 1)
    assert second == [500, 400, 300, 400, 300, 200, 100, 200, 100, 0]
    assert spy_timesteps(d, **NO_REPAINT) == [first, first]


def test_a_jump_up_is_the_forward_step_into_the_lower_level():
    d = GaussianDiffusion(steps=100)
    levels = [-1, *reversed(ddim_timesteps(100, 4))]  # -1, 0, 25, 50, 75

    def model(x, t, cond):
        return 0.5 * x

    sample = d.ddim_sample(model, (3, 4, 2), None, steps=4, generator=seeded(21), path=[2, 1, 2, 1, 0])
    g = seeded(21)
    x = torch.randn(3, 4, 2, generator=g)

    def ddim(x, t, t_prev):  # eta 0
        a, a_prev = d.alphas_cumprod[t].item(), d.alphas_cumprod[t_prev].item() if t_prev >= 0 else 1.0
        eps = 0.5 * x
        return math.sqrt(a_prev) * (x - math.sqrt(1 - a) * eps) / math.sqrt(a) + math.sqrt(1 - a_prev) * eps

    x = ddim(x, levels[2], levels[1])
    beta = 1 - d.alphas_cumprod[0].item()  # DiffSHEG's undo at level 1 (t = 0): the beta of data -> t = 0
    x = math.sqrt(1 - beta) * x + math.sqrt(beta) * torch.randn(3, 4, 2, generator=g)
    x = ddim(ddim(x, levels[2], levels[1]), levels[1], levels[0])
    torch.testing.assert_close(sample, x, atol=1e-6, rtol=0)
    with pytest.raises(ValueError, match="path"):
        d.ddim_sample(model, (3, 4, 2), None, steps=4, path=[4, 2, 0])
    with pytest.raises(ValueError, match="not leave it"):  # no level above the data's to step up from
        d.ddim_sample(model, (3, 4, 2), None, steps=4, path=[1, 0, 1, 0])


def test_the_overlap_is_blended_linearly_at_the_low_noise_steps():
    d = GaussianDiffusion()
    inputs = []

    def oracle(x, t, cond):  # window [0, 8) is the constant 1, window [4, 12) the constant 3
        if cond == 4:
            inputs.append((int(t[0]), x[:, :4].clone()))
        return eps_oracle(d, None)(x, t, torch.full_like(x, 1.0 + cond / 2))

    out = d.outpaint(oracle, (4000, 12, 1), lambda a, b: a, window=8, overlap=4, steps=10, generator=seeded(22),
                     jump_n_sample=1, start=1.0)
    w = torch.tensor([0, 1 / 3, 2 / 3, 1]).view(1, 4, 1)
    torch.testing.assert_close(out[:, 4:8], (1 - w) * 1 + w * 3 + torch.zeros(4000, 4, 1), atol=1e-5, rtol=0)
    steps = dict(inputs)
    for t, noise in ((100, 0.324), (0, 0.01)):  # sqrt(1 - abar_t): only t' = 0 and the data are below 0.2
        assert math.sqrt(1 - d.alphas_cumprod[t].item()) == pytest.approx(noise, abs=0.005)
    # after 100 -> 0, blended: (1 - w) q_sample(1, 0) + w x_0, where the oracle's DDIM step reads the overlap at
    # the mean root_a(100) * 1 as eps = (root_a(100) (1 - 3)) / root_1ma(100) on average
    a0, a100 = d.alphas_cumprod[0].item(), d.alphas_cumprod[100].item()
    generated = math.sqrt(a0) * 3 + math.sqrt(1 - a0) * math.sqrt(a100) * (1 - 3) / math.sqrt(1 - a100)
    torch.testing.assert_close(steps[0].mean(0), (1 - w[0]) * math.sqrt(a0) + w[0] * generated, atol=0.005, rtol=0)
    root_a = d.alphas_cumprod[100].sqrt().item()  # after 200 -> 100: replaced only
    torch.testing.assert_close(steps[100].mean(0), torch.full((4, 1), root_a * 1.0), atol=0.03, rtol=0)
    plain = d.outpaint(oracle, (4000, 12, 1), lambda a, b: a, window=8, overlap=4, steps=10, generator=seeded(22),
                       **NO_REPAINT)
    torch.testing.assert_close(plain[:, 4:8], torch.ones(4000, 4, 1), atol=1e-5, rtol=0)


def test_repaint_off_is_replacement_over_every_ddim_step():
    d = GaussianDiffusion()
    model = FrameMLP(3, d.steps)
    with torch.no_grad():
        out = d.outpaint(model, (2, 20, 3), lambda a, b: None, window=12, overlap=4, steps=5, generator=seeded(23),
                         **NO_REPAINT)
        g, expected = seeded(23), torch.empty(2, 20, 3)
        expected[:, :12] = d.ddim_sample(model, (2, 12, 3), None, steps=5, generator=g)
        known = torch.zeros(2, 12, 3)
        known[:, :4] = expected[:, 8:12]
        mask = (torch.arange(12) < 4).view(1, 12, 1)
        expected[:, 8:20] = d.ddim_sample(model, (2, 12, 3), None, steps=5, generator=g, known=known, mask=mask)
    assert torch.equal(out, expected)


def test_training_loss_is_zero_for_oracles_and_seeded():
    x0 = torch.randn(4, 6, 3, generator=seeded(10), dtype=torch.float64)
    d_x0 = GaussianDiffusion(prediction="x0")
    assert d_x0.training_loss(lambda x, t, c: x0, x0, None, generator=seeded(11)).item() == 0
    assert d_x0.training_loss(lambda x, t, c: x0, x0, None, loss="l1", generator=seeded(11)).item() == 0
    d = GaussianDiffusion()
    assert d.training_loss(eps_oracle(d, x0), x0, None, generator=seeded(12)).item() < 1e-20
    wrong = d.training_loss(lambda x, t, c: torch.zeros_like(x), x0, None, generator=seeded(12))
    assert wrong.item() > 0.5
    assert d.training_loss(lambda x, t, c: x, x0, None, generator=seeded(13)) == d.training_loss(
        lambda x, t, c: x, x0, None, generator=seeded(13))
    with pytest.raises(ValueError, match="loss"):
        d.training_loss(lambda x, t, c: x, x0, None, loss="huber")


class FrameMLP(nn.Module):
    """(B, T, D), t (B,) -> (B, T, D): an MLP over each frame and t / steps."""

    def __init__(self, dim, steps):
        super().__init__()
        self.steps = steps
        self.net = nn.Sequential(nn.Linear(dim + 1, 64), nn.SiLU(), nn.Linear(64, dim))

    def forward(self, x, t, cond):
        time = (t.to(x.dtype) / self.steps).view(-1, 1, 1).expand(*x.shape[:2], 1)
        return self.net(torch.cat([x, time], dim=-1))


def test_a_small_denoiser_learns_a_toy_dataset():
    torch.manual_seed(0)
    d = GaussianDiffusion(steps=100)
    phase = torch.linspace(0, 2 * math.pi, 64).view(-1, 1, 1)
    x0 = torch.cat([torch.sin(phase), torch.cos(phase)], dim=-1).expand(64, 8, 2)  # points on a circle
    model = FrameMLP(2, d.steps)

    def held_out_loss():
        with torch.no_grad():
            return d.training_loss(model, x0, None, generator=seeded(14)).item()

    before = held_out_loss()
    for step in range(50):  # plain gradient descent: torch.optim's first use imports torch._dynamo (seconds)
        model.zero_grad()
        d.training_loss(model, x0, None, generator=seeded(100 + step)).backward()
        with torch.no_grad():
            for p in model.parameters():
                p -= 0.1 * p.grad
    assert held_out_loss() < 0.8 * before
