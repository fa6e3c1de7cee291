"""DiffSHEG: "A Diffusion-Based Approach for Real-Time Speech-driven Holistic 3D Expression and Gesture Generation"
(Chen et al., CVPR 2024), as a hipkit system after its official release (JeremyCJM/DiffSHEG: ``models/transformer.py``
``UniDiffuser``, ``runner.py``, ``trainers/ddpm_beat_trainer.py``, ``options/*``, ``train_test_scripts.sh``).

One denoiser of the concatenated [pose, face] x_t (B, T, D + F) (``UniDiffuser``), all three parts on linear attention
in the release's form (``LinearAttentionLayer``: softmax of the queries over each head's features, of the keys over
time, y = q (k^T v); every residual branch goes through a timestep-styled block LN -> (1 + scale) x + shift -> SiLU ->
zero-initialised Linear; the feed-forward reads its input without a norm; dropout 0):

- audio layer: audio_features (B, T, A - H) -> Linear ``audio_width`` (hipkit's, standing in for the release's
  mel-128) -> one layer styled by the timestep; its output is concatenated to its input (B, T, 2 x audio_width). The
  release's residual around the missing condition projection doubles the layer's input (x + x); kept.
- HuBERT branch (the release's ``--addHubert`` and ``--encode_hubert``, both True by default): with ``hubert_dim`` H
  > 0 the last H columns of audio_features are HuBERT features (the release: HuBERT-large, 1024), read by neither
  the audio layer nor its Linear; each transformer encodes them with its own ``HubertEncoder`` (Conv1d H -> 128,
  kernel 3, no bias, BatchNorm, GELU, Conv1d 128 -> 128) and appends the code to every layer's condition. The
  DataModule gives both kinds of audio in one tensor with ``ConcatFeatures`` ([mel, HuBERT]; see
  ``recipes/diffsheg.yaml``), so the features are computed once per file and cached, as the release's offline
  ``extract_hubert.py``; H = 0 (the default) builds no branch (the model without HuBERT, as before).
- expression transformer: face x_t (B, T, F) -> Linear d_model + sinusoidal positions; ``layers`` layers, each
  x <- x + MLP(LN [x, audio(, hubert)]) (the release's ``mlp_includeX`` + ``cond_residual``: LN, Linear 2 d_model, SiLU, Linear
  d_model), then self-attention and feed-forward; -> Linear F: the face's eps. Style = timestep MLP + speaker MLP
  (one-hot ``speakers`` -> 4 d_model -> SiLU -> 4 d_model), each transformer its own.
- gesture transformer: the same on the pose x_t (B, T, D), its condition also holding the expression's predicted
  x0 = (x_t - sqrt(1 - abar_t) eps) / sqrt(abar_t) from the **detached** face output (one-way face -> body).

Training (the release's ``backward_G`` with ``add_vel_loss`` on, its default): one t and one noise for the
concatenated [pose, face]; ``GaussianDiffusion.training_loss`` (MSE of eps over both, x ``eps_weight`` 1000) + MSE
of the frame differences of the predicted x0 (x ``velocity_weight`` 1) + Huber (beta 0.1) of the predicted x0 (x
``x0_weight`` 100). Adam lr 2e-4, gradient norm clipped at 0.5. Linear schedule, 1000 steps, eps-prediction.

Sampling (validation, test, predict): DDIM eta 0 with ``ddim_steps`` (the release's ``ddim25``) over clips of at most
``window`` frames (the release's n_poses 34); longer clips (whole test files) by ``GaussianDiffusion.outpaint``
with ``window`` 34 and ``overlap`` 4 (``--overlap_len 4`` of the BEAT test script): each window after the first
starts from noise at DDIM step 15 of 25 and resamples with RePaint jumps (``jump_length`` 3, ``jump_n_sample`` 5,
``outpaint_start`` 0.6: the release's ``--jump_length``, ``--jump_n_sample`` defaults, which the BEAT test script
keeps, and its ``get_schedule_jump_cjm_ddim``), and blends the overlap linearly where sqrt(1 - abar) < 0.2
(``blend``, its ``--addBlend`` True); see ``diffusion.py``. No guidance (cond_scale 1, no classifier-free training
on BEAT). Noise from torch's global RNG (``stochastic = True``).

Fidelity choices (not the release):
- Audio: the DataModule's ``audio_features`` through a Linear (at the CPU recipe LibrosaFeatures, not the release's
  mel-128 of its own extraction); the HuBERT branch is off there (no checkpoint can be bundled), on with
  ``hubert_dim`` and a ``ConcatFeatures`` encoder. With it, hipkit's condition order is [audio, face x0, HuBERT code]
  for the gesture net (the release: [audio, HuBERT code, face x0]; a permutation of the condition Linear's inputs),
  and the HuBERT columns are standardised with the other audio columns by the DataModule.
- Positions: sinusoidal, computed for any length (the release's ``pe_sinu`` table holds 1200 frames).
- Speakers: the data's speaker ids, one-hot over ``speakers`` (30 on BEAT, as the release).
Guessed: none of the above (read from the release). hipkit's own: the CPU size of ``recipes/diffsheg.yaml``.
"""
from __future__ import annotations

import math
from typing import Literal

import torch
from lightning.pytorch.cli import OptimizerCallable
from torch import nn
from torch.nn import functional as F

from hipkit.components.diffusion import GaussianDiffusion, repaint_path
from hipkit.components.face import audio_features
from hipkit.components.positional import sequence_positions
from hipkit.systems.base import FGDEncoder
from hipkit.systems.baseline import Batch, BaselineSystem


def sinusoid(positions: torch.Tensor, dim: int) -> torch.Tensor:
    """positions (N,) -> (N, dim): [cos, sin] of positions / 10000^(i / half) (the release's timestep embedding)."""
    half = dim // 2
    freqs = torch.exp(-math.log(10000.0) * torch.arange(half, device=positions.device) / half)
    args = positions[:, None].float() * freqs[None]
    return F.pad(torch.cat([torch.cos(args), torch.sin(args)], dim=-1), (0, dim % 2))


class Stylization(nn.Module):
    """h (B, T, W), style (B, S) -> Linear0(SiLU(LN(h) (1 + scale) + shift)) (B, T, W); the output layer starts at 0."""

    def __init__(self, width: int, style_dim: int) -> None:
        super().__init__()
        self.style = nn.Sequential(nn.SiLU(), nn.Linear(style_dim, 2 * width))
        self.norm = nn.LayerNorm(width)
        self.out = nn.Linear(width, width)
        nn.init.zeros_(self.out.weight), nn.init.zeros_(self.out.bias)

    def forward(self, h: torch.Tensor, style: torch.Tensor) -> torch.Tensor:
        scale, shift = self.style(style)[:, None].chunk(2, dim=-1)
        return self.out(F.silu(self.norm(h) * (1 + scale) + shift))


class LinearAttentionLayer(nn.Module):
    """[condition MLP +] linear self-attention + feed-forward, each residual branch styled: (B, T, W) -> (B, T, W)."""

    def __init__(self, width: int, heads: int, ff: int, style_dim: int, condition_dim: int = 0) -> None:
        super().__init__()
        if width % heads:
            raise ValueError(f"width {width} must be a multiple of heads {heads}")
        self.heads = heads
        joint = width + condition_dim
        self.condition = (nn.Sequential(nn.LayerNorm(joint), nn.Linear(joint, 2 * width), nn.SiLU(),
                                        nn.Linear(2 * width, width)) if condition_dim else None)
        self.norm = nn.LayerNorm(width)
        self.query, self.key, self.value = (nn.Linear(width, width) for _ in range(3))
        self.attention_out = Stylization(width, style_dim)
        self.ff = nn.Sequential(nn.Linear(width, ff), nn.GELU(), nn.Linear(ff, width))
        nn.init.zeros_(self.ff[2].weight), nn.init.zeros_(self.ff[2].bias)
        self.ff_out = Stylization(width, style_dim)

    def forward(self, x: torch.Tensor, style: torch.Tensor, condition: torch.Tensor | None = None) -> torch.Tensor:
        if self.condition is not None:
            x = x + self.condition(torch.cat([x, condition], dim=-1))
        b, t, w = x.shape
        h = self.norm(x)
        q = self.query(h).view(b, t, self.heads, -1).softmax(dim=-1)
        k = self.key(h).view(b, t, self.heads, -1).softmax(dim=1)
        v = self.value(h).view(b, t, self.heads, -1)
        y = torch.einsum("bnhd,bhdl->bnhl", q, torch.einsum("bnhd,bnhl->bhdl", k, v)).reshape(b, t, w)
        x = x + self.attention_out(y, style)
        return x + self.ff_out(self.ff(x), style)


class HubertEncoder(nn.Module):
    """HuBERT features (B, T, H) -> (B, T, width): Conv1d(k 3, no bias) -> BatchNorm -> GELU -> Conv1d(k 3, no bias)
    over time (the release's ``hubert_encoder``; 442,624 parameters at H 1024, width 128)."""

    def __init__(self, hubert_dim: int, width: int = 128) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.Conv1d(hubert_dim, width, 3, padding=1, bias=False), nn.BatchNorm1d(width),
                                 nn.GELU(), nn.Conv1d(width, width, 3, padding=1, bias=False))

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return self.net(features.transpose(1, 2)).transpose(1, 2)


class MotionDenoiser(nn.Module):
    """x_t (B, T, C), t (B,), condition (B, T, K), speaker one-hot (B, S)[, HuBERT features (B, T, H)] -> eps
    (B, T, C) (the release's ``MotionTransformer``); with ``hubert_dim`` > 0 the encoded HuBERT (B, T, 128) joins
    the condition."""

    def __init__(self, channels: int, condition_dim: int, speakers: int, width: int, layers: int, heads: int,
                 ff: int, hubert_dim: int = 0, hubert_width: int = 128) -> None:
        super().__init__()
        self.width, style = width, 4 * width
        self.embed = nn.Linear(channels, width)
        self.time = nn.Sequential(nn.Linear(width, style), nn.SiLU(), nn.Linear(style, style))
        self.speaker = nn.Sequential(nn.Linear(speakers, style), nn.SiLU(), nn.Linear(style, style))
        condition_dim += hubert_width if hubert_dim else 0
        self.layers = nn.ModuleList(LinearAttentionLayer(width, heads, ff, style, condition_dim) for _ in range(layers))
        self.out = nn.Linear(width, channels)
        self.hubert = HubertEncoder(hubert_dim, hubert_width) if hubert_dim else None

    def forward(self, x_t: torch.Tensor, t: torch.Tensor, condition: torch.Tensor, speaker: torch.Tensor,
                hubert: torch.Tensor | None = None):
        if self.hubert is not None:
            condition = torch.cat([condition, self.hubert(hubert)], dim=-1)
        style = self.time(sinusoid(t, self.width)) + self.speaker(speaker)
        h = self.embed(x_t) + sequence_positions(x_t.shape[1], self.width, x_t.device)
        for layer in self.layers:
            h = layer(h, style, condition)
        return self.out(h)


class DiffSHEG(BaselineSystem):
    """DiffSHEG's joint expression + gesture diffusion; ``forward(batch)`` -> {"pose" (B, T, D), "face" (B, T, F)}
    sampled outside training, and the loss terms where the batch holds both.

    Args:
        audio_dim: audio feature width of the DataModule (HuBERT columns included).
        hubert_dim: the trailing audio columns that are HuBERT features (the release: 1024, HuBERT-large), each
            transformer encoding them to 128 for its condition; 0 (default): no HuBERT branch.
        face_dim: face channels of the data (BEAT 51 ARKit blendshapes, BEAT2 100 FLAME expressions).
        audio_width: the audio layer's width (the release: 128, its mel bands); audio_latent: the projected audio
            condition of each transformer (256).
        d_model, layers, heads, ff: each transformer's width, depth, heads and feed-forward width (512, 8, 8, 1024);
            the audio layer uses heads and ff too.
        speakers: speaker one-hot width (batch["speaker"] ids must be below it; 30 on BEAT).
        diffusion_steps, ddim_steps: training noise levels (1000) and DDIM steps at evaluation (25).
        window, overlap: the outpainting window (the training window, 34) and its known overlap (4).
        jump_length, jump_n_sample, outpaint_start, blend: the outpainted windows' resampling and blend (3, 5, 0.6,
            True; 1, 1.0, False for replacement at every DDIM step; see ``GaussianDiffusion.outpaint``).
        eps_weight, velocity_weight, x0_weight: the release's loss weights (1000, 1, 100).
    """

    stochastic = True  # a sample per evaluation call, from torch's global RNG

    def __init__(
        self,
        audio_dim: int,
        face_dim: int = 51,
        hubert_dim: int = 0,
        audio_width: int = 128,
        audio_latent: int = 256,
        d_model: int = 512,
        layers: int = 8,
        heads: int = 8,
        ff: int = 1024,
        speakers: int = 30,
        diffusion_steps: int = 1000,
        ddim_steps: int = 25,
        window: int = 34,
        overlap: int = 4,
        jump_length: int = 3,
        jump_n_sample: int = 5,
        outpaint_start: float = 0.6,
        blend: bool = True,
        eps_weight: float = 1000.0,
        velocity_weight: float = 1.0,
        x0_weight: float = 100.0,
        gradient_clip: float | None = 0.5,
        optimizer: OptimizerCallable = torch.optim.Adam,
        fgd: FGDEncoder | None = None,
        metrics_mode: Literal["official", "corrected"] = "official",
        layout: str = "beat",
    ) -> None:
        super().__init__(gradient_clip=gradient_clip, optimizer=optimizer, fgd=fgd, metrics_mode=metrics_mode,
                         layout=layout)
        self.save_hyperparameters(ignore=["fgd", "optimizer"])
        if not 0 <= overlap < window:
            raise ValueError(f"DiffSHEG: outpainting needs 0 <= overlap < window, got {overlap}, {window}")
        self.diffusion = GaussianDiffusion(diffusion_steps, prediction="eps")
        if not 1 <= ddim_steps <= diffusion_steps:
            raise ValueError(f"DiffSHEG: ddim_steps must be in [1, {diffusion_steps}], got {ddim_steps}")
        if not 0 <= hubert_dim < audio_dim:
            raise ValueError(f"DiffSHEG: hubert_dim must be in [0, audio_dim={audio_dim}) (the trailing HuBERT "
                             f"columns of the audio features), got {hubert_dim}")
        self.audio_dim, self.face_dim, self.speakers, self.hubert_dim = audio_dim, face_dim, speakers, hubert_dim
        self.ddim_steps, self.window, self.overlap = ddim_steps, window, overlap
        self.repaint = dict(jump_length=jump_length, jump_n_sample=jump_n_sample, start=outpaint_start, blend=blend)
        repaint_path(ddim_steps, jump_length, jump_n_sample, outpaint_start)  # its ValueError at construction
        self.weights = dict(eps=eps_weight, velocity=velocity_weight, x0=x0_weight)
        self.audio_in = nn.Linear(audio_dim - hubert_dim, audio_width)
        self.audio_time = nn.Sequential(nn.Linear(d_model, 4 * d_model), nn.SiLU(),
                                        nn.Linear(4 * d_model, 4 * d_model))
        self.audio_layer = LinearAttentionLayer(audio_width, heads, ff, 4 * d_model)
        self.audio_proj = nn.ModuleList(nn.Linear(2 * audio_width, audio_latent) for _ in range(2))
        self.expression = MotionDenoiser(face_dim, audio_latent, speakers, d_model, layers, heads, ff, hubert_dim)
        self.gesture = MotionDenoiser(self.layout.dim, audio_latent + face_dim, speakers, d_model, layers, heads, ff,
                                      hubert_dim)
        self.freeze_stages()

    def denoise(self, x_t: torch.Tensor, t: torch.Tensor, cond: tuple[torch.Tensor, torch.Tensor]) -> torch.Tensor:
        """[pose, face] x_t (B, T, D + F), t (B,), (audio (B, T, A), speaker (B,)) -> eps (B, T, D + F)."""
        audio, speaker = cond
        audio, hubert = audio.split([self.audio_dim - self.hubert_dim, self.hubert_dim], dim=-1)
        hubert = hubert if self.hubert_dim else None
        pose_t, face_t = x_t.split([self.layout.dim, self.face_dim], dim=-1)
        a = self.audio_in(audio)
        a = torch.cat([a, self.audio_layer(2 * a, self.audio_time(sinusoid(t, self.expression.width)))], dim=-1)
        one_hot = F.one_hot(speaker, self.speakers).to(x_t)
        face_eps = self.expression(face_t, t, self.audio_proj[0](a), one_hot, hubert)
        face_x0 = self.diffusion.predict_x0_eps(face_eps.detach(), face_t, t)[0]  # one-way face -> body
        pose_eps = self.gesture(pose_t, t, torch.cat([self.audio_proj[1](a), face_x0], dim=-1), one_hot, hubert)
        return torch.cat([pose_eps, face_eps], dim=-1)

    def sample(self, audio: torch.Tensor, speaker: torch.Tensor) -> torch.Tensor:
        """audio (B, T, A), speaker (B,) -> normalised [pose, face] (B, T, D + F): DDIM, outpainted past ``window``."""
        b, frames = audio.shape[:2]
        shape = (b, frames, self.layout.dim + self.face_dim)
        if frames <= self.window:
            return self.diffusion.ddim_sample(self.denoise, shape, (audio, speaker), self.ddim_steps,
                                              device=audio.device, dtype=audio.dtype)
        return self.diffusion.outpaint(self.denoise, shape, lambda start, stop: (audio[:, start:stop], speaker),
                                       self.window, self.overlap, self.ddim_steps, **self.repaint,
                                       device=audio.device, dtype=audio.dtype)

    def forward(self, batch: Batch) -> dict:
        """-> the loss terms ``eps``, ``velocity``, ``x0`` where the batch has pose and face; outside training a
        sampled "pose" (B, T, D) and "face" (B, T, F)."""
        audio, speaker = audio_features(batch, self.audio_dim), batch["speaker"]
        if int(speaker.max()) >= self.speakers:
            raise ValueError(f"DiffSHEG: speaker id {int(speaker.max())} >= speakers={self.speakers}: raise speakers")
        out: dict = {}
        if "pose" in batch and "face" in batch:
            if batch["face"].shape[-1] != self.face_dim:
                raise ValueError(f"batch['face'] has {batch['face'].shape[-1]} channels, face_dim={self.face_dim}: "
                                 "set face_dim to the data's face width")
            x0 = torch.cat([batch["pose"], batch["face"]], dim=-1)
            t = torch.randint(0, self.diffusion.steps, (x0.shape[0],), device=x0.device)
            noise = torch.randn_like(x0)
            seen = {}

            def model(x_t, t_, cond):
                seen["x_t"], seen["eps"] = x_t, self.denoise(x_t, t_, cond)
                return seen["eps"]

            out["eps"] = self.diffusion.training_loss(model, x0, (audio, speaker), t, noise)
            x0_hat = self.diffusion.predict_x0_eps(seen["eps"], seen["x_t"], t)[0]
            out["velocity"] = F.mse_loss(x0_hat[:, 1:] - x0_hat[:, :-1], x0[:, 1:] - x0[:, :-1])
            out["x0"] = F.smooth_l1_loss(x0_hat / 0.1, x0 / 0.1) * 0.1  # the release's Huber, beta 0.1
        if not self.training:
            out["pose"], out["face"] = self.sample(audio, speaker).split([self.layout.dim, self.face_dim], dim=-1)
        return out

    def losses(self, batch: Batch, out: dict, stage: str = "train") -> dict[str, torch.Tensor]:
        """``eps`` (MSE), ``velocity`` (MSE), ``x0`` (Huber), unweighted, and ``loss``, their weighted sum."""
        if "eps" not in out:
            raise ValueError(f"DiffSHEG's loss needs batch['pose'] and batch['face']; batch has {sorted(batch)}")
        terms = {k: out[k] for k in ("eps", "velocity", "x0")}
        terms["loss"] = sum(self.weights[k] * v for k, v in terms.items())
        return terms
