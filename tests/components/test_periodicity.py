import math

import pytest
import torch

from hipkit.components.periodicity import (
    PeriodicityDisentanglement,
    PhaseParameters,
    centred_windows,
    fft_parameters,
)


def tones(window, fps, amplitude, bins, offset, phase):
    """(N, W) pure tones a_n sin(2 pi f_n t + phi_n) + b_n with f_n on FFT bins."""
    t = torch.arange(window, dtype=torch.float64) / fps
    frequency = torch.tensor(bins, dtype=torch.float64) * fps / window
    a, b, p = (torch.tensor(v, dtype=torch.float64) for v in (amplitude, offset, phase))
    return a[:, None] * torch.sin(2 * math.pi * frequency[:, None] * t + p[:, None]) + b[:, None], frequency


def tiny_pd(**kwargs):
    torch.manual_seed(0)
    return PeriodicityDisentanglement(**{"channels": 3, "window": 9, "hidden": 6, **kwargs})


def test_fft_layer_recovers_amplitude_frequency_offset_of_pure_tones():
    y, frequency = tones(33, 15.0, [0.7, 2.0, 0.1], [3, 1, 7], [0.3, -1.5, 0.0], [0.4, 2.0, -1.0])
    amp, freq, offset = fft_parameters(y, fps=15.0)
    torch.testing.assert_close(amp, torch.tensor([0.7, 2.0, 0.1], dtype=torch.float64), atol=1e-6, rtol=0)
    torch.testing.assert_close(freq, frequency, atol=1e-6, rtol=0)
    torch.testing.assert_close(offset, torch.tensor([0.3, -1.5, 0.0], dtype=torch.float64), atol=1e-9, rtol=0)


def test_paper_literal_amplitude_is_sqrt_half_window_too_large():
    y, _ = tones(33, 15.0, [0.7], [2], [0.0], [0.0])
    literal, _, _ = fft_parameters(y, fps=15.0, amplitude="paper_literal")
    torch.testing.assert_close(literal, torch.tensor([0.7 * math.sqrt(33 / 2)], dtype=torch.float64))
    with pytest.raises(ValueError, match="amplitude"):
        fft_parameters(y, fps=15.0, amplitude="peak")


def test_fft_layer_is_finite_on_a_constant_channel():
    y = torch.ones(1, 9, requires_grad=True)
    amp, freq, _ = fft_parameters(y, fps=15.0)
    amp.sum().backward()
    assert torch.isfinite(freq).all() and torch.isfinite(y.grad).all()


def test_phase_shift_uses_atan2_of_y_over_x_in_cycles_per_channel():
    pd = tiny_pd()
    with torch.no_grad():
        pd.phase_weight.zero_()
        pd.phase_bias.copy_(torch.tensor([[1.0, 1.0], [0.0, 1.0], [-1.0, 0.0]]))  # (s_x, s_y) per channel
    params = pd.parameters_of(torch.randn(2, 3, 9))
    torch.testing.assert_close(params.S, torch.tensor([[0.125, 0.25, 0.5]]).expand(2, 3))


def test_periodic_latent_is_eq4_over_the_centred_time_vector_and_fft_inverts_it():
    pd = tiny_pd(fps=9.0)  # window 9 at 9 fps: bin j is j Hz
    params = PhaseParameters(*(torch.tensor([v]) for v in ([0.5, 1.2, 2.0], [1.0, 2.0, 3.0], [0.1, 0.0, -0.3],
                                                           [0.1, -0.2, 0.25])))
    latent = pd.periodic_latent(params)
    assert latent.shape == (1, 3, 9)
    centre = params.A * torch.sin(-2 * math.pi * params.S) + params.B
    torch.testing.assert_close(latent[..., 4], centre)
    amp, freq, offset = fft_parameters(latent, fps=9.0)
    torch.testing.assert_close(torch.stack([amp, freq, offset]), torch.stack(list(params[:3])), atol=1e-5, rtol=0)


def test_manifold_is_amplitude_times_sin_and_cos_of_phase():
    params = PhaseParameters(torch.tensor([2.0, 1.0]), torch.zeros(2), torch.zeros(2), torch.tensor([0.25, 0.5]))
    torch.testing.assert_close(params.manifold(), torch.tensor([2.0, 0.0, 0.0, -1.0]), atol=1e-6, rtol=0)
    torch.testing.assert_close(PhaseParameters.unstack(params.stack()).S, params.S)


def test_centred_windows_clamp_to_the_clip():
    x = torch.arange(5.0).reshape(1, 5, 1)
    windows = centred_windows(x, torch.tensor([[0, 4]]), 3)
    assert windows[0, :, :, 0].tolist() == [[0, 0, 1], [3, 4, 4]]


def test_forward_shapes_and_non_periodic_switch(make_batch):
    x = torch.randn(4, 9, 141)
    with_np, without_np = tiny_pd(), tiny_pd(non_periodic=False)
    reconstruction, params = with_np(x)
    assert reconstruction.shape == (4, 9, 141) and all(p.shape == (4, 3) for p in params)
    assert without_np.non_periodic is None
    assert sum(p.numel() for p in with_np.parameters()) > sum(p.numel() for p in without_np.parameters())
    assert without_np(x)[0].shape == (4, 9, 141)


def test_loss_is_l1_plus_weighted_velocity_l1():
    pd = tiny_pd(velocity_weight=0.5)
    target = torch.zeros(1, 9, 141)
    ramp = torch.arange(9.0).reshape(1, 9, 1).expand(1, 9, 141)  # error 0..8: mean 4, differences 1
    torch.testing.assert_close(pd.loss(target, ramp), torch.tensor(4.0 + 0.5 * 1.0))


def test_velocity_input_is_per_frame_world_displacement(make_batch):
    batch = make_batch(t=6)
    step = torch.randn(2, 1, 47, 3)
    batch["positions"] = batch["positions"][:, :1] + step * torch.arange(6.0).reshape(1, 6, 1, 1)
    velocity = tiny_pd().inputs(batch)
    torch.testing.assert_close(velocity, step.flatten(2).expand(2, 6, 141))
    assert torch.equal(tiny_pd(input="rotation").inputs(batch), batch["pose"])


def test_missing_or_malformed_input_names_the_field(make_batch):
    batch = make_batch()
    del batch["positions"]
    with pytest.raises(KeyError, match="positions"):
        tiny_pd().inputs(batch)
    with pytest.raises(ValueError, match=r"batch\['pose'\] must be"):
        tiny_pd(input="rotation").inputs({"pose": torch.zeros(2, 5, 140)})
    with pytest.raises(ValueError, match="odd"):
        tiny_pd(window=10)


def test_sliding_parameters_equal_the_window_centred_on_each_frame(make_batch):
    pd = tiny_pd().eval()
    batch = make_batch(t=7)
    signal = pd.inputs(batch)
    sliding = pd.sequence_parameters(batch)
    assert all(p.shape == (2, 7, 3) for p in sliding)
    for frame in (0, 3, 6):
        window = centred_windows(signal, torch.full((2, 1), frame), 9)[:, 0]
        expected = pd.parameters_of(pd.encode(window))
        for got, want in zip(sliding, expected):
            torch.testing.assert_close(got[:, frame], want)


def test_clip_parameters_carry_the_middle_window_phase(make_batch):
    pd = tiny_pd().eval()
    batch = make_batch(t=8)
    clip = pd.sequence_parameters(batch, mode="clip")
    middle = pd.phase_parameters(batch)
    for got, want in zip(clip[:3], middle[:3]):
        torch.testing.assert_close(got, want[:, None].expand(2, 8, 3))
    torch.testing.assert_close(clip.S[:, 4], middle.S)
    step = clip.S[:, 1:] - clip.S[:, :-1] + clip.F[:, 1:] / pd.fps  # phase moves by F / fps per frame (mod 1)
    torch.testing.assert_close(step - torch.round(step), torch.zeros_like(step), atol=1e-5, rtol=0)
    assert (clip.S.abs() <= 0.5).all()
    with pytest.raises(ValueError, match="mode"):
        pd.sequence_parameters(batch, mode="both")


def test_training_step_learns_on_a_fixed_batch(make_batch):
    pd = tiny_pd(input="rotation")
    batch = make_batch(t=12)
    optimizer = torch.optim.Adam(pd.parameters(), lr=3e-3)
    losses = []
    for _ in range(40):
        optimizer.zero_grad()
        loss = pd.validation_step(batch, 0)  # fixed (middle) window, so the losses are comparable
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    assert losses[-1] < 0.9 * losses[0]
    assert pd.training_step(batch, 0).ndim == 0

